cuetrack_add_test(association_test
  SOURCES tracker_test.cc alloc_test.cc
  LIBS cuetrack_association)
