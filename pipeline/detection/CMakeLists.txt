# Detection stage: det.txt input, the built-in live detector, an opt-in
# Darknet detector, and detection-quality matching for tests and benches.
add_library(cuetrack_detection STATIC
  detector.cc
  det_file.cc
  builtin.cc
  darknet.cc
  detection_eval.cc
)
target_link_libraries(cuetrack_detection
  PUBLIC cuetrack_frame cuetrack_core opencv_core
  PRIVATE opencv_imgproc opencv_video opencv_dnn)
