// Box tests and IoU costs on targets that the lifecycles use (and the
// hand-crafted similarity's gate reuses): whether a box can seed or correct a
// Kalman state, how much of it is inside the frame, and the baseline's
// second-stage cost on the last observed box.
#pragma once

#include <vector>

#include "core/box.h"
#include "core/hungarian.h"
#include "pipeline/frame.h"
#include "pipeline/targets/target.h"

namespace cuetrack {

// True when the box can seed or correct a Kalman state: finite, w > 0, h > 0.
bool usable_box(const Box& b);

// The fraction of b's area inside a W x H image; 1 when the size is unknown
// (W or H <= 0) or the box is empty. The MDP's exit test.
double inside_fraction(const Box& b, int W, int H);

// Pure IoU cost between the target's last observed box and the detection:
// 1 - IoU, +inf below min_iou. The baseline's second-stage (leftover) match,
// which recovers targets whose Kalman extrapolation went astray.
void last_box_iou_cost(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                       double min_iou, CostMatrix& cost);

}  // namespace cuetrack
