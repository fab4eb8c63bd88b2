# One library per stage, in the order frames flow; the runner wires them.
add_library(cuetrack_frame STATIC frame.cc latency_stats.cc)
target_link_libraries(cuetrack_frame PUBLIC cuetrack_core opencv_core)
# ThreadSanitizer builds: OpenCV takes its thread count from OPENCV_FOR_THREADS_NUM
# in every binary that links cuetrack_frame (tsan_opencv.cc; an object file on
# each consumer's link line, so its start-up code is always linked in).
if(CUETRACK_TSAN)
  add_library(cuetrack_tsan_opencv OBJECT tsan_opencv.cc)
  target_link_libraries(cuetrack_tsan_opencv PRIVATE opencv_core INTERFACE $<TARGET_OBJECTS:cuetrack_tsan_opencv>)
  target_link_libraries(cuetrack_frame INTERFACE cuetrack_tsan_opencv)
endif()

add_subdirectory(nn)
add_subdirectory(capture)
add_subdirectory(detection)
add_subdirectory(features)
add_subdirectory(targets)
add_subdirectory(scoring)
add_subdirectory(association)
add_subdirectory(output)

# The runner: wires the stages into a oneTBB parallel_pipeline.
add_library(cuetrack_pipeline STATIC pipeline.cc)
target_link_libraries(cuetrack_pipeline
  PUBLIC cuetrack_frame cuetrack_capture cuetrack_output
         cuetrack_detection cuetrack_features cuetrack_association
  PRIVATE TBB::tbb)
