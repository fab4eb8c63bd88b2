// The paper's learned similarity (section 3): for every target t and
// detection d of a frame, the appearance (A), motion (M) and interaction (I)
// cue networks feed the target network O, which gives phi(t, d) and
// p(match); the cost handed to the Hungarian is 1 - p(match), and pairs with
// p(match) < min_prob are forbidden (+inf).
//
// What is computed where (docs/learned-model.md):
//   * per target, once per frame in which its history changed (matched):
//     each cue's LSTM over the last `window` observations, and the history
//     half of each cue's fc layer. Targets that were missed keep their cache.
//   * per detection, once per score(): the candidate branches of A and I.
//   * per pair that passes the pre-filter gate: the candidate branch of M,
//     the per-step cue features and O (batched across pairs, up to 16 per product).
// The pre-filter is the hand-crafted position / height-ratio gate, so pairs
// far apart are never run through the networks (they get +inf).
//
// Appearance is used when the detection and every history step of the
// target have a feature; otherwise the pair goes to `model_no_appearance`
// (an M/I model), and throws InputError when there is none.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pipeline/scoring/learned_model.h"
#include "pipeline/scoring/similarity.h"

namespace cuetrack {

// What is wrong with a cue set ("" = nothing): non-empty, only A, M and I, none repeated.
std::string learned_cues_problem(const std::string& cues);

// The options of `similarity: learned` (keys tracker.learned.*). The model
// file is `model` when set, else <model_dir>/target_<cues>[_fcO|_fcall].ctw
// from `cues` and `variant` (lstm | fcO | fcall, the paper's Table-2 variants).
// The pre-filter gate and the probability floor were chosen on the training
// sequences under the MDP (docs/accuracy.md, "Tuning protocol"): the models'
// p(match) is close to 1 for most pairs inside a wide gate, so the gate, not
// the threshold, decides how far a Lost target may jump. min_prob: chosen by
// bench/tune_tracker.py on the training sequences (docs/tracker-tuning.md).
struct LearnedParams {
  std::string model;
  std::string model_dir = "models";
  std::string cues = "AMI";
  std::string variant = "lstm";
  std::string model_no_appearance;
  double fps = 0;
  int window = 6;
  double min_prob = 0.9;
  bool prefilter = true;
  double gate_min_iou = 0.3;
  double gate_max_center_dist = 0.2;

  template <class V>
  void visit(V& v) {
    v.field("model", model, "explicit CTW1 target model (empty: from model_dir, cues and variant)");
    v.field("model_dir", model_dir, "where the trained models are: `<dir>/target_<cues>[_fcO|_fcall].ctw`");
    v.field("cues", cues,
            "the cues: any non-empty subset of A, M, I without repeats (the paper's Table 3); the file name uses "
            "AMI order, checked against the file's content");
    v.check("cues", learned_cues_problem(cues));
    v.field("variant", variant, Choices{{"lstm", "fcO", "fcall"}},
            "`lstm` (the paper), `fcO` (FC instead of the target LSTM, Table 2 Exp 1), `fcall` (FC for all "
            "networks, Exp 2)");
    v.field("model_no_appearance", model_no_appearance,
            "model for pairs without features (empty: `target_<cues without A>` in the dir if present; `none`: no "
            "fallback, such pairs throw)");
    v.field("fps", fps, at_least(0),
            "frame rate the motion cue assumes (velocities in box heights per second); 0: the source's own "
            "(seqinfo `frameRate`, the video's fps), 25 when it has none");
    v.field("window", window, closed(1, 1000), "history steps fed to the networks (trained with 6)");
    v.field("min_prob", min_prob, closed(0, 1),
            "pairs with p(match) below this are forbidden; under `mdp` also the acceptance threshold (an unmatched "
            "Lost target costs 1 - this in the assignment)");
    v.field("prefilter", prefilter,
            "never score pairs outside the position and height gates (the baseline lifecycle; under `mdp` the Lost "
            "targets' search region and the ambiguity groups decide which pairs are scored)");
    v.field("gate_min_iou", gate_min_iou, closed(0, 1), "pre-filter: IoU that passes the position gate");
    v.field("gate_max_center_dist", gate_max_center_dist, at_least(0),
            "pre-filter: or a centre distance below this, in predicted heights");
  }
  bool operator==(const LearnedParams&) const = default;
};

// The frame rate of the motion cue when neither the options nor the source give one.
inline constexpr double kDefaultLearnedFps = 25;

// The model file the options name, and the fallback model for pairs without appearance ("" = none).
std::string learned_model_path(const LearnedParams& p);
std::string learned_model_no_appearance_path(const LearnedParams& p);

class LearnedSimilarity final : public Similarity {
 public:
  // Validates the options and loads the model files; throws InputError naming the file and tensor, or the
  // key. `gates`: the hand-crafted similarity's options, whose centre growth and height ratio the
  // pre-filter shares (its position gate is gate_min_iou / gate_max_center_dist of `p`).
  explicit LearnedSimilarity(const LearnedParams& p, const HandcraftedParams& gates = {});
  ~LearnedSimilarity() override;

  void begin_frame(const FramePacket& p) override;
  void score(const std::vector<const Target*>& targets, const std::vector<Detection>& dets, CostMatrix& cost) override;
  // Every candidate is run through the networks (no pre-filter gate): the caller's region decides what is scored.
  void score_candidates(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                        CostMatrix& cost) override;
  // 1 - min_prob.
  double accept_cost() const override;
  void on_target_created(const Target& t, const Detection& det) override;
  void on_target_updated(const Target& t, const Detection* det) override;
  void on_target_removed(int id) override;
  // Shifts the target's observations (the motion cue's positions; its history velocities stay as they are).
  void on_target_shifted(int id, double dx, double dy) override;
  // The target's observation window: frame, centre, height, feature and occupancy grid of each step.
  void save_target(int id, std::vector<double>& out) const override;
  void restore_target(const Target& t, const double* data, std::size_t n) override;

  const LearnedModel& model() const;
  const LearnedModel* model_no_appearance() const;
  // p(match) of the last score() call, targets x detections, row-major; NaN where not scored.
  const std::vector<float>& last_probabilities() const;
  // The inputs the networks see for (target, detection) in the current frame (tests and tools).
  // `dets` must be the frame's detections; needs the target's state (created and not removed).
  PairInputs pair_inputs(int target_id, std::size_t det_index, const std::vector<Detection>& dets,
                         bool with_appearance) const;
  // Live per-target states (for tests: freed on removal).
  std::size_t live_states() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cuetrack
