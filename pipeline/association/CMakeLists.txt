# Association stage: TrackerConfig, the Tracker seam, the baseline lifecycle
# and the MDP lifecycle (its optical-flow tracker is in pipeline/targets).
add_library(cuetrack_association STATIC
  tracker.cc
  lifecycle_common.cc
  baseline_tracker.cc
  mdp_tracker.cc
  active_policy.cc
  tracker_snapshot.cc
)
target_link_libraries(cuetrack_association PUBLIC cuetrack_scoring cuetrack_targets cuetrack_frame cuetrack_core
  PRIVATE nlohmann_json::nlohmann_json)
