#include "daemon/fps_gauge.h"

#include <gtest/gtest.h>

using namespace cuetrack;
using namespace std::chrono_literals;

namespace {
const FpsGauge::time_point t0{};
}

TEST(FpsGauge, ZeroBeforeStartAndInTheFirstInstant) {
  FpsGauge g(5.0);
  EXPECT_EQ(g.rate(t0 + 1s, 10), 0);
  g.start(t0);
  EXPECT_EQ(g.rate(t0 + 1ms, 1), 0);  // one frame over a millisecond is no rate
}

TEST(FpsGauge, RateSinceStartUntilTheWindowHasFilled) {
  FpsGauge g(5.0);
  g.start(t0);
  // 25 frames per second, sampled every 100 ms.
  for (int k = 1; k <= 10; ++k) g.sample(t0 + k * 100ms, std::uint64_t(k * 25 / 10));
  EXPECT_NEAR(g.rate(t0 + 1s, 25), 25.0, 1e-9);      // after one second, not 0
  EXPECT_NEAR(g.rate(t0 + 500ms, 12), 24.0, 1e-9);    // half a second: 12 frames
  EXPECT_NEAR(g.rate(t0 + 200ms, 5), 25.0, 1e-9);
}

TEST(FpsGauge, OverTheWindowOnceFilled) {
  FpsGauge g(2.0);
  g.start(t0);
  // 10 fps for 3 s, then 40 fps.
  std::uint64_t n = 0;
  auto t = t0;
  for (int k = 0; k < 30; ++k) g.sample(t += 100ms, n += 1);
  EXPECT_NEAR(g.rate(t, n), 10.0, 1e-9);
  for (int k = 0; k < 30; ++k) g.sample(t += 100ms, n += 4);
  // The last 2 s are all at 40 fps; the start's 10 fps is forgotten.
  EXPECT_NEAR(g.rate(t, n), 40.0, 1e-9);
}

TEST(FpsGauge, DropsToZeroAfterTheFeedStopsForAWindow) {
  FpsGauge g(1.0);
  g.start(t0);
  auto t = t0;
  for (int k = 0; k < 20; ++k) g.sample(t += 100ms, std::uint64_t(k + 1));
  EXPECT_GT(g.rate(t, 20), 0);
  for (int k = 0; k < 20; ++k) g.sample(t += 100ms, 20);
  EXPECT_EQ(g.rate(t, 20), 0);
}

TEST(FpsGauge, CloseSamplesAreMergedSoMemoryIsBounded) {
  FpsGauge g(5.0, 0.25);
  g.start(t0);
  auto t = t0;
  for (int k = 0; k < 100000; ++k) g.sample(t += 1ms, std::uint64_t(k));
  // 100 s of samples every millisecond: the rate is still right.
  EXPECT_NEAR(g.rate(t, 100000), 1000.0, 1.0);
}

TEST(FpsGauge, RestartResetsTheCount) {
  FpsGauge g(5.0);
  g.start(t0);
  g.sample(t0 + 1s, 100);
  g.start(t0 + 2s);  // a new pipeline counts from 0 again
  EXPECT_NEAR(g.rate(t0 + 3s, 30), 30.0, 1e-9);
  EXPECT_EQ(g.rate(t0 + 3s, 0), 0);
}
