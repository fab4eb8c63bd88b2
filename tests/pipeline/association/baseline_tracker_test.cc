// pipeline/association/baseline_tracker: the baseline lifecycle (the default
// tracker): SORT-like births and deaths, occlusions, ids, the similarity's
// hooks, bad detections, and quality floors on public detections.
#include "pipeline/association/baseline_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <tuple>

#include "core/error.h"
#include "pipeline/association/tracker.h"
#include "pipeline/scoring/similarity.h"
#include "tests/pipeline/association/mot_replay.h"
#include "tests/support/input_error.h"
#include "tests/support/tracker_scene.h"

namespace cuetrack {
namespace {

using testing::det;
using testing::find_id;

const TrackOutput* nearest(const FramePacket& p, double cx, double cy) {
  const TrackOutput* best = nullptr;
  double bd = 1e300;
  for (const auto& t : p.tracks) {
    const double d = std::hypot(t.box.cx() - cx, t.box.cy() - cy);
    if (d < bd) bd = d, best = &t;
  }
  return best;
}

// Feeds frames 1..n; dets(f) gives the detections of frame f.
template <class F>
std::vector<FramePacket> run(Tracker& tr, int n, F dets) {
  std::vector<FramePacket> out;
  for (int f = 1; f <= n; ++f) {
    FramePacket p;
    p.frame = f;
    p.detections = dets(f);
    tr.update(p);
    out.push_back(std::move(p));
  }
  return out;
}

TEST(Tracker, FirstFramesAreReportedAsSortDoesThenTentativeUntilMinHits) {
  TrackerConfig cfg;  // min_hits 3
  auto tr = make_tracker(cfg);
  // One target from frame 1; a second appears at frame 10.
  auto ps = run(*tr, 14, [](int f) {
    std::vector<Detection> d{det(100 + 2 * f, 200)};
    if (f >= 10) d.push_back(det(400, 200));
    return d;
  });
  for (int f = 1; f <= 14; ++f) {
    const auto* a = find_id(ps[f - 1], 1);
    ASSERT_NE(a, nullptr) << f;
    EXPECT_EQ(a->state, TrackState::Tracked) << f;
  }
  // The late target: Tentative for its first min_hits - 1 frames, then Tracked.
  // A tentative target has no public id (0); it gets the next one, 2, when confirmed.
  for (int f : {10, 11}) {
    const auto* b = nearest(ps[f - 1], 400, 200);
    ASSERT_NE(b, nullptr) << f;
    EXPECT_EQ(b->id, 0) << f;
    EXPECT_EQ(b->state, TrackState::Tentative) << f;
  }
  const auto* b12 = nearest(ps[11], 400, 200);
  ASSERT_NE(b12, nullptr);
  EXPECT_EQ(b12->id, 2);
  EXPECT_EQ(b12->state, TrackState::Tracked);
  EXPECT_EQ(find_id(ps[13], 2)->state, TrackState::Tracked);
  EXPECT_GE(ps[0].stage_ms[int(Stage::Scoring)], 0.0);
  EXPECT_GE(ps[13].stage_ms[int(Stage::Association)], 0.0);
}

TEST(Tracker, CrossingTargetsKeepTheirIds) {
  TrackerConfig cfg;
  auto tr = make_tracker(cfg);
  // A walks right, B walks left, 30 px apart vertically: their boxes overlap
  // heavily around frame 20 (IoU ~0.5 and more).
  auto ax = [](int f) { return 100.0 + 10 * f; };
  auto bx = [](int f) { return 500.0 - 10 * f; };
  auto ps = run(*tr, 40, [&](int f) { return std::vector<Detection>{det(ax(f), 200), det(bx(f), 230)}; });
  const int a = nearest(ps[4], ax(5), 200)->id, b = nearest(ps[4], bx(5), 230)->id;
  ASSERT_NE(a, b);
  for (int f = 5; f <= 40; ++f) {
    const auto* ta = find_id(ps[f - 1], a);
    const auto* tb = find_id(ps[f - 1], b);
    ASSERT_NE(ta, nullptr) << f;
    ASSERT_NE(tb, nullptr) << f;
    EXPECT_NEAR(ta->box.cx(), ax(f), 3.0) << "frame " << f;
    EXPECT_NEAR(tb->box.cx(), bx(f), 3.0) << "frame " << f;
    EXPECT_EQ(ps[f - 1].tracks.size(), 2u) << f;
  }
}

TEST(Tracker, ShortOcclusionIsReportedLostAndKeepsTheId) {
  TrackerConfig cfg;
  cfg.baseline.max_age = 10;
  auto tr = make_tracker(cfg);
  auto x = [](int f) { return 100.0 + 5 * f; };
  auto ps = run(*tr, 30, [&](int f) {
    if (f >= 15 && f <= 20) return std::vector<Detection>{};  // 6 missed frames < max_age
    return std::vector<Detection>{det(x(f), 200)};
  });
  const int id = find_id(ps[13], 1) ? 1 : -1;
  ASSERT_EQ(id, 1);
  for (int f = 15; f <= 20; ++f) {
    const auto* t = find_id(ps[f - 1], id);
    ASSERT_NE(t, nullptr) << f;
    EXPECT_EQ(t->state, TrackState::Lost) << f;
    EXPECT_NEAR(t->box.cx(), x(f), 3.0) << "coasting follows the motion, frame " << f;
    EXPECT_LT(t->score, 1.0);
  }
  for (int f = 21; f <= 30; ++f) {
    ASSERT_EQ(ps[f - 1].tracks.size(), 1u) << f;
    EXPECT_EQ(ps[f - 1].tracks[0].id, id) << f;
    EXPECT_EQ(ps[f - 1].tracks[0].state, TrackState::Tracked) << f;
  }
  for (const auto& p : ps) EXPECT_TRUE(p.ended.empty());
}

TEST(Tracker, LongOcclusionEndsTheTrackOnceWithItsTrackedSpan) {
  TrackerConfig cfg;
  cfg.baseline.max_age = 5;
  auto tr = make_tracker(cfg);
  // Present in frames 1..19, then gone.
  auto ps = run(*tr, 40, [](int f) { return f <= 19 ? std::vector<Detection>{det(100 + 3 * f, 200)} : std::vector<Detection>{}; });
  int ends = 0;
  for (const auto& p : ps) {
    for (const auto& e : p.ended) {
      ++ends;
      EXPECT_EQ(p.frame, 19 + cfg.baseline.max_age + 1) << "dies when it has missed more than max_age frames";
      EXPECT_EQ(e.id, 1);
      EXPECT_EQ(e.first_frame, 1);
      EXPECT_EQ(e.last_frame, 19);
      EXPECT_EQ(e.length, 19);
    }
  }
  EXPECT_EQ(ends, 1);
  for (int f = 20; f <= 24; ++f) EXPECT_EQ(find_id(ps[f - 1], 1)->state, TrackState::Lost);
  for (int f = 25; f <= 40; ++f) EXPECT_TRUE(ps[f - 1].tracks.empty()) << f;
  FramePacket last = ps.back();
  last.ended.clear();
  tr->finish(last);
  EXPECT_TRUE(last.ended.empty()) << "already ended";
}

TEST(Tracker, TentativeTargetsDieOnTheirFirstMissAndIdsAreNeverReused) {
  TrackerConfig cfg;
  auto tr = make_tracker(cfg);
  // A steady target; a one-frame false positive at frames 10 and 20.
  auto ps = run(*tr, 25, [](int f) {
    std::vector<Detection> d{det(100, 200)};
    if (f == 10 || f == 20) d.push_back(det(500, 200));
    return d;
  });
  const auto* fp1 = nearest(ps[9], 500, 200);
  ASSERT_EQ(fp1->state, TrackState::Tentative);
  EXPECT_EQ(fp1->id, 0) << "tentative: no public id";
  EXPECT_EQ(ps[10].tracks.size(), 1u);
  const auto* fp2 = nearest(ps[19], 500, 200);
  EXPECT_EQ(fp2->id, 0);
  for (const auto& p : ps) EXPECT_TRUE(p.ended.empty()) << "never-Tracked targets end silently";
  auto* bt = dynamic_cast<BaselineTracker*>(tr.get());
  ASSERT_NE(bt, nullptr);
  EXPECT_EQ(bt->live_targets(), 1u);
  EXPECT_EQ(bt->ids_issued(), 1) << "the false positives spent no id";
  EXPECT_EQ(bt->next_id(), 4) << "internal keys are never reused";
}

TEST(Tracker, FinishEndsEveryRemainingTrack) {
  TrackerConfig cfg;
  auto tr = make_tracker(cfg);
  auto ps = run(*tr, 10, [](int f) { return std::vector<Detection>{det(100, 200), det(400, 200)}; });
  FramePacket& last = ps.back();
  tr->finish(last);
  ASSERT_EQ(last.ended.size(), 2u);
  for (const auto& e : last.ended) {
    EXPECT_EQ(e.first_frame, 1);
    EXPECT_EQ(e.last_frame, 10);
    EXPECT_EQ(e.length, 10);
  }
  EXPECT_NE(last.ended[0].id, last.ended[1].id);
}

TEST(Tracker, GapsInFrameNumbersAdvanceTheMotionAndDecreasingFramesAreRejected) {
  TrackerConfig cfg;
  auto tr = make_tracker(cfg);
  FramePacket p;
  p.source = "cam0";
  for (int f = 1; f <= 10; ++f) {
    p.frame = f;
    p.detections = {det(100 + 10 * f, 200)};
    tr->update(p);
  }
  // Frame 13 arrives after 10: the target moved 30 px and is still matched.
  p.frame = 13;
  p.detections = {det(230, 200)};
  tr->update(p);
  ASSERT_EQ(p.tracks.size(), 1u);
  EXPECT_EQ(p.tracks[0].id, 1);
  EXPECT_EQ(p.tracks[0].state, TrackState::Tracked);
  p.frame = 12;
  const std::string m = testing::message_of([&] { tr->update(p); });
  EXPECT_NE(m.find("cam0: frame 12 after frame 13"), std::string::npos) << m;
}

// Random walkers that enter, leave, get missed and jitter.
std::vector<std::vector<Detection>> random_scene(unsigned seed, int frames, int people, bool features) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(50, 1200), uv(-4, 4), jit(-2, 2), u01(0, 1);
  struct W { double x, y, vx, vy; int until; std::vector<float> f; };
  std::vector<W> ws;
  auto spawn = [&](int f) {
    W w{ux(rng), ux(rng) / 2, uv(rng), uv(rng) / 2, f + 20 + int(u01(rng) * 80), {}};
    if (features) {
      w.f.resize(8);
      double s = 0;
      for (float& v : w.f) v = float(u01(rng)), s += v * v;
      for (float& v : w.f) v = float(v / std::sqrt(s));
    }
    return w;
  };
  for (int k = 0; k < people; ++k) ws.push_back(spawn(1));
  std::vector<std::vector<Detection>> out(std::size_t(frames) + 1);
  for (int f = 1; f <= frames; ++f) {
    for (auto& w : ws) {
      if (f > w.until) w = spawn(f);
      w.x += w.vx, w.y += w.vy;
      if (u01(rng) < 0.1) continue;  // missed
      Detection d = det(w.x + jit(rng), w.y + jit(rng), 40, 100);
      d.feature = w.f;
      out[std::size_t(f)].push_back(d);
    }
    if (u01(rng) < 0.3) out[std::size_t(f)].push_back(det(ux(rng), ux(rng) / 2));  // clutter
  }
  return out;
}

struct SceneRun {
  std::vector<TrackOutput> tracks;
  std::vector<std::pair<int, TrackEnd>> ended;
};

SceneRun run_scene(const std::vector<std::vector<Detection>>& scene, const TrackerConfig& cfg) {
  auto tr = make_tracker(cfg);
  SceneRun r;
  FramePacket p;
  p.width = 1400, p.height = 800;
  for (std::size_t f = 1; f < scene.size(); ++f) {
    p.frame = int(f);
    p.detections = scene[f];
    tr->update(p);
    r.tracks.insert(r.tracks.end(), p.tracks.begin(), p.tracks.end());
    for (const auto& e : p.ended) r.ended.push_back({p.frame, e});
  }
  p.ended.clear();
  tr->finish(p);
  for (const auto& e : p.ended) r.ended.push_back({p.frame + 1, e});
  return r;
}

TEST(Tracker, IdsAreUniquePerFrameAndNeverComeBackAfterTheirEnd) {
  for (bool features : {false, true}) {
    const auto scene = random_scene(7, 400, 15, features);
    TrackerConfig cfg;
    auto tr = make_tracker(cfg);
    std::set<int> ended_ids;
    std::map<int, int> tracked_count, first_tracked, last_tracked;
    FramePacket p;
    for (std::size_t f = 1; f < scene.size(); ++f) {
      p.frame = int(f);
      p.detections = scene[f];
      tr->update(p);
      std::set<int> seen;
      for (const auto& t : p.tracks) {
        if (t.state == TrackState::Tentative && t.id == 0) continue;  // no public id yet
        EXPECT_GE(t.id, 1);
        EXPECT_TRUE(seen.insert(t.id).second) << "duplicate id " << t.id << " in frame " << f;
        EXPECT_EQ(ended_ids.count(t.id), 0u) << "id " << t.id << " reported after its end";
        if (t.state == TrackState::Tracked) {
          if (!tracked_count[t.id]++) first_tracked[t.id] = int(f);
          last_tracked[t.id] = int(f);
        }
      }
      for (const auto& e : p.ended) {
        EXPECT_TRUE(ended_ids.insert(e.id).second) << "ended twice: " << e.id;
        EXPECT_EQ(seen.count(e.id), 0u);
      }
    }
    p.ended.clear();  // finish() appends to the last packet's ends
    tr->finish(p);
    for (const auto& e : p.ended) EXPECT_TRUE(ended_ids.insert(e.id).second);
    // Every track that was ever Tracked ended exactly once, with its span.
    EXPECT_EQ(ended_ids.size(), tracked_count.size());
    for (const auto& [id, n] : tracked_count) EXPECT_EQ(ended_ids.count(id), 1u) << id;
    // Public ids count from 1 without gaps, in the order the tracks were confirmed.
    ASSERT_FALSE(tracked_count.empty());
    EXPECT_EQ(tracked_count.begin()->first, 1);
    EXPECT_EQ(tracked_count.rbegin()->first, int(tracked_count.size()));
    for (const auto& [id, f] : first_tracked)
      if (first_tracked.count(id + 1)) {
        EXPECT_LE(f, first_tracked[id + 1]) << id;
      }
    auto* bt = dynamic_cast<BaselineTracker*>(tr.get());
    EXPECT_EQ(bt->live_targets(), 0u);
    EXPECT_LE(bt->pooled_targets(), 60u) << "the pool is bounded by the peak live count";
  }
}

TEST(Tracker, SpansInTrackEndMatchTheReportedFrames) {
  const auto scene = random_scene(11, 300, 10, false);
  TrackerConfig cfg;
  const SceneRun r = run_scene(scene, cfg);
  std::map<int, int> n;  // Tracked frames per id
  for (const auto& t : r.tracks)
    if (t.state == TrackState::Tracked) ++n[t.id];
  ASSERT_FALSE(r.ended.empty());
  for (const auto& [at, e] : r.ended) {
    EXPECT_EQ(e.length, n[e.id]) << e.id;
    EXPECT_LE(e.first_frame, e.last_frame);
    EXPECT_LE(e.last_frame, at);
    EXPECT_GE(e.length, 1);
    EXPECT_LE(e.length, e.last_frame - e.first_frame + 1);
  }
}

TEST(Tracker, DeterministicBitForBit) {
  for (bool features : {false, true}) {
    const auto scene = random_scene(3, 300, 20, features);
    TrackerConfig cfg;
    const SceneRun a = run_scene(scene, cfg), b = run_scene(scene, cfg);
    ASSERT_EQ(a.tracks.size(), b.tracks.size());
    for (std::size_t k = 0; k < a.tracks.size(); ++k) {
      EXPECT_EQ(a.tracks[k].id, b.tracks[k].id);
      EXPECT_EQ(a.tracks[k].state, b.tracks[k].state);
      EXPECT_EQ(std::memcmp(&a.tracks[k].box, &b.tracks[k].box, sizeof(Box)), 0);
      EXPECT_EQ(std::memcmp(&a.tracks[k].score, &b.tracks[k].score, sizeof(double)), 0);
    }
    ASSERT_EQ(a.ended.size(), b.ended.size());
    for (std::size_t k = 0; k < a.ended.size(); ++k) {
      EXPECT_EQ(a.ended[k].first, b.ended[k].first);
      EXPECT_EQ(a.ended[k].second.id, b.ended[k].second.id);
      EXPECT_EQ(a.ended[k].second.length, b.ended[k].second.length);
    }
  }
}

TEST(Tracker, AppearanceSeparatesTargetsThatMotionCannot) {
  // Two people swap places between frames 10 and 11 (a jump motion cannot
  // explain either way); their features tell them apart... the gate must
  // still allow both pairs, so they stand close: 10 px apart.
  TrackerConfig cfg;
  auto tr = make_tracker(cfg);
  const std::vector<float> red{1, 0}, blue{0, 1};
  auto ps = run(*tr, 20, [&](int f) {
    Detection a = det(f <= 10 ? 200 : 210, 200), b = det(f <= 10 ? 210 : 200, 200);
    a.feature = red;
    b.feature = blue;
    return std::vector<Detection>{a, b};
  });
  const int red_id = nearest(ps[9], 200, 200)->id;
  const int blue_id = nearest(ps[9], 210, 200)->id;
  ASSERT_NE(red_id, blue_id);
  for (int f = 11; f <= 20; ++f) {
    EXPECT_NEAR(find_id(ps[f - 1], red_id)->box.cx(), 210, 4.0) << f;
    EXPECT_NEAR(find_id(ps[f - 1], blue_id)->box.cx(), 200, 4.0) << f;
  }
}

// A similarity that records the hooks, to check the seam's contract.
class Recorder final : public Similarity {
 public:
  std::vector<std::string> log;
  void begin_frame(const FramePacket& p) override { log.push_back("frame " + std::to_string(p.frame)); }
  void score(const std::vector<const Target*>& ts, const std::vector<Detection>& ds, CostMatrix& cost) override {
    inner_.score(ts, ds, cost);
  }
  void on_target_created(const Target& t, const Detection&) override { log.push_back("created " + std::to_string(t.id)); }
  void on_target_updated(const Target& t, const Detection* d) override {
    log.push_back((d ? "matched " : "missed ") + std::to_string(t.id));
  }
  void on_target_removed(int id) override { log.push_back("removed " + std::to_string(id)); }

 private:
  HandcraftedSimilarity inner_;
};

TEST(Tracker, SimilarityHooksFollowTheLifecycle) {
  TrackerConfig cfg;
  cfg.baseline.max_age = 1;
  cfg.baseline.min_hits = 1;  // born at once, so it coasts instead of dying as a tentative target
  auto rec = std::make_unique<Recorder>();
  Recorder* r = rec.get();
  BaselineTracker tr(cfg, std::move(rec));
  FramePacket p;
  const std::vector<std::vector<Detection>> frames{{det(100, 200)}, {det(101, 200)}, {}, {}};
  for (std::size_t f = 0; f < frames.size(); ++f) {
    p.frame = int(f) + 1;
    p.detections = frames[f];
    tr.update(p);
  }
  const std::vector<std::string> want{"frame 1", "created 1", "frame 2", "matched 1", "frame 3",
                                      "missed 1", "frame 4",   "removed 1"};
  EXPECT_EQ(r->log, want);
}

TEST(Tracker, BadDetectionsAreIgnoredNotFatal) {
  TrackerConfig cfg;
  auto tr = make_tracker(cfg);
  FramePacket p;
  p.frame = 1;
  p.detections = {det(100, 200), Detection{Box{0, 0, 0, 50}, 1, {}}, Detection{Box{NAN, 0, 10, 50}, 1, {}}};
  tr->update(p);
  EXPECT_EQ(p.tracks.size(), 1u);
  // Features of a different layout are an error, named.
  p.frame = 2;
  p.detections = {det(100, 200)};
  p.detections[0].feature = {1.f};
  tr->update(p);
  p.frame = 3;
  p.detections[0].feature = {0.6f, 0.8f};
  EXPECT_THROW(tr->update(p), InputError);
}

TEST(TrackerOnData, TudStadtmittePublicDetections) {
  const std::string dir = std::string(CUETRACK_SHARED_DIR) + "/data/mot/TUD-Stadtmitte";
  if (!std::filesystem::exists(dir + "/det/det.txt")) GTEST_SKIP() << "no shared data at " << dir;
  TrackerConfig cfg;
  const auto r = motcheck::replay(dir, cfg);
  // 179 frames, 10 people: a sane tracker makes a few dozen ids, not hundreds.
  EXPECT_LT(r.max_id, 120);
  EXPECT_GT(r.rows.size(), 500u);
  const auto s = motcheck::score_mot(dir + "/gt/gt.txt", r.rows);
  // Measured 0.54 MOTA / 0.49 IDF1 with the defaults (docs/tracker.md); these
  // floors catch a broken tracker, not small tuning changes.
  EXPECT_GT(s.mota, 0.45);
  EXPECT_GT(s.idf1, 0.40);
}

TEST(TrackerOnData, Mot17_04DpmPublicDetections) {
  const std::string dir = std::string(CUETRACK_SHARED_DIR) + "/data/mot/MOT17-04-DPM";
  if (!std::filesystem::exists(dir + "/gt/gt.txt")) GTEST_SKIP() << "no shared data at " << dir;
  TrackerConfig cfg;
  // The detector stage's job, done here by hand: DPM score >= 0.
  const auto r = motcheck::replay(dir, cfg, 0.0);
  EXPECT_LT(r.max_id, 2000);
  const auto s = motcheck::score_mot(dir + "/gt/gt.txt", r.rows);
  // Measured 0.341 MOTA / 0.374 IDF1 (docs/tracker.md).
  EXPECT_GT(s.mota, 0.28);
  EXPECT_GT(s.idf1, 0.30);
}

}  // namespace
}  // namespace cuetrack

namespace cuetrack {
namespace {

// The replay's scorer is only trusted because it reproduces the official
// devkit on a reference case.
TEST(MotCheck, ReproducesTheDevkitOnTheTudReference) {
  for (auto [seq, mota, idf1] : {std::tuple{"TUD-Stadtmitte", 0.564014, 0.644619}, std::tuple{"TUD-Campus", 0.526462, 0.557659}}) {
    const std::string dir = std::string(CUETRACK_SHARED_DIR) + "/data/metrics-reference/TUD/" + seq;
    if (!std::filesystem::exists(dir + "/test.txt")) GTEST_SKIP() << "no reference data at " << dir;
    std::vector<motcheck::ResultRow> rows;
    for (const MotRow& r : read_mot_file(dir + "/test.txt")) rows.push_back({r.frame, r.id, r.box});
    const auto s = motcheck::score_mot(dir + "/gt.txt", rows);
    EXPECT_NEAR(s.mota, mota, 1e-3) << seq;
    EXPECT_NEAR(s.idf1, idf1, 1e-3) << seq;
  }
}

}  // namespace
}  // namespace cuetrack
