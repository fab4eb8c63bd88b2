// The hand-crafted baseline lifecycle (SORT/DeepSORT-like): Kalman
// prediction, a two-group Hungarian match (recently matched targets first,
// then coasting ones), an optional IoU match of the leftovers, and simple
// birth and death rules. See docs/tracker.md.
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include "core/hungarian.h"
#include "pipeline/association/lifecycle_common.h"
#include "pipeline/association/tracker.h"
#include "pipeline/targets/kalman.h"
#include "pipeline/scoring/similarity.h"
#include "pipeline/targets/target.h"

namespace cuetrack {

class BaselineTracker final : public Tracker {
 public:
  // cfg must be valid (make_tracker validates); `similarity` must not be null.
  BaselineTracker(const TrackerConfig& cfg, std::unique_ptr<Similarity> similarity);
  ~BaselineTracker() override;

  void update(FramePacket& p) override;
  void finish(FramePacket& last) override;
  // Targets keep their TargetStatus as the snapshot state; extra: the similarity's state.
  TrackerSnapshot snapshot() const override;
  void restore(const TrackerSnapshot& s) override;

  // Introspection for tests and diagnostics.
  std::size_t live_targets() const { return live_.size(); }
  std::size_t pooled_targets() const { return spare_.size(); }
  int next_id() const { return next_id_; }
  // Public ids given so far (the reported ids are 1..ids_issued()).
  int ids_issued() const { return next_public_id_ - 1; }

 private:
  // Solves cost_ (group_ x detections) with already matched detections
  // forbidden, and records the new pairs.
  void match_group();
  Target& spawn(const Detection& d, int frame);
  void absorb(Target& t, const Detection& d, int frame);

  TrackerConfig cfg_;
  KalmanBoxFilter kf_;
  std::unique_ptr<Similarity> sim_;
  AssignmentSolver solver_;

  std::vector<std::unique_ptr<Target>> live_;   // creation order: deterministic output order
  std::vector<std::unique_ptr<Target>> spare_;  // dead targets, reused (bounded by the peak live count)
  int next_id_ = 1;
  int next_public_id_ = 1;
  FrameClock clock_;

  // Per-frame buffers, reused so a warm tracker does not allocate.
  std::vector<const Target*> group_;
  std::vector<int> group_idx_;       // live_ index of each group_ entry
  std::vector<int> det_of_target_;  // by live_ index: matched detection or -1
  std::vector<int> target_of_det_;  // by detection index: live_ index or -1
  std::vector<char> dead_;
  CostMatrix cost_;
  // Cluster decomposition of cost_ (see match_group).
  std::vector<int> parent_;
  std::vector<std::pair<int, int>> order_;  // (cluster root, row or rows + column)
  std::vector<int> sub_rows_, sub_cols_;
  CostMatrix sub_;
};

}  // namespace cuetrack
