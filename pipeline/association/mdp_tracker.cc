#include "pipeline/association/mdp_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "core/clock.h"
#include "core/error.h"
#include "pipeline/targets/geometry.h"

namespace cuetrack {
namespace {

static_assert(kMdpTemplates == 10, "mdp_params.h validates tracker.mdp.templates in [1, 10]");

// Frame f's place in a ring of n frames.
int ring_index(int frame, int n) { return ((frame % n) + n) % n; }

int scaled_max_lost(const TrackerConfig& c) {
  if (!(c.mdp.max_lost_fps > 0 && c.learned.fps > 0)) return c.mdp.max_lost;
  return std::max(1, int(std::lround(c.mdp.max_lost * c.learned.fps / c.mdp.max_lost_fps)));
}

}  // namespace

const char* mdp_state_name(MdpState s) {
  switch (s) {
    case MdpState::Active: return "active";
    case MdpState::Tracked: return "tracked";
    case MdpState::Lost: return "lost";
    case MdpState::Inactive: return "inactive";
  }
  return "?";
}

MdpTracker::MdpTracker(const TrackerConfig& cfg, std::unique_ptr<Similarity> similarity)
    : cfg_(cfg),
      kf_(cfg.kalman),
      sim_(std::move(similarity)),
      flow_(cfg.mdp.flow),
      max_lost_(scaled_max_lost(cfg)) {
  if (!cfg.mdp.active_policy.empty()) policy_ = ActivePolicy::load(cfg.mdp.active_policy);
}

MdpTracker::~MdpTracker() = default;

MdpState MdpTracker::state_of(int id) const {
  for (const Slot& s : live_)
    if (id > 0 && s.t->public_id == id) return s.state;
  return MdpState::Inactive;
}

std::size_t MdpTracker::active_targets() const {
  return std::size_t(std::count_if(live_.begin(), live_.end(), [](const Slot& s) { return s.state == MdpState::Active; }));
}

MdpTracker::ActiveDecision MdpTracker::decide_active(const Target& t, int hits, double policy_prob) const {
  if (hits < cfg_.mdp.active_frames) return ActiveDecision::Wait;
  const std::size_t n = std::min(std::size_t(hits), t.history.size());
  double sum = 0;
  for (std::size_t k = t.history.size() - n; k < t.history.size(); ++k) sum += t.history[k].score;
  if (policy_ && !policy_->accept(policy_prob)) return ActiveDecision::Reject;
  return n > 0 && sum / double(n) >= cfg_.mdp.accept_min_score ? ActiveDecision::Accept : ActiveDecision::Reject;
}

void MdpTracker::tracked_cost(const std::vector<Detection>& dets) {
  const std::size_t nr = group_idx_.size(), nd = dets.size();
  cost_.rows = nr;
  cost_.cols = nd;
  cost_.cost.resize(nr * nd);
  iou_.resize(nr * nd);
  for (std::size_t i = 0; i < nr; ++i) {
    const Box& b = live_[std::size_t(group_idx_[i])].pred;
    for (std::size_t j = 0; j < nd; ++j) {
      const double o = slot_of_det_[j] < 0 && usable_box(dets[j].box) ? iou(b, dets[j].box) : 0.0;
      iou_[i * nd + j] = o;
      cost_.at(i, j) = o >= cfg_.mdp.track_min_iou ? 1.0 - o : CostMatrix::kForbidden;
    }
  }
  const double w = cfg_.mdp.ambiguity_weight, amb = cfg_.mdp.ambiguity_min_iou;
  if (!(w > 0)) return;
  // Groups linked by pairs with IoU >= amb (union-find over rows [0, nr) and columns [nr, nr + nd)).
  parent_.resize(nr + nd);
  for (std::size_t k = 0; k < parent_.size(); ++k) parent_[k] = int(k);
  auto root = [&](int k) {
    while (parent_[std::size_t(k)] != k) k = parent_[std::size_t(k)] = parent_[std::size_t(parent_[std::size_t(k)])];
    return k;
  };
  bool any_link = false;
  for (std::size_t i = 0; i < nr; ++i)
    for (std::size_t j = 0; j < nd; ++j)
      if (iou_[i * nd + j] >= amb) {
        const int a = root(int(i)), b = root(int(nr + j));
        if (a != b) parent_[std::size_t(std::max(a, b))] = std::min(a, b);
        any_link = true;
      }
  if (!any_link) return;
  rows_in_.assign(nr + nd, 0);
  cols_in_.assign(nr + nd, 0);
  for (std::size_t i = 0; i < nr; ++i) ++rows_in_[std::size_t(root(int(i)))];
  for (std::size_t j = 0; j < nd; ++j) ++cols_in_[std::size_t(root(int(nr + j)))];
  sub_rows_.clear();
  sub_group_.clear();
  for (std::size_t i = 0; i < nr; ++i) {
    const std::size_t r = std::size_t(root(int(i)));
    if (cols_in_[r] >= 1 && (rows_in_[r] > 1 || cols_in_[r] > 1)) {
      sub_rows_.push_back(int(i));
      sub_group_.push_back(group_[i]);
    }
  }
  if (sub_rows_.empty()) return;
  sub_cost_.rows = sub_rows_.size();
  sub_cost_.cols = nd;
  sub_cost_.cost.resize(sub_cost_.rows * nd);
  for (std::size_t a = 0; a < sub_cost_.rows; ++a)
    for (std::size_t j = 0; j < nd; ++j)
      sub_cost_.at(a, j) = iou_[std::size_t(sub_rows_[a]) * nd + j] >= amb ? 0.0 : CostMatrix::kForbidden;
  sim_->score_candidates(sub_group_, dets, sub_cost_);
  for (std::size_t a = 0; a < sub_cost_.rows; ++a) {
    const std::size_t i = std::size_t(sub_rows_[a]);
    for (std::size_t j = 0; j < nd; ++j) {
      // A pair the similarity rejects costs its worst (1) and stays allowed only on overlap alone.
      const double o = iou_[i * nd + j], sc = sub_cost_.at(a, j);
      const bool ok = o >= amb && (std::isfinite(sc) || o >= cfg_.mdp.track_min_iou);
      cost_.at(i, j) = ok ? (1 - w) * (1 - o) + w * (std::isfinite(sc) ? std::clamp(sc, 0.0, 1.0) : 1.0)
                          : CostMatrix::kForbidden;
    }
  }
}

void MdpTracker::lost_cost(const std::vector<Detection>& dets) {
  const std::size_t nr = group_idx_.size(), nd = dets.size();
  cost_.rows = nr;
  cost_.cols = nd;
  cost_.cost.resize(nr * nd);
  bool any = false;
  for (std::size_t i = 0; i < nr; ++i) {
    const Slot& s = live_[std::size_t(group_idx_[i])];
    const TargetObservation* last = s.t->last_observation();
    const Box& seen = last ? last->box : s.box;
    const double radius =
        seen.w * (cfg_.mdp.search_widths + cfg_.mdp.search_growth * std::max(0, s.lost_frames - 1));
    const double cx = s.pred.cx(), cy = s.pred.cy();
    for (std::size_t j = 0; j < nd; ++j) {
      const Box& d = dets[j].box;
      bool ok = slot_of_det_[j] < 0 && usable_box(d);
      if (ok) {
        const double dx = d.cx() - cx, dy = d.cy() - cy;
        const double ratio = std::min(d.h, seen.h) / std::max(d.h, seen.h);
        ok = dx * dx + dy * dy <= radius * radius && ratio >= cfg_.mdp.search_min_height_ratio;
      }
      cost_.at(i, j) = ok ? 0.0 : CostMatrix::kForbidden;
      any = any || ok;
    }
  }
  if (any) sim_->score_candidates(group_, dets, cost_);
}

void MdpTracker::iou_cost(const std::vector<Detection>& dets) {
  cost_.rows = group_idx_.size();
  cost_.cols = dets.size();
  cost_.cost.resize(cost_.rows * cost_.cols);
  for (std::size_t i = 0; i < cost_.rows; ++i) {
    const Box& b = live_[std::size_t(group_idx_[i])].pred;
    for (std::size_t j = 0; j < cost_.cols; ++j) {
      const double o = usable_box(dets[j].box) ? iou(b, dets[j].box) : 0.0;
      cost_.at(i, j) = o >= cfg_.mdp.track_min_iou ? 1.0 - o : CostMatrix::kForbidden;
    }
  }
}

void MdpTracker::solve_group(double unmatched_cost) {
  for (std::size_t j = 0; j < cost_.cols; ++j)
    if (slot_of_det_[j] >= 0)
      for (std::size_t i = 0; i < cost_.rows; ++i) cost_.at(i, j) = CostMatrix::kForbidden;
  const std::vector<int>& r2c = unmatched_cost >= 0 ? solver_.solve(cost_, unmatched_cost) : solver_.solve(cost_);
  for (std::size_t a = 0; a < r2c.size(); ++a) {
    if (r2c[a] < 0) continue;
    const int s = group_idx_[a];
    det_of_slot_[std::size_t(s)] = r2c[a];
    slot_of_det_[std::size_t(r2c[a])] = s;
  }
}

void MdpTracker::add_template(Slot& s, int frame, const Box& box) {
  if (s.n_tpl == kMdpTemplates) {
    std::move(s.tpl.begin() + 1, s.tpl.end(), s.tpl.begin());
    --s.n_tpl;
  }
  s.tpl[std::size_t(s.n_tpl++)] = Template{frame, box};
}

FlowFrame* MdpTracker::ring_frame(int frame) {
  if (frame <= 0) return nullptr;
  const auto k = std::size_t(ring_index(frame, ring_size()));
  FlowFrame& f = ring_[k];
  if (ring_frame_[k] != frame || f.empty() || f.width() != cur_.width() ||
      f.height() != cur_.height())
    return nullptr;
  return &f;
}

void MdpTracker::follow_templates(Slot& s, int frame) {
  if (cfg_.mdp.templates <= 1) {
    // One template: the previous frame and the box reported there (flow-followed or not).
    FlowFrame* prev = ring_frame(frame - 1);
    if (!prev) return;
    prev->ensure_pyramid(flow_.params());
    const FlowResult r = flow_.track(*prev, cur_, s.box);
    if (r.ok && usable_box(r.box)) {
      s.pred = r.box;
      s.flow_ok = true;
    }
    return;
  }
  // MDP's templates: the newest mdp.templates whose frame the ring still holds; the anchor is the newest.
  int first = std::max(0, s.n_tpl - cfg_.mdp.templates);
  while (first < s.n_tpl && ring_frame(s.tpl[std::size_t(first)].frame) == nullptr) ++first;
  if (first == s.n_tpl) return;  // none: the flow fails
  const Template& anchor = s.tpl[std::size_t(s.n_tpl - 1)];
  FlowFrame* af = ring_frame(anchor.frame);
  if (!af) return;
  af->ensure_pyramid(flow_.params());
  const FlowResult ra = flow_.track(*af, cur_, anchor.box);
  if (!ra.ok || !usable_box(ra.box)) return;
  double agreement = std::exp(-ra.median_fb / kMdpFbFactor);
  int used = 1;
  for (int k = first; k < s.n_tpl - 1; ++k) {
    const Template& tp = s.tpl[std::size_t(k)];
    FlowFrame* f = ring_frame(tp.frame);
    if (!f) continue;
    ++used;
    f->ensure_pyramid(flow_.params());
    const FlowResult r = flow_.track(*f, cur_, tp.box);
    if (r.ok && usable_box(r.box)) agreement += std::exp(-r.median_fb / kMdpFbFactor) * iou(r.box, ra.box);
  }
  if (agreement < kMdpTemplateOverlap * used) {
    ++template_rejects_;
    return;
  }
  s.pred = ra.box;
  s.flow_ok = true;
}

Target& MdpTracker::spawn(const Detection& d, int frame) {
  std::unique_ptr<Target> t = take_target(spare_, std::size_t(cfg_.history_length));
  init_target(*t, next_id_++, d, frame, kf_, cfg_.feature_momentum);
  t->status = TargetStatus::Tentative;
  Slot s;
  s.t = std::move(t);
  s.state = MdpState::Active;
  s.box = s.pred = d.box;
  add_template(s, frame, d.box);
  s.active_hits = 1;
  live_.push_back(std::move(s));
  return *live_.back().t;
}

void MdpTracker::absorb(Target& t, const Detection& d, int frame) {
  kf_.update(t.kalman, d.box);
  push_observation(t, d, frame, cfg_.feature_momentum);
  ++t.hits;
  t.hit_streak = t.last_seen_frame == frame - 1 ? t.hit_streak + 1 : 1;
  t.time_since_update = 0;
  t.last_seen_frame = frame;
  t.score = d.score;
}

namespace {

// The median of the sorted v[0..n) without its element at rank `skip` (n - 1 values; skip >= n: all n).
double median_without(const std::vector<double>& v, std::size_t skip) {
  const std::size_t n = v.size(), m = skip < n ? n - 1 : n;
  auto at = [&](std::size_t r) { return v[skip < n && r >= skip ? r + 1 : r]; };  // rank r of the rest
  return m % 2 ? at(m / 2) : 0.5 * (at(m / 2 - 1) + at(m / 2));
}

}  // namespace

void MdpTracker::compensate_camera(const std::vector<Detection>& dets) {
  const int need = cfg_.mdp.camera_motion_min_targets;
  if (need <= 0 || dets.empty() || live_.empty()) return;
  const std::size_t n = live_.size(), nd = dets.size();
  // Each Tracked target and the detection that overlaps its prediction most, kept when each is the other's best.
  best_det_.assign(n, -1);
  best_of_det_.assign(nd, -1);
  best_iou_.assign(nd, kMdpCameraMinIou);
  for (std::size_t i = 0; i < n; ++i) {
    if (live_[i].state != MdpState::Tracked) continue;
    double bo = kMdpCameraMinIou;
    for (std::size_t j = 0; j < nd; ++j) {
      if (!usable_box(dets[j].box)) continue;
      const double o = iou(live_[i].pred, dets[j].box);
      if (o > bo) bo = o, best_det_[i] = int(j);
      if (o > best_iou_[j]) best_iou_[j] = o, best_of_det_[j] = int(i);
    }
  }
  cam_dx_.clear();
  cam_dy_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const int j = best_det_[i];
    if (j < 0 || best_of_det_[std::size_t(j)] != int(i)) {
      best_det_[i] = -1;
      continue;
    }
    const Box& d = dets[std::size_t(j)].box;
    cam_dx_.push_back(d.cx() - live_[i].pred.cx());
    cam_dy_.push_back(d.cy() - live_[i].pred.cy());
  }
  const std::size_t k = cam_dx_.size();
  if (k == 0 || int(k) < need) return;
  // A target of the estimate moves with the others' (so a target alone keeps its own motion in its velocity).
  sorted_dx_ = cam_dx_;
  sorted_dy_ = cam_dy_;
  std::sort(sorted_dx_.begin(), sorted_dx_.end());
  std::sort(sorted_dy_.begin(), sorted_dy_.end());
  const double dx = median_without(sorted_dx_, k), dy = median_without(sorted_dy_, k);
  ++camera_shifts_;
  last_cam_dx_ = dx, last_cam_dy_ = dy;
  std::size_t q = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double sx = dx, sy = dy;
    if (best_det_[i] >= 0) {
      const double ox = cam_dx_[q], oy = cam_dy_[q];
      ++q;
      if (int(k) - 1 < need) continue;  // too few others
      sx = median_without(sorted_dx_, std::size_t(std::lower_bound(sorted_dx_.begin(), sorted_dx_.end(), ox) - sorted_dx_.begin()));
      sy = median_without(sorted_dy_, std::size_t(std::lower_bound(sorted_dy_.begin(), sorted_dy_.end(), oy) - sorted_dy_.begin()));
    }
    Slot& s = live_[i];
    Target& t = *s.t;
    t.kalman.mean(0) += sx;
    t.kalman.mean(1) += sy;
    t.predicted = t.kalman.box();
    s.pred.x += sx;
    s.pred.y += sy;
    sim_->on_target_shifted(t.id, sx, sy);
  }
}

void MdpTracker::update(FramePacket& p) {
  double scoring_ms = 0;
  const int steps = clock_.advance(p);
  p.tracks.clear();
  p.ended.clear();
  const std::vector<Detection>& dets = p.detections;
  if (policy_) policy_->begin_frame(dets, p.height, p.frame);

  {
    const auto t0 = stage_clock().now();
    sim_->begin_frame(p);
    scoring_ms += stage_clock().ms_since(t0);
  }

  // 0. The frame in grey; its pyramid is built only when a target needs the
  //    flow. The flow runs only between consecutive frames of the same size,
  //    otherwise Kalman prediction stands in.
  bool have_flow = false;
  if (p.has_pixels()) {
    cur_.set_image(p.image);
    have_flow = ring_frame(p.frame - 1) != nullptr;
  }
  const int max_unsupported = p.has_pixels() ? cfg_.mdp.max_unsupported : cfg_.mdp.max_unsupported_no_pixels;

  // 1. Predict every target (Kalman; bounded: a target that long unseen ends anyway).
  const int predict_steps = std::min(steps, max_lost_ + cfg_.mdp.max_unsupported + 2);
  for (Slot& s : live_) {
    Target& t = *s.t;
    for (int k = 0; k < predict_steps; ++k) kf_.predict(t.kalman);
    t.predicted = t.kalman.box();
    t.time_since_update += steps;
    t.age += steps;
    s.pred = usable_box(t.predicted) ? t.predicted : s.box;
    s.flow_ok = false;
  }

  const std::size_t n = live_.size();
  det_of_slot_.assign(n, -1);
  slot_of_det_.assign(dets.size(), -1);
  lost_claims_.assign(dets.size(), 0);

  // 1b. The camera's image motion, from the boxes: shifts every prediction before the passes.
  compensate_camera(dets);

  // 2. Match in the MDP's order: (0) Tracked targets take the detection that
  //    overlaps their motion-predicted box best, the similarity deciding
  //    where that is ambiguous; (1) a Tracked target no detection overlaps
  //    is followed by the optical flow, and the flow box may still find its
  //    detection; (2) Lost targets compete for what is left in their search
  //    regions by the similarity (min-cost Hungarian with a reject cost);
  //    (3) Active targets last, by overlap.
  for (int pass = 0; pass < 4; ++pass) {
    const MdpState want = pass <= 1 ? MdpState::Tracked : pass == 2 ? MdpState::Lost : MdpState::Active;
    if (pass == 1 && !have_flow) continue;
    group_.clear();
    group_idx_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (live_[i].state != want || (pass == 1 && det_of_slot_[i] >= 0)) continue;
      group_.push_back(live_[i].t.get());
      group_idx_.push_back(int(i));
    }
    if (pass == 1 && !group_.empty()) {
      cur_.ensure_pyramid(flow_.params());
      for (int i : group_idx_) follow_templates(live_[std::size_t(i)], p.frame);
    }
    if (group_.empty() || dets.empty()) continue;
    const auto t0 = stage_clock().now();
    if (pass == 0) tracked_cost(dets);
    else if (pass == 2) lost_cost(dets);
    else iou_cost(dets);
    scoring_ms += stage_clock().ms_since(t0);
    if (pass == 2) {
      for (std::size_t j = 0; j < cost_.cols; ++j)
        for (std::size_t i = 0; i < cost_.rows && !lost_claims_[j]; ++i) lost_claims_[j] = std::isfinite(cost_.at(i, j));
      solve_group(sim_->accept_cost());
    } else {
      solve_group(pass == 0 ? 1.0 : -1.0);
    }
  }

  // 3. Transitions.
  ended_.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    Slot& s = live_[i];
    Target& t = *s.t;
    const int di = det_of_slot_[i];
    const Detection* d = di >= 0 ? &dets[std::size_t(di)] : nullptr;
    if (d) absorb(t, *d, p.frame);
    const Box corrected = d ? (cfg_.report_filtered_box ? t.kalman.box() : d->box) : Box{};
    if (d) add_template(s, p.frame, d->box);
    switch (s.state) {
      case MdpState::Active:
        if (!d) {
          s.state = MdpState::Inactive;  // rejected: not consistent
          break;
        }
        s.box = corrected;
        ++s.active_hits;
        if (policy_) s.prob_sum += policy_->probability(std::size_t(di));
        switch (decide_active(t, s.active_hits, s.prob_sum / s.active_hits)) {
          case ActiveDecision::Accept: s.state = MdpState::Tracked; break;
          case ActiveDecision::Reject: s.state = MdpState::Inactive; break;
          case ActiveDecision::Wait: break;
        }
        break;
      case MdpState::Tracked:
        if (d) {
          s.box = corrected;
          s.unsupported = 0;
        } else {
          const bool followed = have_flow ? s.flow_ok : true;
          ++s.unsupported;
          if (!followed || s.unsupported > max_unsupported) {
            s.state = MdpState::Lost;
            s.lost_frames = 1;
            s.box = t.predicted;
          } else {
            s.box = s.pred;
            if (s.flow_ok) {
              kf_.update(t.kalman, s.pred);
              ++flow_tracked_;
            }
          }
        }
        break;
      case MdpState::Lost:
        if (d) {
          s.state = MdpState::Tracked;
          s.box = corrected;
          s.unsupported = 0;
          s.lost_frames = 0;
        } else {
          ++s.lost_frames;
          s.box = t.predicted;
          if (s.lost_frames > max_lost_) s.state = MdpState::Inactive;
        }
        break;
      case MdpState::Inactive: break;
    }
    // MDP's exit rule: a target no detection supports leaves when its box is mostly outside the image.
    if (!d && s.state != MdpState::Inactive && s.state != MdpState::Active &&
        inside_fraction(s.box, p.width, p.height) < cfg_.mdp.exit_min_inside)
      s.state = MdpState::Inactive;
    if (s.state != MdpState::Inactive && cfg_.kill_outside_frame && outside_frame(s.box, p.width, p.height))
      s.state = MdpState::Inactive;
    if (!usable_box(s.box)) s.state = MdpState::Inactive;
    if (s.state == MdpState::Inactive) {
      ended_[i] = 1;
      continue;
    }
    t.status = s.state == MdpState::Active ? TargetStatus::Tentative : TargetStatus::Confirmed;
    if (s.state == MdpState::Lost) t.hit_streak = 0;

    TrackOutput out;
    out.box = s.box;
    switch (s.state) {
      case MdpState::Active: out.state = TrackState::Tentative, out.score = d->score; break;
      case MdpState::Tracked:
        out.state = TrackState::Tracked;
        out.score = d ? d->score : t.score * std::pow(cfg_.lost_score_decay, s.unsupported);
        break;
      default: out.state = TrackState::Lost, out.score = t.score * std::pow(cfg_.lost_score_decay, t.time_since_update);
    }
    report_track(t, out, p, next_public_id_);
    sim_->on_target_updated(t, d);
  }

  // 4. End the Inactive ones (keeping creation order).
  std::size_t w = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (ended_[i]) {
      end_target(*live_[i].t, *sim_, p);
      spare_.push_back(std::move(live_[i].t));
    } else {
      if (w != i) live_[w] = std::move(live_[i]);
      ++w;
    }
  }
  live_.resize(w);

  // 5. Births: an unexplained detection that no Lost target accepted and no Tracked target covers
  //    starts an Active target.
  const std::size_t survivors = live_.size();
  for (std::size_t j = 0; j < dets.size(); ++j) {
    if (slot_of_det_[j] >= 0 || lost_claims_[j] || !usable_box(dets[j].box)) continue;
    bool covered = false;
    for (std::size_t i = 0; i < survivors && !covered; ++i)
      covered = live_[i].state == MdpState::Tracked && iou(live_[i].box, dets[j].box) > cfg_.mdp.birth_max_iou;
    if (covered) continue;
    Target& t = spawn(dets[j], p.frame);
    Slot& s = live_.back();
    sim_->on_target_created(t, dets[j]);
    if (policy_) s.prob_sum = policy_->probability(j);
    const ActiveDecision at_birth = decide_active(t, s.active_hits, s.prob_sum / s.active_hits);
    if (at_birth == ActiveDecision::Reject) {
      // Rejected at once (mdp.active_frames 1 and a low score): never reported.
      end_target(t, *sim_, p);
      spare_.push_back(std::move(s.t));
      live_.pop_back();
      continue;
    }
    if (at_birth == ActiveDecision::Accept) s.state = MdpState::Tracked, t.status = TargetStatus::Confirmed;
    TrackOutput out;
    out.box = dets[j].box;
    out.score = dets[j].score;
    out.state = s.state == MdpState::Tracked ? TrackState::Tracked : TrackState::Tentative;
    report_track(t, out, p, next_public_id_);
  }

  // 6. This frame's grey image (and pyramid, if built) goes into the ring, in place of the frame
  //    kMdpTemplates back (buffers swap, no copy): the previous frame for the flow, and the
  //    templates' frames.
  if (p.has_pixels()) {
    const int k = ring_index(p.frame, ring_size());
    ring_[std::size_t(k)].swap(cur_);
    ring_frame_[std::size_t(k)] = p.frame;
  }

  p.stage_ms[int(Stage::Scoring)] = scoring_ms;  // the caller books the rest as association
}

void MdpTracker::finish(FramePacket& last) {
  for (Slot& s : live_) {
    end_target(*s.t, *sim_, last);
    spare_.push_back(std::move(s.t));
  }
  live_.clear();
}

namespace {
constexpr std::size_t kSlotValues = 8;  // box (4), active_hits, prob_sum, unsupported, lost_frames
}

TrackerSnapshot MdpTracker::snapshot() const {
  TrackerSnapshot s;
  s.lifecycle = "mdp";
  fill_snapshot_clock(s, clock_, next_id_, next_public_id_);
  if (policy_) policy_->save_state(s.extra);
  s.targets.reserve(live_.size());
  for (const Slot& sl : live_) {
    TargetSnapshot ts = snapshot_target(*sl.t, int(sl.state));
    ts.extra = {sl.box.x, sl.box.y, sl.box.w, sl.box.h, double(sl.active_hits), sl.prob_sum, double(sl.unsupported),
                double(sl.lost_frames)};
    sim_->save_target(sl.t->id, ts.extra);
    s.targets.push_back(std::move(ts));
  }
  return s;
}

void MdpTracker::restore(const TrackerSnapshot& s) {
  check_restore(s, "mdp", clock_, live_.size());
  auto bad = [&](int id, const std::string& what) {
    throw InputError(s.source + ": snapshot target " + std::to_string(id) + ": " + what);
  };
  for (const TargetSnapshot& ts : s.targets) {
    if (ts.state < int(MdpState::Active) || ts.state > int(MdpState::Lost)) bad(ts.id, "state is not Active, Tracked or Lost");
    if (ts.extra.size() < kSlotValues) bad(ts.id, "its MDP state is missing");
    for (std::size_t k = 4; k < kSlotValues; ++k)
      if (k != 5 && !(ts.extra[k] >= 0 && ts.extra[k] <= 1e9 && ts.extra[k] == std::floor(ts.extra[k])))
        bad(ts.id, "an MDP counter is out of range");
  }
  if (s.lifecycle == "mdp" && policy_ && !s.extra.empty()) policy_->restore_state(s.extra.data(), s.extra.size());
  restore_clock(s, clock_, next_id_, next_public_id_);
  try {
    for (const TargetSnapshot& ts : s.targets) {
      Slot sl;
      sl.t = take_target(spare_, std::size_t(cfg_.history_length));
      restore_target(ts, *sl.t);
      sl.state = MdpState(ts.state);
      sl.t->status = sl.state == MdpState::Active ? TargetStatus::Tentative : TargetStatus::Confirmed;
      const std::vector<double>& x = ts.extra;
      sl.box = sl.pred = Box{x[0], x[1], x[2], x[3]};
      sl.active_hits = int(x[4]), sl.prob_sum = x[5], sl.unsupported = int(x[6]), sl.lost_frames = int(x[7]);
      live_.push_back(std::move(sl));
      sim_->restore_target(*live_.back().t, x.data() + kSlotValues, x.size() - kSlotValues);
    }
  } catch (...) {  // all or nothing: back to a fresh tracker (the ids stay raised)
    for (Slot& sl : live_) {
      sim_->on_target_removed(sl.t->id);
      spare_.push_back(std::move(sl.t));
    }
    live_.clear();
    clock_ = FrameClock{};
    if (policy_) policy_->reset();
    throw;
  }
  ring_frame_.fill(0);  // no frame of before the restore is followed from
}

}  // namespace cuetrack
