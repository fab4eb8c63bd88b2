# tracker_golden_test: golden replays of the committed golden/scene_det.txt through the runner.
cuetrack_add_test(association_test
  SOURCES tracker_test.cc baseline_tracker_test.cc baseline_tracker_alloc_test.cc tracker_golden_test.cc lifecycle_common_test.cc
  LIBS cuetrack_association cuetrack_pipeline)
# The tracker snapshot format (identities across restarts).
cuetrack_add_test(tracker_snapshot_test SOURCES tracker_snapshot_test.cc LIBS cuetrack_association)
# The MDP lifecycle (docs/mdp.md).
cuetrack_add_test(mdp_test
  SOURCES mdp_tracker_test.cc mdp_tracker_alloc_test.cc
  LIBS cuetrack_association opencv_imgproc opencv_imgcodecs)
# The learned Active policy (docs/mdp.md): parity with training/active_policy.py, the shipped policies, bad files.
cuetrack_add_test(active_policy_test
  SOURCES active_policy_test.cc
  LIBS cuetrack_association nlohmann_json::nlohmann_json)
# The learned cue decides: rendered scenes through the CNN and the committed models (docs/mdp.md).
cuetrack_add_test(mdp_cue_test
  SOURCES mdp_tracker_cue_test.cc
  LIBS cuetrack_association cuetrack_scoring cuetrack_features opencv_imgproc)
