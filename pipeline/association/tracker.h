// The association stage: a Tracker turns each frame's detections into
// identities (p.tracks) and reports the tracks that ended (p.ended).
//
// Seams: make_tracker() picks the lifecycle (`lifecycle`: the baseline now,
// the paper's MDP later) and the similarity (`similarity`: hand-crafted now,
// the learned LSTM model later). Both are plain string keys so a config file
// can switch them without code changes elsewhere.
#pragma once

#include <limits>
#include <memory>
#include <string>

#include "pipeline/association/tracker_snapshot.h"
#include "pipeline/frame.h"

namespace cuetrack {

class Similarity;

// Every threshold and duration of the tracker; durations are in frames.
// Keys are named "tracker.<field>" in errors and in config files; the
// defaults are documented in docs/tracker.md.
struct TrackerConfig {
  std::string lifecycle = "baseline";     // Tracker implementation: "baseline" | "mdp" (docs/mdp.md)
  std::string similarity = "handcrafted";  // Similarity implementation: "handcrafted" | "learned"

  // Lifecycle.
  int min_hits = 3;   // consecutive matches before a target is born (>= 1)
  int max_age = 30;   // frames a born target may coast unmatched before it dies (>= 1)
  bool second_stage = true;          // match leftovers by IoU with the last observed box
  double second_stage_min_iou = 0.5;  // IoU a second-stage pair needs, in (0, 1]
  bool kill_outside_frame = true;     // a coasting target whose predicted box left the image dies
  bool report_filtered_box = true;    // Tracked box: Kalman-corrected (true) or the raw detection
  double lost_score_decay = 0.9;      // reported score of a Lost target: last score * decay^frames missed, in [0, 1]

  // Target memory.
  int history_length = 30;        // observations kept per target (>= 1)
  double feature_momentum = 0.9;  // running mean feature: m * old + (1 - m) * new, in [0, 1)

  // Motion (Kalman), noise relative to the box height.
  double kalman_std_position = 1.0 / 20.0;   // > 0
  double kalman_std_velocity = 1.0 / 160.0;  // > 0

  // Hand-crafted similarity (see pipeline/scoring/similarity.h).
  double iou_weight = 1.0;             // >= 0
  double center_weight = 0.5;          // >= 0
  double appearance_weight = 1.0;      // >= 0; iou_weight + center_weight > 0
  double gate_min_iou = 0.3;           // [0, 1]
  double gate_max_center_dist = 0.2;   // >= 0, in predicted box heights
  double gate_center_growth = 0.1;     // >= 0, per extra missed frame
  double gate_max_height_ratio = 1.6;  // >= 1
  double gate_min_appearance = 0.5;    // [0, 1]

  // Learned similarity (similarity: learned; docs/learned-model.md). The
  // model file is learned_model when set, else
  // <learned_model_dir>/target_<learned_cues>[_fcO|_fcall].ctw from
  // learned_cues and learned_variant (lstm | fcO | fcall, the Table-2 variants).
  std::string learned_model;                 // explicit CTW1 target model ("" = from dir/cues/variant)
  std::string learned_model_dir = "models";  // where the trained models are
  std::string learned_cues = "AMI";          // any non-empty subset of A, M, I, in that order
  std::string learned_variant = "lstm";      // lstm | fcO | fcall
  // Pairs without appearance features (no pixels): this model, without A ("" = <dir>/target_<cues without A>.ctw
  // when that file exists; "none" = no fallback, such pairs throw).
  std::string learned_model_no_appearance;
  // Frame rate for the motion cue (velocities in box heights per second), > 0;
  // 0 (the default): the source's own rate (build_pipeline sets it from the
  // source: seqinfo frameRate, the video's fps), 25 when the source has none.
  double learned_fps = 0;
  int learned_window = 6;           // history steps fed to the networks, [1, 1000] (trained with 6)
  // The pre-filter gate and the probability floor were chosen on the training
  // sequences under the MDP (docs/accuracy.md, "Tuning protocol"): the
  // models' p(match) is close to 1 for most pairs inside a wide gate, so
  // the gate, not the threshold, decides how far a Lost target may jump.
  // learned_min_prob, mdp_search_widths / _growth and mdp_ambiguity_weight: chosen by
  // bench/tune_tracker.py on the training sequences (docs/tracker-tuning.md).
  double learned_min_prob = 0.8;    // pairs with p(match) below are forbidden, [0, 1]
  bool learned_prefilter = true;    // never score pairs outside the hand-crafted position / height gates
  double learned_gate_min_iou = 0.3;          // pre-filter: IoU that passes the position gate, [0, 1]
  double learned_gate_max_center_dist = 0.2;  // ... or centre distance in predicted heights, >= 0

  // MDP lifecycle (lifecycle: mdp; docs/mdp.md). Active -> Tracked | Inactive,
  // Tracked <-> Lost, Lost -> Inactive. Also read: similarity keys (Lost
  // targets), history_length, feature_momentum, kalman_*, kill_outside_frame,
  // report_filtered_box, lost_score_decay.
  int mdp_active_frames = 3;  // consecutive matched frames (birth included) that accept an Active target, [1, 1000]
  // Acceptance also needs the mean detection score of those frames >= this,
  // in the detector's own units (MOT15 ACF ~ -0.5..140, DPM -0.5..5, modern
  // 0..1). -inf (the default): scores are not read, only consistency counts.
  double mdp_accept_min_score = -std::numeric_limits<double>::infinity();
  // The learned Active policy (pipeline/association/active_policy.h): accept
  // only when the mean policy probability of those frames reaches its
  // threshold. Not a key: build_pipeline sets it from detector.family when
  // mdp_accept_min_score is -inf (a finite one overrides the policy). "" = none.
  std::string mdp_active_policy;
  double mdp_track_min_iou = 0.5;   // IoU(flow- or Kalman-predicted box, detection) that supports a Tracked/Active target, (0, 1]
  int mdp_max_unsupported = 1;      // frames a Tracked target follows the optical flow alone before it is Lost, [0, 1000]
  int mdp_max_unsupported_no_pixels = 1;  // the same when Kalman prediction stands in for the flow (no pixels), [0, 1000]
  int mdp_max_lost = 50;            // frames a target may stay Lost before it becomes Inactive (at mdp_max_lost_fps), [1, 100000]
  // mdp_max_lost counts frames at this rate; a source of another rate (learned_fps, set from the
  // source) scales it: round(mdp_max_lost * fps / mdp_max_lost_fps), >= 1. 0: not scaled. >= 0.
  double mdp_max_lost_fps = 30;
  double mdp_exit_min_inside = 0.95;  // a target without a detection whose box is less than this fraction inside the image exits (Inactive), [0, 1]; 0: off
  // Lost association in MDP's search region: every unclaimed detection whose centre lies within
  // (mdp_search_widths + mdp_search_growth * (frames Lost - 1)) target widths of the target's
  // predicted centre, with min(h_det, h_target) / max(...) >= mdp_search_min_height_ratio, is
  // scored by the similarity; the Hungarian minimises total cost, an unmatched target costing
  // the similarity's acceptance threshold (learned: 1 - learned_min_prob).
  double mdp_search_widths = 1.0;            // > 0 (MDP's 3 measured worse on the training sequences)
  double mdp_search_growth = 0.05;           // >= 0, widths per extra frame Lost
  double mdp_search_min_height_ratio = 0.6;  // (0, 1]
  // Tracked targets where geometry is ambiguous: pairs with IoU(Kalman box, detection) >=
  // mdp_ambiguity_min_iou link targets and detections; in a group of more than one target or
  // detection the cost is (1 - w)(1 - IoU) + w * similarity cost (the similarity may forbid a
  // pair), w = mdp_ambiguity_weight. 0: IoU alone everywhere (pairs >= mdp_track_min_iou).
  double mdp_ambiguity_min_iou = 0.3;  // (0, 1]
  double mdp_ambiguity_weight = 0.25;  // [0, 1] (chosen on the training sequences)
  double mdp_birth_max_iou = 0.5;   // an unexplained detection overlapping a Tracked target more than this starts nothing, (0, 1]
  int mdp_flow_grid = 10;           // optical flow: grid points per box side, [2, 50]
  int mdp_flow_window = 15;         // Lucas-Kanade window side (pixels), [3, 101]
  int mdp_flow_levels = 3;          // pyramid levels above the base, [0, 8]
  double mdp_flow_max_fb_error = 2.0;     // forward-backward error (pixels) above which a point is dropped, > 0
  double mdp_flow_min_reliable = 0.25;    // flow fails below this fraction of reliable points, (0, 1]
  double mdp_flow_max_scale_change = 1.3; // flow fails when the box scales by more than this (or 1/this) in a frame, >= 1
  // Templates a Tracked target without a detection is followed from, [1, 10]: 1, from the previous
  // frame's box; MDP's 10 (its agreement rule, mdp_tracker.h) measured lower on the image sequences (docs/mdp.md).
  int mdp_templates = 1;

  bool operator==(const TrackerConfig&) const = default;
};

// learned_fps when neither the config nor the source gives a frame rate.
inline constexpr double kDefaultLearnedFps = 25;

// Throws InputError naming the first bad key ("tracker.max_age: must be >= 1, got 0").
void validate(const TrackerConfig& cfg);

class Tracker {
 public:
  virtual ~Tracker();
  // One frame, in increasing frame order, from one thread at a time. Reads
  // p.detections (filtered by the detector stage; `feature` filled when the
  // frame has pixels); replaces p.tracks and p.ended; records its scoring
  // time into p.stage_ms[Scoring] (the caller times the whole update: the
  // pipeline runner books the rest as association). Throws InputError
  // when frame numbers do not increase within a segment (p.segment); a new
  // segment starts them over, after the caller ended every target with
  // finish() (Pipeline does; ids keep growing).
  virtual void update(FramePacket& p) = 0;
  // End of stream: every remaining track ends, appended to last.ended
  // (`last` is the packet of the last frame, already passed to update()).
  virtual void finish(FramePacket& last) = 0;

  // Identities across restarts (tracker_snapshot.h; docs/faults.md). The
  // state after the last update(): live targets with their histories and
  // lifecycle state, the id counters, the frame clock. Cheap enough to take
  // between two frames (copies, no I/O); source and config are the caller's.
  virtual TrackerSnapshot snapshot() const = 0;
  // Before the first update(): go on from `s` as if its frames had run here.
  // The next packet must be segment 0 with a frame above s.last_frame (the
  // daemon offsets a restarted source's numbers). The id counters only rise
  // (a snapshot without targets restores ids alone). Throws InputError when
  // `s` is another lifecycle's, or its extra state does not fit this tracker.
  virtual void restore(const TrackerSnapshot& s) = 0;
};

// similarity: learned — the model file (learned_model, or the one that
// learned_model_dir / learned_cues / learned_variant name) and the fallback
// model for pairs without appearance ("" = none).
std::string learned_model_path(const TrackerConfig& cfg);
std::string learned_model_no_appearance_path(const TrackerConfig& cfg);

// The similarity named by cfg.similarity. Throws InputError on an unknown name.
std::unique_ptr<Similarity> make_similarity(const TrackerConfig& cfg);

// Validates cfg and builds the tracker named by cfg.lifecycle.
std::unique_ptr<Tracker> make_tracker(const TrackerConfig& cfg);

}  // namespace cuetrack
