#include "core/box.h"

#include <gtest/gtest.h>

using cuetrack::Box;
using cuetrack::iou;

TEST(Box, IouOfIdenticalBoxesIsOne) { EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0); }

TEST(Box, IouOfDisjointBoxesIsZero) { EXPECT_DOUBLE_EQ(iou({0, 0, 10, 10}, {20, 20, 5, 5}), 0.0); }

TEST(Box, IouOfHalfOverlap) {
  // Overlap 5x10 = 50, union 100 + 100 - 50 = 150.
  EXPECT_NEAR(iou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0, 1e-12);
}

TEST(Box, EmptyBoxHasZeroIou) { EXPECT_DOUBLE_EQ(iou({0, 0, 0, 0}, {0, 0, 0, 0}), 0.0); }
