#include "pipeline/targets/geometry.h"

#include <algorithm>
#include <cmath>

namespace cuetrack {

bool usable_box(const Box& b) {
  return std::isfinite(b.x) && std::isfinite(b.y) && std::isfinite(b.w) && std::isfinite(b.h) && b.w > 0 &&
         b.h > 0;
}

double inside_fraction(const Box& b, int W, int H) {
  if (W <= 0 || H <= 0 || !(b.w > 0 && b.h > 0)) return 1.0;
  const double w = std::max(0.0, std::min(b.x + b.w, double(W)) - std::max(b.x, 0.0));
  const double h = std::max(0.0, std::min(b.y + b.h, double(H)) - std::max(b.y, 0.0));
  return w * h / (b.w * b.h);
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
