// The options of `lifecycle: mdp` (keys tracker.mdp.*; docs/mdp.md). Active ->
// Tracked | Inactive, Tracked <-> Lost, Lost -> Inactive. The MDP also reads
// the keys both lifecycles share (declared once, in TrackerConfig::visit,
// tracker.h) and the similarity's (Lost targets). A header of its own so that TrackerConfig can
// hold them without the tracker.
#pragma once

#include <cmath>
#include <string>

#include "core/options.h"
#include "pipeline/targets/optical_flow.h"

namespace cuetrack {

struct MdpParams {
  int active_frames = 3;
  // -inf: scores are not read, only consistency counts (or the learned Active policy decides).
  double accept_min_score = -INFINITY;
  // The learned Active policy (pipeline/association/active_policy.h): accept only when the mean policy
  // probability of those frames reaches its threshold. Not a key: build_pipeline sets it from
  // detector.family when accept_min_score is -inf (a finite one overrides the policy). "" = none.
  std::string active_policy;
  // track_min_iou and max_unsupported_no_pixels: chosen by bench/tune_tracker.py on the training sequences
  // (docs/tracker-tuning.md), with search_widths, search_growth and ambiguity_weight below.
  double track_min_iou = 0.4;
  int max_unsupported = 1;
  int max_unsupported_no_pixels = 2;
  int max_lost = 50;
  double max_lost_fps = 30;
  double exit_min_inside = 0.95;
  // Lost association in MDP's search region: every unclaimed detection whose centre lies within
  // (search_widths + search_growth * (frames Lost - 1)) target widths of the target's predicted
  // centre, with min(h_det, h_target) / max(...) >= search_min_height_ratio, is scored by the
  // similarity; the Hungarian minimises total cost, an unmatched target costing the similarity's
  // acceptance threshold (learned: 1 - learned.min_prob). search_widths / _growth and
  // ambiguity_weight: chosen by bench/tune_tracker.py on the training sequences (docs/tracker-tuning.md).
  double search_widths = 1.0;
  double search_growth = 0.0;
  double search_min_height_ratio = 0.6;
  // Tracked targets where geometry is ambiguous: pairs with IoU(Kalman box, detection) >=
  // ambiguity_min_iou link targets and detections; in a group of more than one target or detection
  // the cost is (1 - w)(1 - IoU) + w * similarity cost (the similarity may forbid a pair),
  // w = ambiguity_weight. 0: IoU alone everywhere (pairs >= track_min_iou).
  double ambiguity_min_iou = 0.3;
  double ambiguity_weight = 0.25;
  double birth_max_iou = 0.5;
  // The camera's image motion, estimated from the boxes alone: before the Tracked pass, the median offset (detection centre -
  // predicted centre) of the Tracked targets and detections that overlap each other best (mutually, IoU above
  // kMdpCameraMinIou), when there are at least this many such pairs, shifts every target's prediction (and the
  // similarity's positions: the learned motion cue's observations). 0: off. 4: chosen by bench/tune_tracker.py
  // on the training sequences (docs/tracker-tuning.md).
  int camera_motion_min_targets = 4;
  // Templates a Tracked target without a detection is followed from: 1, from the previous frame's
  // box; MDP's 10 (its agreement rule, mdp_tracker.h) measured lower on the image sequences (docs/mdp.md).
  int templates = 1;
  FlowParams flow;

  template <class V>
  void visit(V& v) {
    v.field("active_frames", active_frames, closed(1, 1000),
            "consecutive matched frames (birth included) that accept an Active target");
    v.field("accept_min_score", accept_min_score, any_number().or_minus_inf(),
            "least mean detection score of those frames, in the detector's own units (MOT15 ACF ~ -0.5..140, DPM "
            "-0.5..5, modern 0..1); a finite value overrides the learned Active policy of `detector.family` "
            "(`-inf`: the policy decides)");
    v.field("track_min_iou", track_min_iou, left_open(0, 1),
            "IoU (flow- or Kalman-predicted box, detection) that supports a Tracked or Active target (0.4 chosen on the "
            "training sequences, docs/tracker-tuning.md)");
    v.field("max_unsupported", max_unsupported, closed(0, 1000),
            "frames a Tracked target may go on optical flow alone before it is Lost");
    v.field("max_unsupported_no_pixels", max_unsupported_no_pixels, closed(0, 1000),
            "the same on Kalman prediction, without pixels (2 chosen on the training sequences)");
    v.field("max_lost", max_lost, closed(1, 100000),
            "frames Lost before Inactive (ended), counted at `max_lost_fps`");
    v.field("max_lost_fps", max_lost_fps, at_least(0),
            "the frame rate `max_lost` is given at; a source of another rate (`learned.fps`, set from the source) "
            "gets round(max_lost * fps / this), at least 1; `0`: not scaled");
    v.field("exit_min_inside", exit_min_inside, closed(0, 1),
            "a target without a detection whose box is less than this fraction inside the image exits (Inactive); "
            "`0`: off");
    v.field("search_widths", search_widths, greater_than(0),
            "a Lost target's search region: detections whose centre is within this many target widths of its "
            "predicted centre are scored by the similarity (MDP's value is 3; 1 chosen on the training sequences)");
    v.field("search_growth", search_growth, at_least(0), "the region widens by this many widths per frame Lost beyond the first");
    v.field("search_min_height_ratio", search_min_height_ratio, left_open(0, 1),
            "... and min(h_det, h_target) / max(h_det, h_target) must reach this");
    v.field("ambiguity_min_iou", ambiguity_min_iou, left_open(0, 1),
            "IoU (Kalman box, detection) that links Tracked targets and detections into groups; in a group of two "
            "or more of either the similarity weighs in");
    v.field("ambiguity_weight", ambiguity_weight, closed(0, 1),
            "in such a group a pair costs (1 - w)(1 - IoU) + w * similarity cost; `0`: IoU alone (0.25 chosen on "
            "the training sequences, docs/tracker-tuning.md)");
    v.field("birth_max_iou", birth_max_iou, left_open(0, 1),
            "a detection overlapping a Tracked box more than this starts no new target");
    v.field("camera_motion_min_targets", camera_motion_min_targets, closed(0, 1000),
            "Tracked targets needed to estimate the camera's image motion: before the Tracked pass, the median "
            "offset between each Tracked target's prediction and the detection it overlaps best (each the other's "
            "best) shifts every target's prediction and the learned motion cue's positions; `0`: off (4 chosen on the "
            "training sequences, docs/tracker-tuning.md)");
    v.field("templates", templates, closed(1, 10),  // kMdpTemplates (mdp_tracker.h)
            "templates a Tracked target without a detection is followed from by the flow: 1, from the previous "
            "frame's box; up to MDP's 10, from its boxes of the last 10 frames a detection supported, with MDP's "
            "agreement rule (docs/mdp.md)");
    v.section("flow", flow);
  }
  bool operator==(const MdpParams&) const = default;
};

}  // namespace cuetrack
