// The MDP target lifecycle (Xiang, Alahi, Savarese, ICCV 2015), into which
// "Tracking The Untrackable" (ICCV 2017, sec. 4.1) plugs its learned
// similarity: every target is a small Markov decision process with the
// states Active, Tracked, Lost and Inactive.
//
//   Active   a detection no target explains. decide_active() accepts it
//            (-> Tracked) once it was matched mdp.active_frames frames in a
//            row and the learned Active policy's mean probability over
//            those frames reaches its threshold (active_policy.h; or their
//            mean score >= a finite mdp.accept_min_score), and rejects it
//            (-> Inactive) when it misses a frame before that, or the policy
//            (the score floor) says no.
//   Tracked  corrected by the detection that overlaps its predicted box
//            best (Kalman first; where geometry is ambiguous, two
//            detections on one box or one on two, the similarity weighs in;
//            when none overlaps, the median-flow single-object tracker
//            follows it from its last box, or with mdp.templates > 1 from
//            its templates, MDP's way (below), and the flow box may still
//            find its detection); -> Lost when the flow fails
//            or no detection supports it for more than mdp.max_unsupported
//            frames (no pixels: Kalman stands in for the flow,
//            mdp.max_unsupported_no_pixels).
//   Lost     every unclaimed detection in MDP's search region (a few target
//            widths around the predicted centre, similar height) is scored
//            by Similarity::score_candidates (the hand-crafted or the
//            learned phi(t, d)); the Hungarian minimises the total cost, an
//            unmatched target costing the similarity's acceptance threshold;
//            a match -> Tracked with its old id; more than mdp.max_lost
//            frames (scaled by the frame rate) Lost, or leaving the image
//            -> Inactive. A detection a Lost target accepts starts nothing.
//   Inactive ended: a TrackEnd once (when it was ever reported Tracked).
//
// Before the passes, the camera's image motion, estimated from the boxes alone (the median offset between
// the Tracked targets' predictions and the detections that overlap them best), moves every target's
// prediction with the scene (mdp.camera_motion_min_targets; compensate_camera()).
//
// Streamed as Active -> Tentative (id 0: no public id yet), Tracked ->
// Tracked, Lost -> Lost; a target gets its public id (1, 2, ... per tracker)
// at its first Tracked frame. See docs/mdp.md for the per-frame order, the
// keys and the measured figures.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "core/hungarian.h"
#include "pipeline/association/active_policy.h"
#include "pipeline/association/lifecycle_common.h"
#include "pipeline/association/tracker.h"
#include "pipeline/targets/kalman.h"
#include "pipeline/targets/optical_flow.h"
#include "pipeline/scoring/similarity.h"
#include "pipeline/targets/target.h"

namespace cuetrack {

enum class MdpState : int { Active = 0, Tracked, Lost, Inactive };

// MDP's Tracked-state reference values (Xiang et al. 2015), with
// tracker.mdp.templates > 1 (up to kMdpTemplates): a target keeps its boxes of
// the last frames in which a detection supported it (its templates; the
// tracker keeps the frames). Without a detection, each template is followed by
// the median flow from its frame to the current one; the newest is the
// anchor, whose flow box the target takes. The flow holds when the anchor's
// does and the templates agree: the mean over the templates of
// exp(-median FB error / kMdpFbFactor) * IoU(template's flow box, anchor's)
// (0 for a template whose flow failed) reaches kMdpTemplateOverlap. With
// mdp.templates 1 (the default) the flow runs from the previous frame's box.
// docs/mdp.md.
inline constexpr int kMdpTemplates = 10;
inline constexpr double kMdpFbFactor = 30.0;
inline constexpr double kMdpTemplateOverlap = 0.8;
// The camera's image motion (tracker.mdp.camera_motion_min_targets): a Tracked target and a detection are a pair
// of the estimate when each overlaps the other best and their IoU is above this.
inline constexpr double kMdpCameraMinIou = 0.1;
const char* mdp_state_name(MdpState s);

class MdpTracker final : public Tracker {
 public:
  // cfg must be valid (make_tracker validates); `similarity` must not be null.
  MdpTracker(const TrackerConfig& cfg, std::unique_ptr<Similarity> similarity);
  ~MdpTracker() override;

  void update(FramePacket& p) override;
  void finish(FramePacket& last) override;
  // State: the MdpState; target extra: the reported box, the Active hits and policy sum, the
  // unsupported and Lost frame counts, then the similarity's state; tracker extra: the Active
  // policy's online state. The optical flow starts over (its first frame has no previous image).
  TrackerSnapshot snapshot() const override;
  void restore(const TrackerSnapshot& s) override;

  // Introspection for tests and diagnostics.
  // The state of a reported (public) id; Inactive for ended or unknown ids.
  MdpState state_of(int id) const;
  std::size_t live_targets() const { return live_.size(); }
  std::size_t active_targets() const;  // live targets in state Active (no public id)
  std::size_t pooled_targets() const { return spare_.size(); }
  int next_id() const { return next_id_; }  // internal keys (every Active target takes one)
  int ids_issued() const { return next_public_id_ - 1; }  // public ids given: 1..ids_issued()
  int max_lost_frames() const { return max_lost_; }  // mdp.max_lost scaled by the frame rate
  // Frames in which a Tracked target was moved by the optical flow (not Kalman).
  long flow_tracked() const { return flow_tracked_; }
  // Frames in which the anchor's flow held but the templates disagreed (-> Lost).
  long template_rejects() const { return template_rejects_; }
  // Frames in which the camera's image motion was estimated and applied, and the last shift (pixels).
  long camera_shifts() const { return camera_shifts_; }
  double last_camera_dx() const { return last_cam_dx_; }
  double last_camera_dy() const { return last_cam_dy_; }

  // The Active -> Tracked | Inactive decision from the target's detections so far
  // (t.history, newest last; the last `hits` of them in consecutive frames, birth included)
  // and, with an Active policy (cfg.mdp.active_policy), the mean policy probability of those frames.
  enum class ActiveDecision { Wait, Accept, Reject };
  ActiveDecision decide_active(const Target& t, int hits, double policy_prob = 1.0) const;

 private:
  struct Template {
    int frame = 0;  // a frame whose pyramid ring_ may still hold
    Box box;        // the target's box there (a detection supported it)
  };
  struct Slot {
    std::unique_ptr<Target> t;
    std::array<Template, kMdpTemplates> tpl{};  // newest last
    int n_tpl = 0;
    MdpState state = MdpState::Active;
    Box box;           // the box reported (and tracked from) at the last frame
    Box pred;          // this frame's prediction (flow or Kalman)
    bool flow_ok = false;
    int active_hits = 0;
    double prob_sum = 0;  // Active policy probabilities of the Active frames
    int unsupported = 0;  // Tracked frames without a supporting detection, in a row
    int lost_frames = 0;  // frames Lost, in a row
  };

  // Hungarian match of the slots in group_idx_ to the unclaimed detections,
  // on cost_ (filled by the caller, group_idx_.size() x dets).
  // unmatched_cost >= 0: minimum total cost with that charge per unmatched slot
  // (AssignmentSolver::solve(m, u)); < 0: the most pairs, then the least cost.
  void solve_group(double unmatched_cost);
  void iou_cost(const std::vector<Detection>& dets);
  // Pass 0's cost: IoU with the Kalman box, the similarity blended in where geometry is ambiguous.
  void tracked_cost(const std::vector<Detection>& dets);
  // The Lost pass: candidates in the search region, scored by the similarity.
  void lost_cost(const std::vector<Detection>& dets);
  Target& spawn(const Detection& d, int frame);
  static void add_template(Slot& s, int frame, const Box& box);
  // The ring frame holding `frame`'s pixels at this frame's size, or null.
  FlowFrame* ring_frame(int frame);
  // Frames the ring keeps: the templates' (mdp.templates > 1), else the previous one alone.
  int ring_size() const { return cfg_.mdp.templates > 1 ? kMdpTemplates : 1; }
  // Pass 1: follows s from its templates to cur_ (MDP's rule above); sets s.pred, s.flow_ok.
  void follow_templates(Slot& s, int frame);
  void absorb(Target& t, const Detection& d, int frame);
  // Before pass 0 (mdp.camera_motion_min_targets > 0): the camera's image motion, the median offset of the
  // mutually best-overlapping (Tracked target prediction, detection) pairs, shifts every target (Kalman state,
  // prediction, the similarity's positions) when there are enough pairs; a target of a pair by the median
  // of the others' offsets (when there are enough others), so its own motion stays in its velocity.
  void compensate_camera(const std::vector<Detection>& dets);

  TrackerConfig cfg_;
  KalmanBoxFilter kf_;
  std::unique_ptr<Similarity> sim_;
  std::optional<ActivePolicy> policy_;  // cfg.mdp.active_policy ("" = none)
  AssignmentSolver solver_;
  MedianFlowTracker flow_;
  FlowFrame cur_;
  // The grey frames (pyramids built on demand) of the last ring_size() frames with pixels,
  // frame f at f % ring_size(); ring_frame_ holds the frame number (0: none).
  std::array<FlowFrame, kMdpTemplates> ring_;
  std::array<int, kMdpTemplates> ring_frame_{};

  std::vector<Slot> live_;                      // creation order: deterministic output order
  std::vector<std::unique_ptr<Target>> spare_;  // ended targets, reused
  int next_id_ = 1;
  int next_public_id_ = 1;
  int max_lost_ = 0;  // mdp.max_lost at this source's frame rate
  FrameClock clock_;
  long flow_tracked_ = 0;
  long template_rejects_ = 0;
  long camera_shifts_ = 0;
  double last_cam_dx_ = 0, last_cam_dy_ = 0;

  // Per-frame buffers, reused.
  std::vector<const Target*> group_;
  std::vector<int> group_idx_;
  std::vector<int> det_of_slot_;
  std::vector<int> slot_of_det_;
  std::vector<char> ended_;
  std::vector<char> lost_claims_;  // per detection: a Lost target accepted it (no birth)
  CostMatrix cost_, sub_cost_;
  std::vector<double> iou_;
  std::vector<int> parent_, rows_in_, cols_in_;
  std::vector<const Target*> sub_group_;
  std::vector<int> sub_rows_;
  std::vector<double> cam_dx_, cam_dy_, sorted_dx_, sorted_dy_, best_iou_;
  std::vector<int> best_det_, best_of_det_;
};

}  // namespace cuetrack
