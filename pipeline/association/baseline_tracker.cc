#include "pipeline/association/baseline_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "core/clock.h"
#include "core/error.h"
#include "pipeline/association/lifecycle_common.h"
#include "pipeline/targets/geometry.h"

namespace cuetrack {

BaselineTracker::BaselineTracker(const TrackerConfig& cfg, std::unique_ptr<Similarity> similarity)
    : cfg_(cfg),
      kf_(cfg.kalman),
      sim_(std::move(similarity)) {}

BaselineTracker::~BaselineTracker() = default;

void BaselineTracker::match_group() {
  const std::size_t rows = cost_.rows, cols = cost_.cols;
  for (std::size_t j = 0; j < cols; ++j)
    if (target_of_det_[j] >= 0)
      for (std::size_t i = 0; i < rows; ++i) cost_.at(i, j) = CostMatrix::kForbidden;

  // Gating leaves the matrix sparse: targets and detections fall into
  // independent clusters (connected through allowed pairs). The optimum
  // (max cardinality, then min cost) of the whole is the union of the
  // clusters' optima, and solving them apart turns the O(n^2 m) Hungarian
  // into a sum over small blocks. Union-find over rows [0, rows) and
  // columns [rows, rows + cols).
  parent_.resize(rows + cols);
  for (std::size_t k = 0; k < parent_.size(); ++k) parent_[k] = int(k);
  auto root = [&](int k) {
    while (parent_[std::size_t(k)] != k) {
      parent_[std::size_t(k)] = parent_[std::size_t(parent_[std::size_t(k)])];
      k = parent_[std::size_t(k)];
    }
    return k;
  };
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < cols; ++j) {
      if (!std::isfinite(cost_.at(i, j))) continue;
      const int a = root(int(i)), b = root(int(rows + j));
      if (a != b) parent_[std::size_t(std::max(a, b))] = std::min(a, b);
    }
  // Members ordered by (cluster root, index): deterministic, and each
  // cluster keeps the original row and column order.
  order_.clear();
  for (std::size_t k = 0; k < rows + cols; ++k) {
    const int r = root(int(k));
    if (r != int(k) || k < rows) order_.push_back({r, int(k)});
  }
  std::sort(order_.begin(), order_.end());
  for (std::size_t s = 0; s < order_.size();) {
    std::size_t e = s;
    sub_rows_.clear();
    sub_cols_.clear();
    for (; e < order_.size() && order_[e].first == order_[s].first; ++e) {
      const std::size_t k = std::size_t(order_[e].second);
      if (k < rows) sub_rows_.push_back(int(k));
      else sub_cols_.push_back(int(k - rows));
    }
    s = e;
    if (sub_rows_.empty() || sub_cols_.empty()) continue;
    sub_.rows = sub_rows_.size();
    sub_.cols = sub_cols_.size();
    sub_.cost.resize(sub_.rows * sub_.cols);
    for (std::size_t a = 0; a < sub_.rows; ++a)
      for (std::size_t b = 0; b < sub_.cols; ++b)
        sub_.at(a, b) = cost_.at(std::size_t(sub_rows_[a]), std::size_t(sub_cols_[b]));
    const std::vector<int>& r2c = solver_.solve(sub_);
    for (std::size_t a = 0; a < r2c.size(); ++a) {
      if (r2c[a] < 0) continue;
      const int t = group_idx_[std::size_t(sub_rows_[a])], d = sub_cols_[std::size_t(r2c[a])];
      det_of_target_[std::size_t(t)] = d;
      target_of_det_[std::size_t(d)] = t;
    }
  }
}

Target& BaselineTracker::spawn(const Detection& d, int frame) {
  std::unique_ptr<Target> t = take_target(spare_, std::size_t(cfg_.history_length));
  init_target(*t, next_id_++, d, frame, kf_, cfg_.feature_momentum);
  t->status = cfg_.baseline.min_hits <= 1 ? TargetStatus::Confirmed : TargetStatus::Tentative;
  live_.push_back(std::move(t));
  return *live_.back();
}

void BaselineTracker::absorb(Target& t, const Detection& d, int frame) {
  kf_.update(t.kalman, d.box);
  push_observation(t, d, frame, cfg_.feature_momentum);
  ++t.hits;
  ++t.hit_streak;
  t.time_since_update = 0;
  t.last_seen_frame = frame;
  t.score = d.score;
  if (t.status == TargetStatus::Tentative && t.hit_streak >= cfg_.baseline.min_hits) t.status = TargetStatus::Confirmed;
}

void BaselineTracker::update(FramePacket& p) {
  double scoring_ms = 0;
  // Frames without a packet (a gap in the numbering) still advance the motion model.
  const int prev_frame = clock_.last_frame;
  const int steps = clock_.advance(p);
  p.tracks.clear();
  p.ended.clear();
  const std::vector<Detection>& dets = p.detections;

  {
    const auto t0 = stage_clock().now();
    sim_->begin_frame(p);
    scoring_ms += stage_clock().ms_since(t0);
  }

  // 1. Predict every target to this frame. Beyond max_age + 1 steps the
  //    target dies anyway, so the loop is bounded.
  const int predict_steps = std::min(steps, cfg_.baseline.max_age + 1);
  for (auto& t : live_) {
    for (int s = 0; s < predict_steps; ++s) kf_.predict(t->kalman);
    t->predicted = t->kalman.box();
    t->time_since_update += steps;
    t->age += steps;
  }

  const std::size_t n = live_.size();
  det_of_target_.assign(n, -1);
  target_of_det_.assign(dets.size(), -1);

  // 2. Match in groups, so that a target seen in the previous frame gets
  //    first claim on its detection and a coasting target (whose gate is
  //    wider) cannot take it away: (a) targets matched at the previous
  //    frame, (b) coasting targets, both with the similarity; (c) what is
  //    left of both, by IoU with the last observed box.
  for (int pass = 0; pass < 3; ++pass) {
    if (pass == 2 && !cfg_.baseline.second_stage) break;
    group_.clear();
    group_idx_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const Target& t = *live_[i];
      const bool recent = t.last_seen_frame == prev_frame;
      const bool take = pass == 0 ? recent : pass == 1 ? !recent : det_of_target_[i] < 0;
      if (!take) continue;
      group_.push_back(&t);
      group_idx_.push_back(int(i));
    }
    if (group_.empty() || dets.empty()) continue;
    const auto t0 = stage_clock().now();
    if (pass < 2) sim_->score(group_, dets, cost_);
    else last_box_iou_cost(group_, dets, cfg_.baseline.second_stage_min_iou, cost_);
    scoring_ms += stage_clock().ms_since(t0);
    match_group();
  }

  // 3. Lifecycle: correct matched targets, let the others coast or die.
  dead_.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    Target& t = *live_[i];
    if (det_of_target_[i] >= 0) {
      absorb(t, dets[std::size_t(det_of_target_[i])], p.frame);
      continue;
    }
    t.hit_streak = 0;
    const bool die = t.status == TargetStatus::Tentative || t.time_since_update > cfg_.baseline.max_age ||
                     (cfg_.kill_outside_frame && outside_frame(t.predicted, p.width, p.height));
    if (die) dead_[i] = 1;
  }

  // 4. Report the survivors (creation order), then end the dead.
  for (std::size_t i = 0; i < n; ++i) {
    Target& t = *live_[i];
    if (dead_[i]) continue;
    TrackOutput out;
    if (t.time_since_update == 0) {
      const Detection& d = dets[std::size_t(det_of_target_[i])];
      // As SORT: in the first min_hits frames of a stream targets are
      // reported at once, or the start of every sequence would be lost.
      const bool tracked = t.status == TargetStatus::Confirmed || clock_.frames_seen <= cfg_.baseline.min_hits;
      out.state = tracked ? TrackState::Tracked : TrackState::Tentative;
      out.box = cfg_.report_filtered_box ? t.kalman.box() : d.box;
      out.score = d.score;
    } else {
      out.state = TrackState::Lost;
      out.box = t.predicted;
      out.score = t.score * std::pow(cfg_.lost_score_decay, t.time_since_update);
    }
    report_track(t, out, p, next_public_id_);
    const int di = det_of_target_[i];
    sim_->on_target_updated(t, di >= 0 ? &dets[std::size_t(di)] : nullptr);
  }
  std::size_t w = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (dead_[i]) {
      end_target(*live_[i], *sim_, p);
      spare_.push_back(std::move(live_[i]));
    } else {
      if (w != i) live_[w] = std::move(live_[i]);
      ++w;
    }
  }
  live_.resize(w);

  // 5. Births: every unmatched usable detection starts a target.
  for (std::size_t j = 0; j < dets.size(); ++j) {
    if (target_of_det_[j] >= 0 || !usable_box(dets[j].box)) continue;
    Target& t = spawn(dets[j], p.frame);
    sim_->on_target_created(t, dets[j]);
    TrackOutput out;
    out.box = dets[j].box;
    out.score = dets[j].score;
    const bool tracked = t.status == TargetStatus::Confirmed || clock_.frames_seen <= cfg_.baseline.min_hits;
    out.state = tracked ? TrackState::Tracked : TrackState::Tentative;
    report_track(t, out, p, next_public_id_);
  }

  p.stage_ms[int(Stage::Scoring)] = scoring_ms;  // the caller books the rest as association
}

void BaselineTracker::finish(FramePacket& last) {
  for (auto& t : live_) {
    end_target(*t, *sim_, last);
    spare_.push_back(std::move(t));
  }
  live_.clear();
}


TrackerSnapshot BaselineTracker::snapshot() const {
  TrackerSnapshot s;
  s.lifecycle = "baseline";
  fill_snapshot_clock(s, clock_, next_id_, next_public_id_);
  s.targets.reserve(live_.size());
  for (const auto& t : live_) {
    s.targets.push_back(snapshot_target(*t, int(t->status)));
    sim_->save_target(t->id, s.targets.back().extra);
  }
  return s;
}

void BaselineTracker::restore(const TrackerSnapshot& s) {
  check_restore(s, "baseline", clock_, live_.size());
  for (const TargetSnapshot& ts : s.targets)
    if (ts.state != int(TargetStatus::Tentative) && ts.state != int(TargetStatus::Confirmed))
      throw InputError(s.source + ": snapshot target " + std::to_string(ts.id) + ": state " + std::to_string(ts.state) +
                       " is not a baseline status");
  restore_clock(s, clock_, next_id_, next_public_id_);
  try {
    for (const TargetSnapshot& ts : s.targets) {
      std::unique_ptr<Target> t = take_target(spare_, std::size_t(cfg_.history_length));
      restore_target(ts, *t);
      t->status = TargetStatus(ts.state);
      live_.push_back(std::move(t));
      sim_->restore_target(*live_.back(), ts.extra.data(), ts.extra.size());
    }
  } catch (...) {  // all or nothing: back to a fresh tracker (the ids stay raised)
    for (auto& t : live_) {
      sim_->on_target_removed(t->id);
      spare_.push_back(std::move(t));
    }
    live_.clear();
    clock_ = FrameClock{};
    throw;
  }
}

}  // namespace cuetrack
