#include "pipeline/targets/kalman.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cuetrack {
namespace {

Box at(double cx, double cy, double w, double h) { return Box{cx - w / 2, cy - h / 2, w, h}; }

TEST(Kalman, InitiateIsTheMeasurementWithZeroVelocity) {
  KalmanBoxFilter kf;
  const Box b{10, 20, 40, 100};
  const KalmanState s = kf.initiate(b);
  EXPECT_DOUBLE_EQ(s.box().x, 10);
  EXPECT_DOUBLE_EQ(s.box().y, 20);
  EXPECT_NEAR(s.box().w, 40, 1e-9);
  EXPECT_DOUBLE_EQ(s.box().h, 100);
  EXPECT_EQ(s.mean.tail<4>().norm(), 0.0);
}

TEST(Kalman, LearnsConstantVelocityAndPredictsAhead) {
  KalmanBoxFilter kf;
  const double vx = 6, vy = -2, w = 40, h = 100;
  KalmanState s = kf.initiate(at(100, 300, w, h));
  for (int k = 1; k <= 20; ++k) {
    kf.predict(s);
    kf.update(s, at(100 + vx * k, 300 + vy * k, w, h));
  }
  EXPECT_NEAR(s.mean(4), vx, 0.1);
  EXPECT_NEAR(s.mean(5), vy, 0.1);
  // Coast five frames: the prediction follows the line.
  for (int k = 21; k <= 25; ++k) kf.predict(s);
  const Box p = s.box();
  EXPECT_NEAR(p.cx(), 100 + vx * 25, 1.0);
  EXPECT_NEAR(p.cy(), 300 + vy * 25, 1.0);
  EXPECT_NEAR(p.h, h, 0.5);
  EXPECT_NEAR(p.w, w, 0.5);
}

TEST(Kalman, UncertaintyGrowsWhileCoastingAndShrinksOnUpdate) {
  KalmanBoxFilter kf;
  KalmanState s = kf.initiate(at(0, 0, 40, 100));
  const double p0 = s.cov(0, 0);
  kf.predict(s);
  const double p1 = s.cov(0, 0);
  kf.predict(s);
  EXPECT_GT(p1, p0);
  EXPECT_GT(s.cov(0, 0), p1);
  const double before = s.cov(0, 0);
  kf.update(s, at(0, 0, 40, 100));
  EXPECT_LT(s.cov(0, 0), before);
  // The covariance stays symmetric.
  EXPECT_LT((s.cov - s.cov.transpose()).norm(), 1e-9);
}

TEST(Kalman, GatingDistanceSeparatesNearFromFar) {
  KalmanBoxFilter kf;
  KalmanState s = kf.initiate(at(200, 200, 40, 100));
  for (int k = 1; k <= 10; ++k) {
    kf.predict(s);
    kf.update(s, at(200 + 3 * k, 200, 40, 100));
  }
  kf.predict(s);
  EXPECT_LT(kf.gating_distance(s, at(233, 200, 40, 100)), KalmanBoxFilter::kChi2Gate95);
  EXPECT_GT(kf.gating_distance(s, at(400, 200, 40, 100)), KalmanBoxFilter::kChi2Gate95);
}

TEST(Kalman, HeightNeverCollapsesWhenShrinking) {
  KalmanBoxFilter kf;
  KalmanState s = kf.initiate(at(0, 0, 20, 50));
  for (int k = 1; k <= 10; ++k) {
    kf.predict(s);
    kf.update(s, at(0, 0, 20 - k, 50 - 4 * k));
  }
  for (int k = 0; k < 200; ++k) kf.predict(s);
  EXPECT_GE(s.mean(3), 1.0);
  EXPECT_GT(s.mean(2), 0.0);
  EXPECT_GT(s.box().h, 0.0);
  EXPECT_TRUE(std::isfinite(s.box().x));
}

}  // namespace
}  // namespace cuetrack
