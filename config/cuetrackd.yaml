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

# The paper's full model (docs/accuracy.md): CNN appearance features, the MDP
# lifecycle and the learned similarity A+M+I; on a source without images the
# pixel-free model (target_MI.ctw) is picked automatically.
features:
  kind: cnn
  model: models/appearance_cnn_b1.onnx

tracker:
  lifecycle: mdp
  similarity: learned
  learned_model_dir: models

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
