#include "pipeline/scoring/similarity.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "pipeline/targets/geometry.h"

namespace cuetrack {

Similarity::~Similarity() = default;

void Similarity::score_candidates(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                                  CostMatrix& cost) {
  candidate_.resize(cost.cost.size());
  for (std::size_t k = 0; k < cost.cost.size(); ++k) candidate_[k] = std::isfinite(cost.cost[k]);
  score(targets, dets, cost);
  for (std::size_t k = 0; k < cost.cost.size(); ++k)
    if (!candidate_[k]) cost.cost[k] = CostMatrix::kForbidden;
}

double appearance_similarity(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.empty() || b.empty()) return -1.0;
  if (a.size() != b.size())
    throw InputError("tracker: appearance features differ in size (" + std::to_string(a.size()) + " vs " +
                     std::to_string(b.size()) + "); the features stage must keep one layout per source");
  double dot = 0;
  for (std::size_t k = 0; k < a.size(); ++k) dot += double(a[k]) * double(b[k]);
  return std::clamp(dot, 0.0, 1.0);
}

double HandcraftedSimilarity::pair_cost(const Target& t, const Detection& d) const {
  const Box& pb = t.predicted;
  const Box& db = d.box;
  if (!usable_box(db) || !(pb.h > 0)) return CostMatrix::kForbidden;

  const double ratio = db.h > pb.h ? db.h / pb.h : pb.h / db.h;
  if (ratio > p_.gate_max_height_ratio) return CostMatrix::kForbidden;

  const double dist_gate = center_gate(t);
  // Cheap rejections first: this runs for every target x detection pair.
  const double dx = db.cx() - pb.cx(), dy = db.cy() - pb.cy();
  const double d2 = dx * dx + dy * dy, gate_px = dist_gate * pb.h;
  const bool near = d2 <= gate_px * gate_px;
  if (!near && p_.gate_min_iou > 0 &&
      (db.x >= pb.right() || pb.x >= db.right() || db.y >= pb.bottom() || pb.y >= db.bottom()))
    return CostMatrix::kForbidden;  // disjoint: IoU 0 < gate_min_iou
  const double ov = iou(pb, db);
  if (!near && ov < p_.gate_min_iou) return CostMatrix::kForbidden;
  const double d_norm = std::sqrt(d2) / pb.h;

  const double proximity = dist_gate > 0 ? std::max(0.0, 1.0 - d_norm / dist_gate) : 0.0;
  double num = p_.iou_weight * ov + p_.center_weight * proximity;
  double den = p_.iou_weight + p_.center_weight;
  const double app = appearance_similarity(t.feature, d.feature);
  if (app >= 0) {  // both have features: the appearance term and its gate apply
    if (app < p_.gate_min_appearance) return CostMatrix::kForbidden;
    num += p_.appearance_weight * app;
    den += p_.appearance_weight;
  }
  // den > 0 is guaranteed by config validation (some weight is positive).
  return 1.0 - num / den;
}

double HandcraftedSimilarity::center_gate(const Target& t) const {
  // A target that has missed k frames has time_since_update == k after the
  // prediction for this frame; the first missed frame keeps the base gate.
  const int extra = std::max(0, t.time_since_update - 1);
  return p_.gate_max_center_dist * (1.0 + p_.gate_center_growth * extra);
}

void HandcraftedSimilarity::score(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                                  CostMatrix& cost) {
  cost.rows = targets.size();
  cost.cols = dets.size();
  cost.cost.assign(cost.rows * cost.cols, CostMatrix::kForbidden);
  // Spatial pruning, exact: a pair can only pass the position gate when the
  // centres are within the centre gate or the boxes overlap, and both imply
  // |dcx| <= max(centre gate, (w_target + w_widest_det) / 2). Detections
  // sorted by centre x (ties by index) give each target its candidate
  // window by binary search; every other pair keeps +inf, as pair_cost
  // would return. This makes a frame O(n log m + candidates), not O(n m).
  by_x_.clear();
  double max_w = 0;
  for (std::size_t j = 0; j < dets.size(); ++j) {
    if (!usable_box(dets[j].box)) continue;
    by_x_.push_back({dets[j].box.cx(), int(j)});
    max_w = std::max(max_w, dets[j].box.w);
  }
  std::sort(by_x_.begin(), by_x_.end());
  // gate_min_iou == 0 opens the position gate (IoU >= 0 always holds): no pruning.
  const bool open_gate = !(p_.gate_min_iou > 0);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const Target& t = *targets[i];
    const Box& pb = t.predicted;
    if (!(pb.h > 0)) continue;
    // Slightly widened so that rounding can never drop a pair on the edge.
    const double reach = open_gate ? std::numeric_limits<double>::infinity() : std::max(center_gate(t) * pb.h, 0.5 * (pb.w + max_w)) * (1 + 1e-9) + 1e-9;
    auto lo = open_gate ? by_x_.begin()
                        : std::lower_bound(by_x_.begin(), by_x_.end(), std::pair<double, int>{pb.cx() - reach, -1});
    for (auto it = lo; it != by_x_.end() && it->first <= pb.cx() + reach; ++it)
      cost.at(i, std::size_t(it->second)) = pair_cost(t, dets[std::size_t(it->second)]);
  }
}

}  // namespace cuetrack
