# Detection stage: quality (PETS09-S3MF1 ground truth) and speed (vtest.avi)
# of the built-in detector against OpenCV's HOG people detector.
add_executable(detector_eval ${CMAKE_CURRENT_LIST_DIR}/detector_eval.cc)
target_link_libraries(detector_eval PRIVATE cuetrack_detection opencv_imgcodecs opencv_imgproc opencv_videoio opencv_objdetect)
target_compile_definitions(detector_eval PRIVATE
  CUETRACK_SHARED_DIR="${CUETRACK_SHARED_DIR}" CUETRACK_VTEST="${CUETRACK_VTEST}")

add_executable(detector_bench ${CMAKE_CURRENT_LIST_DIR}/detector_bench.cc)
target_link_libraries(detector_bench PRIVATE cuetrack_detection opencv_videoio benchmark::benchmark)
target_compile_definitions(detector_bench PRIVATE CUETRACK_VTEST="${CUETRACK_VTEST}")
