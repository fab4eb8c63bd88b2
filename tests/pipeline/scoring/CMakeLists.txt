cuetrack_add_test(scoring_test
  SOURCES kalman_test.cc similarity_test.cc
  LIBS cuetrack_scoring)
cuetrack_add_test(learned_test
  SOURCES learned_test.cc learned_tracking_test.cc
  LIBS cuetrack_association cuetrack_scoring cuetrack_features opencv_imgcodecs)
cuetrack_add_test(learned_alloc_test
  SOURCES learned_alloc_test.cc
  LIBS cuetrack_scoring)
