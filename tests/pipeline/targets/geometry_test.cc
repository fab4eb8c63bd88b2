#include "pipeline/targets/geometry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace cuetrack {
namespace {

TEST(UsableBox, NeedsAFinitePositiveBox) {
  EXPECT_TRUE(usable_box(Box{-5, -5, 1, 2}));
  EXPECT_FALSE(usable_box(Box{0, 0, 0, 10}));
  EXPECT_FALSE(usable_box(Box{0, 0, 10, -1}));
  EXPECT_FALSE(usable_box(Box{NAN, 0, 10, 10}));
  EXPECT_FALSE(usable_box(Box{0, 0, std::numeric_limits<double>::infinity(), 10}));
}

TEST(InsideFraction, OfTheBoxAreaInTheFrame) {
  EXPECT_DOUBLE_EQ(inside_fraction(Box{10, 10, 20, 40}, 100, 100), 1.0);
  EXPECT_DOUBLE_EQ(inside_fraction(Box{-10, 0, 20, 40}, 100, 100), 0.5);        // half out on the left
  EXPECT_DOUBLE_EQ(inside_fraction(Box{90, 80, 20, 40}, 100, 100), 0.25);       // a quarter in, bottom right
  EXPECT_DOUBLE_EQ(inside_fraction(Box{200, 200, 20, 40}, 100, 100), 0.0);      // wholly outside
  EXPECT_DOUBLE_EQ(inside_fraction(Box{-500, -500, 20, 40}, 0, 0), 1.0);        // unknown frame size
  EXPECT_DOUBLE_EQ(inside_fraction(Box{10, 10, 0, 40}, 100, 100), 1.0);         // empty box
}

TEST(SecondStage, IouWithTheLastObservedBox) {
  Target a(4);
  a.history.push().box = Box{0, 0, 40, 100};
  const Target empty(4);  // no observation: nothing to match on
  const std::vector<const Target*> ts{&a, &empty};
  const std::vector<Detection> ds{{Box{4, 0, 40, 100}, 1, {}}, {Box{30, 0, 40, 100}, 1, {}}};
  CostMatrix m;
  last_box_iou_cost(ts, ds, 0.5, m);
  ASSERT_EQ(m.rows, 2u);
  ASSERT_EQ(m.cols, 2u);
  EXPECT_NEAR(m.at(0, 0), 1.0 - iou(a.history.back().box, ds[0].box), 1e-12);
  EXPECT_TRUE(std::isinf(m.at(0, 1)));
  EXPECT_TRUE(std::isinf(m.at(1, 0)));
  EXPECT_TRUE(std::isinf(m.at(1, 1)));
}

}  // namespace
}  // namespace cuetrack
