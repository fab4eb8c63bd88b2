# Association stage: TrackerConfig, the Tracker seam, the baseline lifecycle
# and the MDP lifecycle (with its optical-flow single-object tracker, whose
# source lives with the scoring stage but is built here with the MDP).
add_library(cuetrack_association STATIC
  tracker.cc
  lifecycle_common.cc
  baseline_tracker.cc
  mdp_tracker.cc
  active_policy.cc
  tracker_snapshot.cc
  ${CMAKE_SOURCE_DIR}/pipeline/scoring/optical_flow.cc
)
target_link_libraries(cuetrack_association PUBLIC cuetrack_scoring cuetrack_frame cuetrack_core
  PRIVATE opencv_video opencv_imgproc nlohmann_json::nlohmann_json)
