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

struct LearnedParams {
  std::string model;                // CTW1 target model file (e.g. models/target_AMI.ctw)
  std::string model_no_appearance;  // optional model without A, for pairs without features ("" = none)
  std::string cues;                 // optional check: the cue set the model must have ("" = any), e.g. "AMI"
  double fps = 25;                  // frame rate: velocities are box heights per second
  int window = 6;                   // history steps fed to the networks (training: 6)
  double min_prob = 0.3;            // pairs with p(match) below are forbidden
  bool prefilter = true;            // gate pairs with the hand-crafted position / height gates first
  HandcraftedParams gate;           // the pre-filter's gates (its weights and appearance gate are unused)
};

class LearnedSimilarity final : public Similarity {
 public:
  // Loads the model files; throws InputError naming the file and tensor, or the key.
  explicit LearnedSimilarity(const LearnedParams& p);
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
