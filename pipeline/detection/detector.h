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

#include "core/options.h"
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
  double scale = 0.5;
  // MOG2 background model (on the downscaled frame).
  int history = 300;
  double var_threshold = 12.0;
  bool detect_shadows = true;
  // Lower keeps people who walk the same path one after another (a queue, a
  // corridor) from being learnt as background. OpenCV's default is 0.9.
  double background_ratio = 0.5;
  // Lower keeps someone arriving in the first frames from being absorbed,
  // but keeps first-frame ghosts longer (1.0 = plain MOG2, best on PETS).
  double max_learning_rate = 1.0;
  int warmup_frames = 1;  // the first frame is all background for MOG2 anyway
  double aspect = 2.6;
  double min_height = 30.0;
  double max_height = 0.0;
  double min_fill = 0.30;
  // Foreground silhouettes are tighter than annotated person boxes (measured
  // on PETS09-S3MF1, docs/detector.md).
  double pad_x = 0.08;
  double pad_y = 0.04;
  // Perspective: expected height h(y) = a * y_bottom + b, learnt online
  // from blobs that look like single people (after MOG2's first 15 frames).
  // persp_a = persp_b = 0 with learning off means no prior (blobs are then
  // never split by size).
  bool learn_perspective = true;
  double persp_a = 0.0;
  double persp_b = 0.0;
  int persp_min_samples = 15;

  template <class V>
  void visit(V& v) {
    v.field("scale", scale, left_open(0, 1), "work on a copy downscaled by this factor (cost falls with its square)");
    v.field("history", history, at_least(1), "frames of the background model (learning rate 1/min(n, history))");
    v.field("var_threshold", var_threshold, greater_than(0), "MOG2 squared Mahalanobis threshold");
    v.field("detect_shadows", detect_shadows, "shadows are found and dropped from the foreground");
    v.field("background_ratio", background_ratio, left_open(0, 1),
            "MOG2 background ratio: weight share of the Gaussians that count as background");
    v.field("max_learning_rate", max_learning_rate, left_open(0, 1),
            "cap on the background learning rate: frame n learns at min(1/min(n, history), this)");
    v.field("warmup_frames", warmup_frames, at_least(0), "frames that only train the background model");
    v.field("aspect", aspect, Range{1, 10, true, true}, "expected height/width of a standing person");
    v.field("min_height", min_height, at_least(1), "smallest box height reported, pixels");
    v.field("max_height", max_height, at_least(0), "largest box height reported, pixels (0 = frame height)");
    v.check("max_height", max_height > 0 && max_height < min_height
                              ? "must be >= min_height (" + Range::num(min_height) + "), got " + Range::num(max_height)
                              : "");
    v.field("min_fill", min_fill, closed(0, 1), "least foreground fraction inside a box");
    v.field("pad_x", pad_x, closed(0, 1), "boxes are widened by this fraction of their width on each side");
    v.field("pad_y", pad_y, closed(0, 1), "boxes are heightened by this fraction of their height at top and bottom");
    v.field("learn_perspective", learn_perspective, "learn the expected person height per image row online");
    v.field("persp_a", persp_a, any_number(),
            "fixed height model h = a * y_bottom + b when not learning (a in (-1, 4); a = b = 0: no prior)");
    v.check("persp_a", !learn_perspective && (persp_a != 0 || persp_b != 0) && !(persp_a > -1 && persp_a < 4)
                           ? "must be in (-1, 4), got " + Range::num(persp_a)
                           : "");
    v.field("persp_b", persp_b, any_number(), "(see `persp_a`)");
    v.field("persp_min_samples", persp_min_samples, at_least(3), "samples before the learnt height model is used");
  }
  bool operator==(const BuiltinDetectorConfig&) const = default;
};

// Parameters of a user-supplied Darknet (YOLO) person detector (darknet.h),
// read when detector.kind is darknet.
struct DarknetDetectorConfig {
  std::string cfg;
  std::string weights;
  int input = 320;
  int person_class = 0;
  double nms = 0.45;

  template <class V>
  void visit(V& v) {
    v.field("cfg", cfg, "the network's .cfg file (required)");
    v.check("cfg", cfg.empty() ? "required when detector.kind is 'darknet'" : "");
    v.field("weights", weights, "its .weights file (required)");
    v.check("weights", weights.empty() ? "required when detector.kind is 'darknet'" : "");
    v.field("input", input, at_least(32), "network input side (a multiple of 32)");
    v.check("input", input % 32 != 0 ? "must be a positive multiple of 32, got " + std::to_string(input) : "");
    v.field("class", person_class, at_least(0), "output class taken as \"person\"");
    v.field("nms", nms, left_open(0, 1), "IoU of non-maximum suppression");
  }
  bool operator==(const DarknetDetectorConfig&) const = default;
};

// The kinds make_detector() builds, from its one registry: file, builtin, darknet.
std::vector<std::string> detector_kinds();

struct DetectorConfig {
  std::string kind = "builtin";
  std::string det_file;
  // Default: keep all, since scales differ between detectors (see top of file).
  double min_score = -std::numeric_limits<double>::infinity();
  // The detector's family, which picks the MDP's learned Active policy
  // (pipeline/association/active_policy.h, choose_active_policy). policy_dir
  // (not a key) is where the family names' files are, resolved like the
  // other model paths.
  std::string family = "auto";
  std::string policy_dir = "models/active";
  BuiltinDetectorConfig builtin;
  DarknetDetectorConfig darknet;

  template <class V>
  void visit(V& v) {
    v.field("kind", kind, Choices{detector_kinds()},
            "`file` (a MOTChallenge det.txt), `builtin` (live feeds), `darknet` (a user's Darknet model)");
    v.field("det_file", det_file,
            "`kind: file`: the det.txt, boxes matched by frame number. A MOTChallenge folder uses its "
            "`det/det.txt` by default");
    v.check("det_file", kind == "file" && det_file.empty() ? "required when detector.kind is 'file'" : "");
    v.field("min_score", min_score, any_number().or_minus_inf(),
            "drop boxes scoring below this, on the detector's own scale");
    v.field("family", family,
            "the detector family whose learned Active policy the MDP uses ([mdp.md](mdp.md#the-learned-active-policy)): "
            "`auto` (from the detector and the MOTChallenge folder name), `acf`, `dpm`, `frcnn`, `generic`, any "
            "`NAME` with `models/active/NAME.json`, a policy file path, or `none` (scores not read)");
    v.check("family", family.empty() ? "must not be empty (auto, none, a family name or a policy file)" : "");
    v.section("builtin", builtin, kind == "builtin");
    // The last argument: the old flat spelling's prefix (detector.darknet_cfg was the key of darknet.cfg).
    v.section("darknet", darknet, kind == "darknet", "darknet_");
  }
  bool operator==(const DetectorConfig&) const = default;
};

// Builds the detector described by `cfg`. Throws InputError for bad values;
// the message names the key ("detector.kind: unknown 'x' (known: file,
// builtin, darknet)"), or the file and line for a malformed det.txt.
std::unique_ptr<Detector> make_detector(const DetectorConfig& cfg);

// Checks `cfg` without building anything (same errors as make_detector,
// except those that need to read files).
void validate(const DetectorConfig& cfg);

}  // namespace cuetrack
