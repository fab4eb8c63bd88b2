# tests of pipeline/detection
cuetrack_add_test(detection_test
  SOURCES det_file_test.cc detector_test.cc detection_eval_test.cc builtin_test.cc darknet_test.cc
  LIBS cuetrack_detection opencv_imgcodecs opencv_imgproc opencv_videoio)
