# cuetrackd default configuration: every key is documented in docs/config.md.
# The default feed is PETS09-S2L1 (vtest.avi from Debian's opencv-doc), run
# with the built-in detector, as a live camera would be.
source:
  name: vtest
  uri: /usr/share/doc/opencv-doc/examples/data/vtest.avi
  kind: auto
  loop: false

detector:
  kind: builtin

# The best measured model of docs/accuracy.md: the MDP lifecycle with the
# hand-crafted similarity and colour histograms. It measured above the paper's
# full model with the committed models; the full model is
#   features: {kind: cnn, model: models/appearance_cnn_b1.onnx}
#   tracker: {lifecycle: mdp, similarity: learned, learned: {model_dir: models}}
# (on a source without images it picks the pixel-free model target_MI.ctw).
features:
  kind: histogram

tracker:
  lifecycle: mdp
  similarity: handcrafted
  # Chosen for this row by bench/tune_tracker.py on the training sequences (docs/tracker-tuning.md).
  mdp:
    search_widths: 2
    ambiguity_weight: 0
    track_min_iou: 0.3
    camera_motion_min_targets: 3

pipeline:
  max_in_flight: 4
  live_queue: 2
  threads: 2

server:
  host: 127.0.0.1
  port: 7878
  slow_client_policy: disconnect

output:
  mot_file: ""

log:
  level: info
