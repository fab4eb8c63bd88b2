cuetrack_add_test(output_test SOURCES sink_test.cc LIBS cuetrack_output)
