#include "pipeline/association/lifecycle_common.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

struct RemovalLog final : Similarity {
  std::vector<int> removed;
  void score(const std::vector<const Target*>&, const std::vector<Detection>&, CostMatrix&) override {}
  void on_target_removed(int id) override { removed.push_back(id); }
};

FramePacket packet(int frame) {
  FramePacket p;
  p.source = "cam0";
  p.frame = frame;
  return p;
}

TrackOutput output(TrackState state, Box box, double score) {
  TrackOutput o;
  o.id = 99;  // report_track sets it
  o.state = state, o.box = box, o.score = score;
  return o;
}

TEST(FrameClock, CountsStepsAndRejectsFramesThatDoNotIncrease) {
  FrameClock c;
  EXPECT_EQ(c.advance(packet(5)), 1);  // the first frame is one step, whatever its number
  EXPECT_EQ(c.advance(packet(6)), 1);
  EXPECT_EQ(c.advance(packet(9)), 3);  // a gap
  EXPECT_EQ(c.frames_seen, 3);
  EXPECT_EQ(c.last_frame, 9);
  EXPECT_EQ(testing::message_of([&] { c.advance(packet(9)); }),
            "cam0: frame 9 after frame 9: the tracker needs increasing frame numbers");
  EXPECT_THROW(c.advance(packet(4)), InputError);
  EXPECT_EQ(c.frames_seen, 3);  // a rejected frame changes nothing
}

TEST(LifecycleCommon, InitTargetResetsARecycledTarget) {
  KalmanBoxFilter kf(KalmanParams{1.0 / 20, 1.0 / 160});
  Target t(4);
  // A used target: history, feature, counters.
  Detection old{Box{0, 0, 10, 20}, 0.5, {1.f, 0.f}};
  for (int f = 1; f <= 6; ++f) push_observation(t, old, f, 0.9);
  t.hits = 6, t.hit_streak = 6, t.age = 9, t.time_since_update = 3, t.tracked_frames = 5;
  t.first_tracked_frame = 1, t.last_tracked_frame = 5;

  Detection d{Box{100, 50, 20, 40}, 2.5, {0.f, 1.f}};
  init_target(t, 7, d, 12, kf, 0.9);
  EXPECT_EQ(t.id, 7);
  ASSERT_EQ(t.history.size(), 1u);
  EXPECT_EQ(t.history.back().frame, 12);
  EXPECT_DOUBLE_EQ(t.history.back().box.x, 100);
  EXPECT_EQ(t.feature, (std::vector<float>{0.f, 1.f}));  // the old mean is gone, not blended
  EXPECT_EQ(t.birth_frame, 12);
  EXPECT_EQ(t.last_seen_frame, 12);
  EXPECT_EQ(t.hits, 1);
  EXPECT_EQ(t.hit_streak, 1);
  EXPECT_EQ(t.age, 0);
  EXPECT_EQ(t.time_since_update, 0);
  EXPECT_EQ(t.tracked_frames, 0);
  EXPECT_EQ(t.first_tracked_frame, 0);
  EXPECT_DOUBLE_EQ(t.score, 2.5);
  EXPECT_DOUBLE_EQ(t.predicted.w, 20);
  EXPECT_NEAR(t.kalman.box().cx(), 110, 1e-9);
}

TEST(LifecycleCommon, PushObservationKeepsTheLastHistoryLengthAndBlendsFeatures) {
  Target t(3);
  for (int f = 1; f <= 5; ++f) push_observation(t, Detection{Box{double(f), 0, 10, 20}, 1, {}}, f, 0.9);
  ASSERT_EQ(t.history.size(), 3u);
  EXPECT_EQ(t.history.back().frame, 5);
  EXPECT_TRUE(t.feature.empty());  // no pixels: no appearance memory
  push_observation(t, Detection{Box{6, 0, 10, 20}, 1, {0.6f, 0.8f}}, 6, 0.9);
  EXPECT_EQ(t.feature, (std::vector<float>{0.6f, 0.8f}));  // the first feature starts the mean
  push_observation(t, Detection{Box{7, 0, 10, 20}, 1, {1.f, 0.f}}, 7, 0.9);
  ASSERT_EQ(t.feature.size(), 2u);
  // 0.9 * (0.6, 0.8) + 0.1 * (1, 0) = (0.64, 0.72), then L2-normalised.
  EXPECT_NEAR(t.feature[0], 0.64 / std::sqrt(0.64 * 0.64 + 0.72 * 0.72), 1e-6);
  EXPECT_NEAR(t.feature[1], 0.72 / std::sqrt(0.64 * 0.64 + 0.72 * 0.72), 1e-6);
  EXPECT_EQ(t.history.back().feature, (std::vector<float>{1.f, 0.f}));
}

TEST(LifecycleCommon, EndTargetReportsOnlyTargetsThatWereTracked) {
  RemovalLog sim;
  FramePacket p = packet(20);
  Target never(2), tracked(2);
  never.id = 3;
  tracked.id = 4;
  tracked.public_id = 2;  // the id users saw
  tracked.first_tracked_frame = 8, tracked.last_tracked_frame = 19, tracked.tracked_frames = 10;
  end_target(never, sim, p);
  end_target(tracked, sim, p);
  ASSERT_EQ(p.ended.size(), 1u);
  EXPECT_EQ(p.ended[0].id, 2);
  EXPECT_EQ(p.ended[0].first_frame, 8);
  EXPECT_EQ(p.ended[0].last_frame, 19);
  EXPECT_EQ(p.ended[0].length, 10);
  EXPECT_EQ(sim.removed, (std::vector<int>{3, 4}));  // the similarity forgets both (by internal id)
}

TEST(LifecycleCommon, PublicIdsAreGivenAtTheFirstTrackedReportWithoutGaps) {
  Target a(2), b(2), c(2);
  int next = 1;
  EXPECT_EQ(report_id(a, TrackState::Tentative, next), 0);
  EXPECT_EQ(report_id(b, TrackState::Tracked, next), 1);
  EXPECT_EQ(report_id(a, TrackState::Tentative, next), 0);
  EXPECT_EQ(report_id(a, TrackState::Tracked, next), 2);
  EXPECT_EQ(report_id(b, TrackState::Lost, next), 1);
  EXPECT_EQ(report_id(a, TrackState::Tentative, next), 2) << "an id once given stays";
  EXPECT_EQ(next, 3);
  // init_target (a recycled target) forgets it.
  init_target(a, 9, Detection{Box{0, 0, 10, 20}, 1.0, {}}, 1, KalmanBoxFilter(KalmanParams{0.05, 0.00625}), 0.9);
  EXPECT_EQ(a.public_id, 0);
  EXPECT_EQ(c.public_id, 0);
}

TEST(LifecycleCommon, ReportTrackGivesTheIdAndCountsOnlyTrackedFrames) {
  Target t(2);
  int next = 4;
  FramePacket p = packet(10);
  report_track(t, output(TrackState::Tentative, Box{1, 2, 10, 20}, 0.5), p, next);
  ASSERT_EQ(p.tracks.size(), 1u);
  EXPECT_EQ(p.tracks[0].id, 0);
  EXPECT_EQ(p.tracks[0].box.x, 1);
  EXPECT_EQ(p.tracks[0].score, 0.5);
  EXPECT_EQ(t.tracked_frames, 0) << "a tentative report does not count";
  for (int frame : {11, 12}) {
    p = packet(frame);
    report_track(t, output(TrackState::Tracked, Box{}, 1.0), p, next);
    ASSERT_EQ(p.tracks.size(), 1u);
    EXPECT_EQ(p.tracks[0].id, 4);
  }
  p = packet(13);
  report_track(t, output(TrackState::Lost, Box{}, 0.9), p, next);
  EXPECT_EQ(p.tracks[0].id, 4) << "a Lost report keeps the id";
  p = packet(15);
  report_track(t, output(TrackState::Tracked, Box{}, 1.0), p, next);
  EXPECT_EQ(next, 5);
  EXPECT_EQ(t.first_tracked_frame, 11);
  EXPECT_EQ(t.last_tracked_frame, 15);
  EXPECT_EQ(t.tracked_frames, 3) << "Lost and tentative frames are not Tracked frames";
  // What end_target reports from these counts.
  RemovalLog sim;
  end_target(t, sim, p);
  ASSERT_EQ(p.ended.size(), 1u);
  EXPECT_EQ(p.ended[0].id, 4);
  EXPECT_EQ(p.ended[0].length, 3);
}

}  // namespace
}  // namespace cuetrack
