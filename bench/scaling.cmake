# Cost per frame vs detections and targets, baseline and full model
# (bench/scaling_bench.cc; bench/plot_scaling.py draws docs/scaling.png).
add_executable(scaling_bench ${CMAKE_CURRENT_LIST_DIR}/scaling_bench.cc)
target_link_libraries(scaling_bench PRIVATE cuetrack_association cuetrack_features opencv_imgproc TBB::tbb
  benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(scaling_bench PRIVATE CUETRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
