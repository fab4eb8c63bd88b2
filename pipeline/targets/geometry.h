// Box tests and IoU costs on targets that the lifecycles share (and the
// hand-crafted similarity's gate reuses): whether a box can seed or correct a
// Kalman state, and the baseline's second-stage cost on the last observed box.
#pragma once

#include <vector>

#include "core/box.h"
#include "core/hungarian.h"
#include "pipeline/frame.h"
#include "pipeline/targets/target.h"

namespace cuetrack {

// True when the box can seed or correct a Kalman state: finite, w > 0, h > 0.
bool usable_box(const Box& b);

// Pure IoU cost between the target's last observed box and the detection:
// 1 - IoU, +inf below min_iou. The baseline's second-stage (leftover) match,
// which recovers targets whose Kalman extrapolation went astray.
void last_box_iou_cost(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                       double min_iou, CostMatrix& cost);

}  // namespace cuetrack
