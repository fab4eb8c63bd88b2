// Detection quality against ground truth: one-to-one matching of boxes at an
// IoU threshold (Hungarian, core/hungarian.h), as in MOTChallenge detection
// scoring. Shared by the tests and bench/detector_eval.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include "core/box.h"

namespace cuetrack {

struct DetCounts {
  std::size_t tp = 0, fp = 0, fn = 0;
  double iou_sum = 0;  // summed IoU of the matched pairs
  DetCounts& operator+=(const DetCounts& o) {
    tp += o.tp; fp += o.fp; fn += o.fn; iou_sum += o.iou_sum;
    return *this;
  }
  double recall() const { return tp + fn ? double(tp) / double(tp + fn) : 0.0; }
  double precision() const { return tp + fp ? double(tp) / double(tp + fp) : 0.0; }
  double mean_iou() const { return tp ? iou_sum / double(tp) : 0.0; }
};

// Matches `dets` to `gt` one-to-one maximising the number of pairs with
// IoU >= min_iou, then their total IoU. Unmatched detections are false
// positives, unmatched ground truth boxes are misses. `pairs`, when given,
// receives the matched (gt index, detection index) pairs.
DetCounts match_boxes(const std::vector<Box>& gt, const std::vector<Box>& dets, double min_iou = 0.5,
                      std::vector<std::pair<int, int>>* pairs = nullptr);

}  // namespace cuetrack
