cuetrack_add_test(core_test
  SOURCES box_test.cc clock_test.cc file_check_test.cc hungarian_test.cc mot_format_test.cc options_test.cc registry_test.cc seqinfo_test.cc
  LIBS cuetrack_core)
