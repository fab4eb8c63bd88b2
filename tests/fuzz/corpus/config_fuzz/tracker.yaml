source: {uri: seq/MOT17-09}
detector: {kind: file, det_file: det.txt, min_score: -.inf}
features: {kind: histogram, hue_bins: 8, sat_bins: 4, val_bins: 4, mean: [0.485, 0.456, 0.406], std: [0.229, 0.224, 0.225]}
tracker:
  lifecycle: mdp
  similarity: learned
  learned_cues: AMI
  learned_variant: fcO
  learned_window: 6
  mdp_accept_min_score: -inf
  mdp_flow_levels: 3
  gate_min_iou: 0.1
pipeline: {max_in_flight: 2, threads: 1}
