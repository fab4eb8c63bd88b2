# pipeline/targets: the Target and its history, Kalman motion, the median-flow tracker, the box tests.
cuetrack_add_test(targets_test
  SOURCES geometry_test.cc kalman_test.cc optical_flow_test.cc target_test.cc
  LIBS cuetrack_targets opencv_imgproc)
