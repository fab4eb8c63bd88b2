// The MDP lifecycle: every state transition, occlusion with and without
// pixels, the flow path, the contract (ids, bounds, determinism) and a
// golden replay of TUD-Campus. Regenerate the golden file with
//   CUETRACK_UPDATE_GOLDEN=1 build-mdp/tests/mdp_test --gtest_filter='MdpReplay.*'
#include "pipeline/association/mdp_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "tests/pipeline/association/mot_replay.h"
#include "tests/support/input_error.h"
#include "tests/support/tracker_scene.h"

namespace cuetrack {
namespace {

TrackerConfig mdp_cfg() {
  TrackerConfig c;
  c.lifecycle = "mdp";
  return c;
}

std::unique_ptr<MdpTracker> make_mdp(const TrackerConfig& c) {
  validate(c);
  return std::make_unique<MdpTracker>(c, make_similarity(c));
}

using testing::det;
using testing::find_id;

FramePacket step(Tracker& tr, int frame, std::vector<Detection> dets, cv::Mat image = {}) {
  FramePacket p;
  p.frame = frame;
  p.width = 640;
  p.height = 480;
  p.detections = std::move(dets);
  p.image = std::move(image);
  tr.update(p);
  return p;
}

TEST(MdpConfig, ValidatesItsKeysByName) {
  EXPECT_NO_THROW(validate(mdp_cfg()));
  auto expect_bad = [](auto mutate, const std::string& key) {
    TrackerConfig c = mdp_cfg();
    mutate(c);
    const std::string m = testing::message_of([&] { make_tracker(c); });
    EXPECT_NE(m.find("tracker." + key + ":"), std::string::npos) << m;
  };
  expect_bad([](TrackerConfig& c) { c.mdp.max_lost = 0; }, "mdp.max_lost");
  expect_bad([](TrackerConfig& c) { c.mdp.active_frames = 0; }, "mdp.active_frames");
  expect_bad([](TrackerConfig& c) { c.mdp.accept_min_score = NAN; }, "mdp.accept_min_score");
  expect_bad([](TrackerConfig& c) { c.mdp.track_min_iou = 0; }, "mdp.track_min_iou");
  expect_bad([](TrackerConfig& c) { c.mdp.max_unsupported = -1; }, "mdp.max_unsupported");
  expect_bad([](TrackerConfig& c) { c.mdp.max_unsupported_no_pixels = 1001; }, "mdp.max_unsupported_no_pixels");
  expect_bad([](TrackerConfig& c) { c.mdp.birth_max_iou = 1.5; }, "mdp.birth_max_iou");
  expect_bad([](TrackerConfig& c) { c.mdp.flow.grid = 1; }, "mdp.flow.grid");
  expect_bad([](TrackerConfig& c) { c.mdp.flow.window = 2; }, "mdp.flow.window");
  expect_bad([](TrackerConfig& c) { c.mdp.flow.levels = 9; }, "mdp.flow.levels");
  expect_bad([](TrackerConfig& c) { c.mdp.flow.max_fb_error = 0; }, "mdp.flow.max_fb_error");
  expect_bad([](TrackerConfig& c) { c.mdp.flow.min_reliable = 0; }, "mdp.flow.min_reliable");
  expect_bad([](TrackerConfig& c) { c.mdp.flow.max_scale_change = 0.9; }, "mdp.flow.max_scale_change");
  expect_bad([](TrackerConfig& c) { c.mdp.templates = 0; }, "mdp.templates");
  expect_bad([](TrackerConfig& c) { c.mdp.templates = 11; }, "mdp.templates");
  expect_bad([](TrackerConfig& c) { c.mdp.camera_motion_min_targets = -1; }, "mdp.camera_motion_min_targets");
  expect_bad([](TrackerConfig& c) { c.lifecycle = "mdpx"; }, "lifecycle");
  // The baseline does not read the MDP keys.
  TrackerConfig b;
  b.mdp.max_lost = 0;
  EXPECT_NO_THROW(make_tracker(b));
  // make_tracker builds the MDP for lifecycle: mdp.
  EXPECT_NE(dynamic_cast<MdpTracker*>(make_tracker(mdp_cfg()).get()), nullptr);
}

TEST(MdpTransitions, ActiveToTrackedAfterConsistentFrames) {
  TrackerConfig c = mdp_cfg();
  c.mdp.active_frames = 3;
  auto tr = make_mdp(c);
  for (int f = 1; f <= 3; ++f) {
    FramePacket p = step(*tr, f, {det(100 + 2 * f, 200)});
    ASSERT_EQ(p.tracks.size(), 1u);
    if (f < 3) {
      EXPECT_EQ(p.tracks[0].id, 0) << "a tentative target has no public id yet";
      EXPECT_EQ(p.tracks[0].state, TrackState::Tentative) << f;
      EXPECT_EQ(tr->active_targets(), 1u);
      EXPECT_EQ(tr->ids_issued(), 0);
    } else {
      EXPECT_EQ(p.tracks[0].id, 1);
      EXPECT_EQ(p.tracks[0].state, TrackState::Tracked);
      EXPECT_EQ(tr->state_of(1), MdpState::Tracked);
    }
  }
}

TEST(MdpTransitions, ActiveToInactiveWhenInconsistentOrLowScore) {
  {
    auto tr = make_mdp(mdp_cfg());  // mdp_active_frames 3
    FramePacket p = step(*tr, 1, {det(100, 200)});
    EXPECT_EQ(tr->active_targets(), 1u);
    p = step(*tr, 2, {});
    EXPECT_EQ(tr->active_targets(), 0u);
    EXPECT_EQ(tr->ids_issued(), 0);
    EXPECT_TRUE(p.tracks.empty());
    EXPECT_TRUE(p.ended.empty());  // never Tracked: no track to end
    EXPECT_EQ(tr->live_targets(), 0u);
  }
  {
    // DPM-like scale (-0.5..5): accept only a mean score >= 1.
    TrackerConfig c = mdp_cfg();
    c.mdp.accept_min_score = 1.0;
    c.mdp.active_frames = 2;
    auto tr = make_mdp(c);
    step(*tr, 1, {det(100, 200, 40, 100, 0.4), det(400, 200, 40, 100, 3.0)});
    FramePacket p = step(*tr, 2, {det(101, 200, 40, 100, 0.8), det(401, 200, 40, 100, 2.0)});
    EXPECT_EQ(tr->state_of(1), MdpState::Tracked);  // the accepted one is the first confirmed: id 1
    EXPECT_EQ(tr->live_targets(), 1u);
    ASSERT_EQ(p.tracks.size(), 1u);
    EXPECT_EQ(p.tracks[0].id, 1);
    EXPECT_NEAR(p.tracks[0].box.cx(), 401, 1);  // the right-hand one (Kalman-filtered)
  }
  {
    // mdp_active_frames 1: decided on the score of the birth frame alone.
    TrackerConfig c = mdp_cfg();
    c.mdp.active_frames = 1;
    c.mdp.accept_min_score = 0.5;
    auto tr = make_mdp(c);
    FramePacket p = step(*tr, 1, {det(100, 200, 40, 100, 0.2), det(400, 200, 40, 100, 0.9)});
    ASSERT_EQ(p.tracks.size(), 1u);
    EXPECT_EQ(p.tracks[0].id, 1);  // the rejected one spent no public id
    EXPECT_EQ(p.tracks[0].state, TrackState::Tracked);
    EXPECT_EQ(tr->ids_issued(), 1);
  }
}

// Tracked -> Lost -> Tracked (same id), then Lost -> Inactive, without pixels.
TEST(MdpTransitions, TrackedLostTrackedLostInactive) {
  TrackerConfig c = mdp_cfg();
  c.mdp.max_unsupported_no_pixels = 1;
  c.mdp.max_lost = 5;
  auto tr = make_mdp(c);
  int f = 1;
  for (; f <= 5; ++f) step(*tr, f, {det(100 + 3 * f, 200)});
  ASSERT_EQ(tr->state_of(1), MdpState::Tracked);
  // One frame without support: still Tracked (Kalman stands in), then Lost.
  FramePacket p = step(*tr, f++, {});
  EXPECT_EQ(tr->state_of(1), MdpState::Tracked);
  ASSERT_NE(find_id(p, 1), nullptr);
  EXPECT_EQ(find_id(p, 1)->state, TrackState::Tracked);
  p = step(*tr, f++, {});
  EXPECT_EQ(tr->state_of(1), MdpState::Lost);
  ASSERT_NE(find_id(p, 1), nullptr);
  EXPECT_EQ(find_id(p, 1)->state, TrackState::Lost);
  // Back where the motion puts it: recovered with its id.
  p = step(*tr, f, {det(100 + 3 * f, 200)});
  ++f;
  EXPECT_EQ(tr->state_of(1), MdpState::Tracked);
  ASSERT_EQ(p.tracks.size(), 1u);
  EXPECT_EQ(p.tracks[0].id, 1);
  EXPECT_EQ(p.tracks[0].state, TrackState::Tracked);
  // Gone for good: 1 unsupported frame, then mdp_max_lost Lost frames, then Inactive.
  int ended_at = 0, ends = 0;
  for (int k = 0; k < 12; ++k, ++f) {
    p = step(*tr, f, {});
    for (const TrackEnd& e : p.ended) {
      EXPECT_EQ(e.id, 1);
      ended_at = f, ++ends;
    }
    if (ended_at) {
      EXPECT_EQ(find_id(p, 1), nullptr);
    }
  }
  EXPECT_EQ(ends, 1);
  // Last match at frame 8; frame 9 unsupported (Tracked), Lost in frames 10..14
  // (mdp_max_lost = 5), Inactive at frame 15.
  EXPECT_EQ(ended_at, 15);
  EXPECT_EQ(tr->state_of(1), MdpState::Inactive);
  EXPECT_EQ(tr->live_targets(), 0u);
}

// Tracked / Lost -> Inactive when the target leaves the image: at once by MDP's exit rule
// (less than mdp.exit_min_inside of an unsupported box inside), or by kill_outside_frame
// (the box wholly outside), long before mdp_max_lost; without either rule it stays Lost for
// mdp_max_lost frames.
TEST(MdpTransitions, LeavingTheImageEndsTheTargetBeforeMaxLost) {
  {
    TrackerConfig c = mdp_cfg();  // mdp.exit_min_inside 0.95
    c.mdp.max_lost = 40;
    auto tr = make_mdp(c);
    int f = 1;
    for (; f <= 21; ++f) step(*tr, f, {det(450 + 8 * (f - 1), 200)});  // right edge 630 of 640 at frame 21
    const FramePacket p = step(*tr, f, {});  // predicted right edge 638: still inside
    EXPECT_TRUE(p.ended.empty());
    const FramePacket q = step(*tr, f + 1, {});  // 646: 85 % inside
    ASSERT_EQ(q.ended.size(), 1u);
    EXPECT_EQ(q.ended[0].id, 1);
    EXPECT_TRUE(q.tracks.empty());
  }
  for (bool kill : {true, false}) {
    TrackerConfig c = mdp_cfg();
    c.kill_outside_frame = kill;
    c.mdp.exit_min_inside = 0;
    c.mdp.max_lost = 40;
    auto tr = make_mdp(c);
    int f = 1;
    // Walks right at 8 px a frame and is last seen at cx 610 of the 640-wide frame.
    for (; f <= 21; ++f) step(*tr, f, {det(450 + 8 * (f - 1), 200)});
    ASSERT_EQ(tr->state_of(1), MdpState::Tracked) << kill;
    int ended_at = 0, ends = 0;
    for (; f <= 21 + 60; ++f) {
      const FramePacket p = step(*tr, f, {});
      for (const TrackEnd& e : p.ended) {
        EXPECT_EQ(e.id, 1);
        // its unsupported frames (Kalman alone, no pixels) were still reported Tracked
        EXPECT_EQ(e.last_frame, 21 + c.mdp.max_unsupported_no_pixels);
        ended_at = f, ++ends;
      }
      if (ended_at) {
        EXPECT_EQ(find_id(p, 1), nullptr);
      }
    }
    EXPECT_EQ(ends, 1) << kill;
    if (kill) {
      EXPECT_GT(ended_at, 21 + c.mdp.max_unsupported_no_pixels);  // not at its first missed frame ...
      EXPECT_LT(ended_at, 22 + 20);  // ... but as soon as the prediction is past the right edge
    } else {
      // the unsupported frames, mdp_max_lost Lost, then Inactive
      EXPECT_EQ(ended_at, 21 + c.mdp.max_unsupported_no_pixels + c.mdp.max_lost + 1);
    }
    EXPECT_EQ(tr->live_targets(), 0u);
  }
}

// ---- synthetic frames: textured rectangles moving on a grey background ----

cv::Mat texture(int w, int h, unsigned seed) {
  cv::Mat t(h, w, CV_8UC3);
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) t.at<cv::Vec3b>(y, x) = cv::Vec3b((unsigned char)(rng() % 256), (unsigned char)(rng() % 256), (unsigned char)(rng() % 256));
  cv::GaussianBlur(t, t, cv::Size(5, 5), 1.2);
  return t;
}

struct Mover {
  cv::Mat patch;
  double x0, y0, vx, vy;  // top-left at frame 1 and velocity (px / frame)
  int hide_from = 0, hide_to = -1;  // occluded (not drawn, no detection) in [from, to]
  int no_det_from = 0, no_det_to = -1;  // visible but not detected in [from, to]
  Box box(int f) const { return Box{x0 + vx * (f - 1), y0 + vy * (f - 1), double(patch.cols), double(patch.rows)}; }
  bool hidden(int f) const { return f >= hide_from && f <= hide_to; }
  bool detected(int f) const { return !hidden(f) && !(f >= no_det_from && f <= no_det_to); }
};

cv::Mat render(const std::vector<Mover>& ms, int f) {
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(120, 120, 120));
  for (const Mover& m : ms) {
    if (m.hidden(f)) continue;
    const Box b = m.box(f);
    m.patch.copyTo(img(cv::Rect(int(std::lround(b.x)), int(std::lround(b.y)), m.patch.cols, m.patch.rows)));
  }
  return img;
}

std::vector<Detection> detect(const std::vector<Mover>& ms, int f) {
  std::vector<Detection> d;
  for (const Mover& m : ms)
    if (m.detected(f)) {
      const Box b = m.box(f);
      d.push_back(Detection{Box{std::round(b.x), std::round(b.y), b.w, b.h}, 1.0, {}});
    }
  return d;
}

// The id reported nearest to mover m at frame f (or 0).
int id_near(const FramePacket& p, const Box& b, TrackState want) {
  for (const TrackOutput& t : p.tracks)
    if (t.state == want && iou(t.box, b) > 0.5) return t.id;
  return 0;
}

void occlusion_keeps_ids(bool pixels, int hidden_frames) {
  std::vector<Mover> ms = {
      Mover{texture(40, 100, 1), 100, 150, 3, 0.5},
      Mover{texture(40, 100, 2), 500, 250, -2, 0},
  };
  ms[0].hide_from = 11;
  ms[0].hide_to = 10 + hidden_frames;
  const TrackerConfig cfg = mdp_cfg();
  auto tr = make_mdp(cfg);
  int id0 = 0, id1 = 0;
  bool saw_lost = false;
  for (int f = 1; f <= 30; ++f) {
    FramePacket p = step(*tr, f, detect(ms, f), pixels ? render(ms, f) : cv::Mat());
    if (f == 5) {
      id0 = id_near(p, ms[0].box(f), TrackState::Tracked);
      id1 = id_near(p, ms[1].box(f), TrackState::Tracked);
      ASSERT_GT(id0, 0);
      ASSERT_GT(id1, 0);
      ASSERT_NE(id0, id1);
    }
    if (f > 5) {
      EXPECT_EQ(id_near(p, ms[1].box(f), TrackState::Tracked), id1) << "frame " << f;
      if (!ms[0].hidden(f)) {
        EXPECT_EQ(id_near(p, ms[0].box(f), TrackState::Tracked), id0) << "frame " << f;
      }
    }
    if (ms[0].hidden(f) && tr->state_of(id0) == MdpState::Lost) saw_lost = true;
    EXPECT_TRUE(p.ended.empty()) << "frame " << f;
  }
  // Hidden longer than its unsupported frames (Kalman or flow alone), it went Lost and came back.
  const int unsupported = pixels ? cfg.mdp.max_unsupported : cfg.mdp.max_unsupported_no_pixels;
  if (hidden_frames > unsupported) {
    EXPECT_TRUE(saw_lost);
  }
  EXPECT_EQ(tr->next_id(), 3);  // nothing else was ever started
}

TEST(MdpOcclusion, HiddenUpToSixFramesKeepsItsIdWithoutPixels) {
  for (int h = 2; h <= 6; ++h) {
    SCOPED_TRACE(h);
    occlusion_keeps_ids(false, h);
  }
}

TEST(MdpOcclusion, HiddenUpToSixFramesKeepsItsIdWithPixels) {
  for (int h : {2, 4, 6}) {
    SCOPED_TRACE(h);
    occlusion_keeps_ids(true, h);
  }
}

// The camera pans while a target is hidden (no pixels): the scene moves by -6 px a frame in the image from
// frame 15 on, with three people standing still in it. C is hidden in frames 12..30 and comes back 96 px
// left of where it was last seen, 2.4 target widths, outside the Lost search region around its Kalman
// prediction. With the camera's image motion estimated from A and B (mdp.camera_motion_min_targets) its
// prediction follows the scene and it comes back with its id; without, it is born again with a new one.
struct PanResult {
  int id_before = 0, id_after = 0;
  long shifts = 0;
  double last_dx = 0, last_dy = 0;
  int ids = 0;
};

PanResult pan_while_hidden(int camera_motion_min_targets) {
  TrackerConfig c = mdp_cfg();
  c.mdp.camera_motion_min_targets = camera_motion_min_targets;
  auto tr = make_mdp(c);
  const double world_x[3] = {150, 300, 450};
  auto cam = [](int f) { return f > 14 ? 6.0 * (f - 14) : 0.0; };
  PanResult r;
  for (int f = 1; f <= 40; ++f) {
    std::vector<Detection> dets;
    for (int k = 0; k < 3; ++k)
      if (k != 2 || f < 12 || f > 30) dets.push_back(det(world_x[k] - cam(f), 200 + 100 * k));
    FramePacket p = step(*tr, f, dets);
    const double cx = world_x[2] - cam(f);
    for (const TrackOutput& t : p.tracks) {
      if (t.state != TrackState::Tracked || std::abs(t.box.cx() - cx) > 5 || std::abs(t.box.cy() - 400) > 5) continue;
      if (f == 10) r.id_before = t.id;
      if (f == 40) r.id_after = t.id;
    }
  }
  r.shifts = tr->camera_shifts();
  r.last_dx = tr->last_camera_dx(), r.last_dy = tr->last_camera_dy();
  r.ids = tr->ids_issued();
  return r;
}

TEST(MdpCamera, TheCameraMotionOfTheTrackedTargetsCarriesALostTargetWithIt) {
  const PanResult on = pan_while_hidden(1);
  ASSERT_GT(on.id_before, 0);
  EXPECT_EQ(on.id_after, on.id_before) << "C came back with another id under a panning camera";
  EXPECT_EQ(on.ids, 3);
  EXPECT_GT(on.shifts, 0);
  EXPECT_NEAR(on.last_dx, -6.0, 0.5);  // the pan, not absorbed into the Kalman velocities
  EXPECT_NEAR(on.last_dy, 0.0, 0.5);

  const PanResult off = pan_while_hidden(0);
  ASSERT_GT(off.id_before, 0);
  EXPECT_GT(off.id_after, 0);
  EXPECT_NE(off.id_after, off.id_before) << "without the camera's motion C stays where it was last seen";
  EXPECT_EQ(off.ids, 4);
  EXPECT_EQ(off.shifts, 0);

  // It needs that many mutually best-overlapping Tracked pairs: A and B are only two.
  EXPECT_NE(pan_while_hidden(3).id_after, on.id_before);
}

TEST(MdpFlow, OpticalFlowCarriesATrackedTargetThroughMissedDetections) {
  std::vector<Mover> ms = {Mover{texture(40, 100, 5), 100, 150, 4, 1}};
  ms[0].no_det_from = 8;
  ms[0].no_det_to = 10;  // 3 frames = mdp_max_unsupported
  TrackerConfig c = mdp_cfg();
  c.mdp.max_unsupported = 3;
  auto tr = make_mdp(c);
  for (int f = 1; f <= 14; ++f) {
    FramePacket p = step(*tr, f, detect(ms, f), render(ms, f));
    if (f < 3) continue;  // Active (Tentative) in frames 1-2
    ASSERT_EQ(p.tracks.size(), 1u) << f;
    EXPECT_EQ(p.tracks[0].id, 1);
    EXPECT_EQ(p.tracks[0].state, TrackState::Tracked) << f;
    if (f >= 8 && f <= 10) {  // the flow alone: within 1.5 px of the truth
      EXPECT_NEAR(p.tracks[0].box.cx(), ms[0].box(f).cx(), 1.5) << f;
      EXPECT_NEAR(p.tracks[0].box.cy(), ms[0].box(f).cy(), 1.5) << f;
      EXPECT_NEAR(p.tracks[0].box.h, 100, 3) << f;
    }
  }
  EXPECT_EQ(tr->flow_tracked(), 3);
}

// tracker.mdp_templates 10 (MDP's templates): a rigid patch keeps every template in agreement, so the
// flow carries it as with one template.
TEST(MdpFlow, TemplatesCarryATrackedTargetThroughMissedDetections) {
  std::vector<Mover> ms = {Mover{texture(40, 100, 5), 100, 150, 4, 1}};
  ms[0].no_det_from = 12;
  ms[0].no_det_to = 14;
  TrackerConfig c = mdp_cfg();
  c.mdp.max_unsupported = 3;
  c.mdp.templates = 10;
  auto tr = make_mdp(c);
  for (int f = 1; f <= 18; ++f) {
    FramePacket p = step(*tr, f, detect(ms, f), render(ms, f));
    if (f < 3) continue;
    ASSERT_EQ(p.tracks.size(), 1u) << f;
    EXPECT_EQ(p.tracks[0].id, 1);
    EXPECT_EQ(p.tracks[0].state, TrackState::Tracked) << f;
    if (f >= 12 && f <= 14) {
      EXPECT_NEAR(p.tracks[0].box.cx(), ms[0].box(f).cx(), 1.5) << f;
      EXPECT_NEAR(p.tracks[0].box.cy(), ms[0].box(f).cy(), 1.5) << f;
    }
  }
  EXPECT_EQ(tr->flow_tracked(), 3);
  EXPECT_EQ(tr->template_rejects(), 0);
}

// The target's look changes one frame before its detection is missed (on a textured background, so
// that its outline does not carry the flow): the anchor (the newest template) still follows it, the
// older templates do not, so with MDP's templates they disagree and the target is Lost; with one
// template the flow from the previous frame carries it.
TEST(MdpFlow, TemplatesThatDisagreeLoseTheTarget) {
  const cv::Mat bg = texture(640, 480, 77);
  for (int templates : {10, 1}) {
    std::vector<Mover> ms = {Mover{texture(40, 100, 5), 100, 150, 2, 0}};
    ms[0].no_det_from = 9;
    ms[0].no_det_to = 9;
    TrackerConfig c = mdp_cfg();
    c.mdp.templates = templates;
    auto tr = make_mdp(c);
    for (int f = 1; f <= 9; ++f) {
      if (f == 8) ms[0].patch = texture(40, 100, 11);
      cv::Mat img = bg.clone();
      const Box b = ms[0].box(f);
      ms[0].patch.copyTo(img(cv::Rect(int(std::lround(b.x)), int(std::lround(b.y)), ms[0].patch.cols, ms[0].patch.rows)));
      step(*tr, f, detect(ms, f), img);
    }
    if (templates == 10) {
      EXPECT_EQ(tr->state_of(1), MdpState::Lost);
      EXPECT_EQ(tr->template_rejects(), 1);
      EXPECT_EQ(tr->flow_tracked(), 0);
    } else {
      EXPECT_EQ(tr->state_of(1), MdpState::Tracked);
      EXPECT_EQ(tr->flow_tracked(), 1);
    }
  }
}

TEST(MdpFlow, FlowFailureOnAVanishedPatchLosesTheTargetAtOnce) {
  std::vector<Mover> ms = {Mover{texture(40, 100, 6), 100, 150, 2, 0}};
  ms[0].hide_from = 6;
  ms[0].hide_to = 100;
  auto tr = make_mdp(mdp_cfg());
  for (int f = 1; f <= 5; ++f) step(*tr, f, detect(ms, f), render(ms, f));
  ASSERT_EQ(tr->state_of(1), MdpState::Tracked);
  step(*tr, 6, detect(ms, 6), render(ms, 6));
  EXPECT_EQ(tr->state_of(1), MdpState::Lost);  // without pixels it would coast 1 frame
  EXPECT_EQ(tr->flow_tracked(), 0);
}

TEST(MdpContract, IdsNeverReusedMemoryBoundedTimingsRecorded) {
  auto tr = make_mdp(mdp_cfg());
  std::mt19937 rng(42);
  std::set<int> ended;
  std::size_t peak_live = 0;
  for (int f = 1; f <= 400; ++f) {
    std::vector<Detection> d;
    // Short-lived objects at random places, a few at a time.
    for (int k = 0; k < 4; ++k) d.push_back(det(50 + double(rng() % 540), 100 + double(rng() % 280)));
    FramePacket p = step(*tr, f, d);
    for (const TrackEnd& e : p.ended) EXPECT_TRUE(ended.insert(e.id).second) << "ended twice " << e.id;
    for (const TrackOutput& t : p.tracks) EXPECT_EQ(ended.count(t.id), 0u) << "reported after its end " << t.id;
    EXPECT_GE(p.stage_ms[int(Stage::Association)], 0.0);
    EXPECT_GE(p.stage_ms[int(Stage::Scoring)], 0.0);
    peak_live = std::max(peak_live, tr->live_targets());
  }
  EXPECT_GT(tr->next_id(), 400);
  EXPECT_LT(peak_live, 200u);  // bounded by mdp_max_lost, not by the stream length
  EXPECT_LE(tr->pooled_targets(), peak_live + 4);
  // Frame numbers must increase.
  EXPECT_THROW(step(*tr, 400, {}), InputError);
}

// ---- recorded sequence: TUD-Campus with its pixels ----

std::string dump(const std::string& seq, const TrackerConfig& cfg) {
  std::ostringstream out;
  auto tr = make_tracker(cfg);
  const SeqInfo info = read_seqinfo(seq + "/seqinfo.ini");
  const std::vector<MotRow> det = read_mot_file(seq + "/det/det.txt");
  char buf[256];
  FramePacket p;
  for (int f = 1; f <= info.length; ++f) {
    p.frame = f;
    p.width = info.width;
    p.height = info.height;
    p.detections.clear();
    for (const MotRow& r : det)
      if (r.frame == f) p.detections.push_back(Detection{r.box, r.conf, {}});
    std::snprintf(buf, sizeof buf, "%s/%s/%06d%s", seq.c_str(), info.im_dir.c_str(), f, info.im_ext.c_str());
    p.image = cv::imread(buf, cv::IMREAD_COLOR);
    if (p.image.empty()) throw std::runtime_error(std::string("cannot read ") + buf);
    tr->update(p);
    for (const TrackOutput& t : p.tracks) {
      std::snprintf(buf, sizeof buf, "%d,%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g\n", f, t.id, int(t.state), t.box.x, t.box.y,
                    t.box.w, t.box.h, t.score);
      out << buf;
    }
    for (const TrackEnd& e : p.ended) out << "end," << f << ',' << e.id << ',' << e.first_frame << ',' << e.last_frame << ',' << e.length << '\n';
  }
  p.ended.clear();
  tr->finish(p);
  for (const TrackEnd& e : p.ended) out << "finish," << e.id << ',' << e.first_frame << ',' << e.last_frame << ',' << e.length << '\n';
  return out.str();
}

TEST(MdpReplay, TudCampusWithPixelsIsDeterministicAndMatchesTheGolden) {
  const std::string seq = std::string(CUETRACK_SHARED_DIR) + "/data/mot/TUD-Campus";
  if (!std::filesystem::exists(seq + "/img1/000001.jpg")) GTEST_SKIP() << "no " << seq;
  const std::string a = dump(seq, mdp_cfg()), b = dump(seq, mdp_cfg());
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b) << "two runs differ";
  const std::string golden = std::string(CUETRACK_SOURCE_DIR) + "/tests/pipeline/association/golden/mdp_tud_campus.txt";
  if (const char* up = std::getenv("CUETRACK_UPDATE_GOLDEN"); up && std::string(up) == "1") {
    std::filesystem::create_directories(std::filesystem::path(golden).parent_path());
    std::ofstream(golden, std::ios::binary) << a;
    GTEST_SKIP() << "golden rewritten: " << golden;
  }
  std::ifstream in(golden, std::ios::binary);
  ASSERT_TRUE(in) << "missing " << golden << " (regenerate: see the top of this file)";
  std::stringstream g;
  g << in.rdbuf();
  const std::string want = g.str();
  if (a != want) {
    std::size_t k = 0, line = 1;
    for (; k < a.size() && k < want.size() && a[k] == want[k]; ++k) line += a[k] == '\n';
    ADD_FAILURE() << "output differs from " << golden << " at line " << line << " (sizes " << a.size() << " vs "
                  << want.size() << ")";
  }
}

}  // namespace
}  // namespace cuetrack
