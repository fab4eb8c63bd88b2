# Association stage: TrackerConfig, the Tracker seam and the baseline lifecycle.
add_library(cuetrack_association STATIC
  tracker.cc
  baseline_tracker.cc
)
target_link_libraries(cuetrack_association PUBLIC cuetrack_scoring cuetrack_frame cuetrack_core)
