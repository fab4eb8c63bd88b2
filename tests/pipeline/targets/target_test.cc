#include "pipeline/targets/target.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"

namespace cuetrack {
namespace {

TEST(RingBuffer, KeepsTheNewestInOrder) {
  RingBuffer<int> r(3);
  EXPECT_TRUE(r.empty());
  for (int k = 1; k <= 5; ++k) r.push() = k;
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0], 3);
  EXPECT_EQ(r[1], 4);
  EXPECT_EQ(r[2], 5);
  EXPECT_EQ(r.back(), 5);
  r.clear();
  EXPECT_EQ(r.size(), 0u);
}

TEST(Target, LastObservationIsTheNewestOfTheHistory) {
  Target t(2);
  EXPECT_EQ(t.last_observation(), nullptr);
  for (int f = 1; f <= 3; ++f) t.history.push().frame = f;
  ASSERT_NE(t.last_observation(), nullptr);
  EXPECT_EQ(t.last_observation()->frame, 3);
  EXPECT_EQ(t.history.size(), 2u);
}

TEST(BlendFeature, IsTheRenormalisedRunningMean) {
  std::vector<float> mean;
  blend_feature(mean, {}, 0.9);  // no pixels: nothing to blend
  EXPECT_TRUE(mean.empty());
  blend_feature(mean, {1.f, 0.f}, 0.9);  // the first feature is taken as it is
  EXPECT_EQ(mean, (std::vector<float>{1.f, 0.f}));
  blend_feature(mean, {0.f, 1.f}, 0.5);  // (0.5, 0.5), renormalised
  EXPECT_NEAR(mean[0], std::sqrt(0.5), 1e-6);
  EXPECT_NEAR(mean[1], std::sqrt(0.5), 1e-6);
  blend_feature(mean, {}, 0.5);
  EXPECT_NEAR(mean[0], std::sqrt(0.5), 1e-6);
}

TEST(BlendFeature, ASizeChangeIsAnInputError) {
  std::vector<float> mean{1.f, 0.f};
  EXPECT_THROW(blend_feature(mean, {1.f, 0.f, 0.f}, 0.9), InputError);
}

}  // namespace
}  // namespace cuetrack
