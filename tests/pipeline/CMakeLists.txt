add_subdirectory(nn)
add_subdirectory(capture)
add_subdirectory(detection)
add_subdirectory(features)
add_subdirectory(scoring)
add_subdirectory(association)
add_subdirectory(output)

cuetrack_add_test(pipeline_test SOURCES pipeline_test.cc LIBS cuetrack_pipeline)
