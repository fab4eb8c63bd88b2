// The similarity seam: how well each target explains each detection.
//
// The tracker (association stage) owns the targets; once a frame it calls
//   begin_frame(p) -> score(targets, dets, cost) [one or more times]
//   -> on_target_created / on_target_updated / on_target_removed
// A learned similarity (appearance, motion and interaction LSTMs
// combined by a target LSTM) keeps its per-target recurrent state keyed by
// Target::id, advances it in on_target_updated and frees it in
// on_target_removed; score() sees all targets at once, so an interaction
// model can build each target's occupancy grid from the others.
#pragma once

#include <utility>
#include <vector>

#include "core/hungarian.h"
#include "core/options.h"
#include "pipeline/frame.h"
#include "pipeline/targets/target.h"

namespace cuetrack {

class Similarity {
 public:
  virtual ~Similarity();

  // Start of a frame, before any score(): the packet gives frame number,
  // size and pixels (when present). Default: nothing.
  virtual void begin_frame(const FramePacket& p) {}

  // Fills `cost` as targets.size() x dets.size() (resizing it; its buffer is
  // reused). cost(i, j): lower = more similar, finite values in [0, 1] for
  // the baseline; +inf = gated out, never assigned. Targets carry their
  // Kalman prediction for the current frame. Must be deterministic.
  virtual void score(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                     CostMatrix& cost) = 0;

  // Scores the caller's candidate pairs only: on entry `cost` is
  // targets.size() x dets.size(), finite where the caller wants the pair
  // scored (its search region), +inf elsewhere; on return a candidate holds
  // its cost, or +inf when the similarity rejects it, and the rest stay +inf.
  // Default: score(), then the non-candidates forbidden (so a similarity's
  // own gates still apply); the learned similarity scores every candidate.
  virtual void score_candidates(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                                CostMatrix& cost);
  // The highest cost at which a pair is accepted (the acceptance threshold a
  // tracker charges for leaving a target unmatched). Default 1.
  virtual double accept_cost() const { return 1.0; }

  // A target was born from `det` (its history holds that one observation).
  virtual void on_target_created(const Target& t, const Detection& det) {}
  // End of the frame for a live target: matched to `det`, or missed (nullptr).
  virtual void on_target_updated(const Target& t, const Detection* det) {}
  // The image moved under target `id` (the camera, estimated by the tracker): what the similarity keeps of
  // its positions shifts by (dx, dy) pixels. Default: nothing.
  virtual void on_target_shifted(int id, double dx, double dy) {}
  // The target died; its id is never used again.
  virtual void on_target_removed(int id) {}

  // Identities across restarts (pipeline/association/tracker_snapshot.h):
  // appends what the similarity keeps for target `id` to `out`, and takes
  // it back for a restored target (in place of on_target_created). Throws
  // InputError when `data` does not fit. Default: no per-target state.
  virtual void save_target(int id, std::vector<double>& out) const {}
  virtual void restore_target(const Target& t, const double* data, std::size_t n) {}

 private:
  std::vector<char> candidate_;  // score_candidates' mask, reused
};

// Appearance similarity of two L2-normalised features: their dot product,
// clamped to [0, 1]. Features are sqrt of L1-normalised histograms, so this
// is the Bhattacharyya coefficient. Returns a negative value when either is
// empty; throws InputError when their sizes differ.
double appearance_similarity(const std::vector<float>& a, const std::vector<float>& b);

// Hand-crafted baseline: a weighted mean of box overlap, centre proximity
// and appearance, behind hard gates.
struct HandcraftedParams {
  double iou_weight = 1.0;
  double center_weight = 0.5;
  double appearance_weight = 1.0;
  double gate_min_iou = 0.3;
  double gate_max_center_dist = 0.2;
  double gate_center_growth = 0.1;
  double gate_max_height_ratio = 1.6;
  double gate_min_appearance = 0.5;

  template <class V>
  void visit(V& v) {
    v.field("iou_weight", iou_weight, at_least(0), "weight of IoU with the predicted box");
    v.field("center_weight", center_weight, at_least(0),
            "weight of centre proximity, 1 - d / gate distance (d: centre distance / predicted height)");
    v.check("iou_weight", iou_weight + center_weight > 0 ? "" : "iou_weight + center_weight must be > 0 "
                                                                  "(without features only these terms remain)");
    v.field("appearance_weight", appearance_weight, at_least(0),
            "weight of the appearance similarity (Bhattacharyya coefficient), used only when both sides have features");
    v.field("gate_min_iou", gate_min_iou, closed(0, 1), "a pair needs this IoU ... (0 opens the gate)");
    v.field("gate_max_center_dist", gate_max_center_dist, at_least(0),
            "... or a centre distance below this, in predicted box heights");
    v.field("gate_center_growth", gate_center_growth, at_least(0),
            "the centre gate widens by this per missed frame after the first (also the learned pre-filter's)");
    v.field("gate_max_height_ratio", gate_max_height_ratio, at_least(1),
            "largest height ratio of a pair (also the learned pre-filter's)");
    v.field("gate_min_appearance", gate_min_appearance, closed(0, 1),
            "least appearance similarity of a pair when both sides have features");
  }
  bool operator==(const HandcraftedParams&) const = default;
};

class HandcraftedSimilarity final : public Similarity {
 public:
  explicit HandcraftedSimilarity(const HandcraftedParams& p = {}) : p_(p) {}
  void score(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
             CostMatrix& cost) override;
  // The cost of one pair (what score() writes at (i, j)).
  double pair_cost(const Target& t, const Detection& d) const;
  const HandcraftedParams& params() const { return p_; }
  // The centre gate for this target, in predicted heights (widens while coasting).
  double center_gate(const Target& t) const;

 private:
  HandcraftedParams p_;
  std::vector<std::pair<double, int>> by_x_;  // (centre x, index) of usable detections, reused
};

}  // namespace cuetrack
