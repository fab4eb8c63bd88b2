#include "pipeline/scoring/similarity.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"

namespace cuetrack {

Similarity::~Similarity() = default;

bool usable_box(const Box& b) {
  return std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.w) && std::isfinite(b.h) && b.w > 0 &&
         b.h > 0;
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

  const double ov = iou(pb, db);
  // A target that has missed k frames has time_since_update == k after the
  // prediction for this frame; the first missed frame keeps the base gate.
  const int extra = std::max(0, t.time_since_update - 1);
  const double dist_gate = p_.gate_max_center_dist * (1.0 + p_.gate_center_growth * extra);
  const double d_norm = std::hypot(db.cx() - pb.cx(), db.cy() - pb.cy()) / pb.h;
  if (ov < p_.gate_min_iou && d_norm > dist_gate) return CostMatrix::kForbidden;

  double num = p_.iou_weight * ov + p_.center_weight * std::max(0.0, 1.0 - d_norm / dist_gate);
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

void HandcraftedSimilarity::score(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                                  CostMatrix& cost) {
  cost.rows = targets.size();
  cost.cols = dets.size();
  cost.cost.resize(cost.rows * cost.cols);
  for (std::size_t i = 0; i < targets.size(); ++i)
    for (std::size_t j = 0; j < dets.size(); ++j) cost.at(i, j) = pair_cost(*targets[i], dets[j]);
}

void last_box_iou_cost(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                       double min_iou, CostMatrix& cost) {
  cost.rows = targets.size();
  cost.cols = dets.size();
  cost.cost.resize(cost.rows * cost.cols);
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const TargetObservation* o = targets[i]->last_observation();
    for (std::size_t j = 0; j < dets.size(); ++j) {
      const double ov = (o && usable_box(dets[j].box)) ? iou(o->box, dets[j].box) : 0.0;
      cost.at(i, j) = ov >= min_iou && ov > 0 ? 1.0 - ov : CostMatrix::kForbidden;
    }
  }
}

}  // namespace cuetrack
