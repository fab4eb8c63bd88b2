// The options of `lifecycle: baseline` (keys tracker.baseline.*; docs/tracker.md).
// A header of its own so that TrackerConfig can hold them without the tracker.
#pragma once

#include "core/options.h"

namespace cuetrack {

struct BaselineParams {
  int min_hits = 3;
  int max_age = 30;
  bool second_stage = true;
  double second_stage_min_iou = 0.5;

  template <class V>
  void visit(V& v) {
    v.field("min_hits", min_hits, at_least(1), "consecutive matches before a target is born (1 = born at once)");
    v.field("max_age", max_age, at_least(1), "frames a confirmed target may go unmatched (Lost) before it ends");
    v.field("second_stage", second_stage, "match leftovers by IoU with the last observed box");
    v.field("second_stage_min_iou", second_stage_min_iou, left_open(0, 1), "IoU a second-stage pair needs");
  }
  bool operator==(const BaselineParams&) const = default;
};

}  // namespace cuetrack
