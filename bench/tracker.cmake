# Tracker (scoring + association) benchmark and evaluation aid.
add_executable(tracker_bench ${CMAKE_CURRENT_LIST_DIR}/tracker_bench.cc)
target_link_libraries(tracker_bench PRIVATE cuetrack_association benchmark::benchmark benchmark::benchmark_main)
# Tuning aid for both lifecycles and similarities (docs/tracker.md, docs/mdp.md).
add_executable(tracker_eval ${CMAKE_CURRENT_LIST_DIR}/tracker_eval.cc)
target_link_libraries(tracker_eval PRIVATE cuetrack_config cuetrack_association cuetrack_features opencv_imgcodecs)
