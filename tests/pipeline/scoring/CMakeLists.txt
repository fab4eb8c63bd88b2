cuetrack_add_test(scoring_test
  SOURCES kalman_test.cc similarity_test.cc
  LIBS cuetrack_scoring)
