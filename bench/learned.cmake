# Learned similarity: CNN per crop, LSTM + scoring per pair, a full frame.
add_executable(learned_bench ${CMAKE_CURRENT_LIST_DIR}/learned_bench.cc)
target_link_libraries(learned_bench PRIVATE cuetrack_scoring cuetrack_features opencv_core
  benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(learned_bench PRIVATE
  CUETRACK_SOURCE_DIR="${CMAKE_SOURCE_DIR}" CUETRACK_SHARED_DIR="${CUETRACK_SHARED_DIR}")
