// Detection input: where the per-frame person boxes come from.
//
//   * "file":    a MOTChallenge det.txt, loaded once and indexed by frame
//                (public detections for benchmark sequences);
//   * "builtin": cuetrack's own detector for live feeds without a det.txt
//                (moving-region proposals on a static camera, see builtin.h);
//   * "darknet": a user-supplied Darknet (YOLO) person detector run through
//                cv::dnn. Never the default: the product does not ship or
//                depend on third-party weights.
//
// Scores stay on the source's own scale (MOT15 ACF -0.5..140, DPM -0.5..5,
// modern detectors and the built-in one 0..1). No threshold is ever assumed:
// `min_score` defaults to -infinity (keep everything) and must be set
// explicitly by whoever knows the scale of their detector.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/frame.h"

namespace cuetrack {

class Detector {
 public:
  virtual ~Detector();
  // Boxes for `frame` (1-based, as in MOTChallenge files). `bgr` may be empty
  // for sources without pixels; detectors that need pixels then throw
  // InputError. Detectors that keep state (background models) expect frames
  // in order; they must give identical output for identical input.
  virtual std::vector<Detection> detect(const cv::Mat& bgr, int frame) = 0;
  virtual std::string name() const = 0;
};

// Parameters of the built-in detector. Lengths are in pixels of the full
// frame unless said otherwise. Defaults are tuned on PETS 2009 (768x576, a
// static elevated camera, people 50..130 px tall) and documented in
// docs/detector.md; they are meant to be generic for static cameras.
struct BuiltinDetectorConfig {
  // Work on a downscaled copy: cost falls with the square of this factor.
  double scale = 0.5;                 // (0, 1]
  // MOG2 background model (on the downscaled frame).
  int history = 300;                  // frames; learning rate 1/min(n, history)
  double var_threshold = 12.0;        // squared Mahalanobis distance
  bool detect_shadows = true;         // shadows are dropped, not foreground
  // Weight share of the Gaussians that count as background. Lower keeps
  // people who walk the same path one after another (a queue, a corridor)
  // from being learnt as background.
  double background_ratio = 0.5;      // (0, 1]; OpenCV's default is 0.9
  // Cap on MOG2's rate: frame n learns at min(1/min(n, history), this).
  // Lower keeps someone arriving in the first frames from being absorbed,
  // but keeps first-frame ghosts longer (1.0 = plain MOG2, best on PETS).
  double max_learning_rate = 1.0;     // (0, 1]
  // Frames during which the background model learns but nothing is reported
  // (the first frame is all background for MOG2 anyway).
  int warmup_frames = 1;
  // Expected person shape: height / width of a standing person's box.
  double aspect = 2.6;                // > 1
  // Size limits for a reported box (full-frame pixels; 0 max = frame height).
  double min_height = 30.0;
  double max_height = 0.0;
  // Minimum fraction of foreground pixels inside a reported box.
  double min_fill = 0.30;             // [0, 1]
  // Foreground silhouettes are tighter than annotated person boxes: each
  // reported box grows by pad_x * width on both sides and pad_y * height at
  // top and bottom (measured on PETS09-S3MF1, docs/detector.md).
  double pad_x = 0.08;                // [0, 1]
  double pad_y = 0.04;                // [0, 1]
  // Perspective: expected height h(y) = a * y_bottom + b, learnt online
  // from blobs that look like single people (after MOG2's first 15 frames).
  // `learn_perspective` = false uses the fixed (persp_a in (-1, 4), persp_b)
  // below; persp_a = persp_b = 0 with learning off means no prior (blobs
  // are then never split by size).
  bool learn_perspective = true;
  double persp_a = 0.0;
  double persp_b = 0.0;
  int persp_min_samples = 15;         // samples before the learnt model is used

  bool operator==(const BuiltinDetectorConfig&) const = default;
};

struct DetectorConfig {
  std::string kind = "builtin";       // "file" | "builtin" | "darknet"
  std::string det_file;               // kind=file: path to det.txt (required)
  // Detections scoring below this are dropped. Default: keep all, since
  // scales differ between detectors (see top of file).
  double min_score = -std::numeric_limits<double>::infinity();
  // The detector's family, which picks the MDP's learned Active policy
  // (pipeline/association/active_policy.h, choose_active_policy): auto |
  // none | a family name | a policy file. policy_dir (not a key) is where the
  // family names' files are, resolved like the other model paths.
  std::string family = "auto";
  std::string policy_dir = "models/active";
  BuiltinDetectorConfig builtin;
  // kind=darknet: a person detector in Darknet format (e.g. a YOLO body
  // detector). Class `darknet_class` of its output is taken as "person".
  std::string darknet_cfg;
  std::string darknet_weights;
  int darknet_input = 320;            // network input side, multiple of 32
  int darknet_class = 0;
  double darknet_nms = 0.45;          // IoU for non-maximum suppression

  bool operator==(const DetectorConfig&) const = default;
};

// Builds the detector described by `cfg`. Throws InputError for bad values;
// the message names the key ("detector.kind: unknown value 'x' (expected
// file|builtin|darknet)"), or the file and line for a malformed det.txt.
std::unique_ptr<Detector> make_detector(const DetectorConfig& cfg);

// Checks `cfg` without building anything (same errors as make_detector,
// except those that need to read files).
void validate(const DetectorConfig& cfg);

}  // namespace cuetrack
