#include "pipeline/detection/detection_eval.h"

#include "core/hungarian.h"

namespace cuetrack {

DetCounts match_boxes(const std::vector<Box>& gt, const std::vector<Box>& dets, double min_iou,
                      std::vector<std::pair<int, int>>* pairs) {
  if (pairs) pairs->clear();
  DetCounts c;
  CostMatrix m(gt.size(), dets.size(), CostMatrix::kForbidden);
  for (std::size_t g = 0; g < gt.size(); ++g)
    for (std::size_t d = 0; d < dets.size(); ++d) {
      double v = iou(gt[g], dets[d]);
      if (v >= min_iou) m.at(g, d) = 1.0 - v;  // max-cardinality first, then best overlap
    }
  std::vector<int> a = solve_assignment(m);
  for (std::size_t g = 0; g < gt.size(); ++g) {
    if (a[g] >= 0) {
      ++c.tp;
      c.iou_sum += 1.0 - m.at(g, std::size_t(a[g]));
      if (pairs) pairs->emplace_back(int(g), a[g]);
    }
  }
  c.fn = gt.size() - c.tp;
  c.fp = dets.size() - c.tp;
  return c;
}

}  // namespace cuetrack
