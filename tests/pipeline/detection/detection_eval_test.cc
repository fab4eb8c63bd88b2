// pipeline/detection/detection_eval: the one-to-one detection matcher.
#include "pipeline/detection/detection_eval.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

using namespace cuetrack;

TEST(MatchBoxes, OneToOneAtIouThreshold) {
  std::vector<Box> gt{{0, 0, 10, 10}, {100, 0, 10, 10}};
  // Two detections on the first box: only one may count.
  std::vector<Box> dets{{1, 0, 10, 10}, {0, 1, 10, 10}, {300, 0, 10, 10}};
  std::vector<std::pair<int, int>> pairs;
  DetCounts c = match_boxes(gt, dets, 0.5, &pairs);
  EXPECT_EQ(c.tp, 1u);
  EXPECT_EQ(c.fp, 2u);
  EXPECT_EQ(c.fn, 1u);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].first, 0);
  EXPECT_NEAR(c.mean_iou(), 90.0 / 110.0, 1e-9);
  // IoU just under the threshold does not match.
  c = match_boxes({{0, 0, 10, 10}}, {{5, 0, 10, 10}}, 0.5);  // IoU 1/3
  EXPECT_EQ(c.tp, 0u);
  // Max cardinality beats greedy best-IoU: d0 fits g0 best (0.90) but must
  // take g1 (0.60) so that d1, which only reaches g0 (0.67), matches too.
  c = match_boxes({{0, 0, 10, 10}, {3, 0, 10, 10}}, {{0.5, 0, 10, 10}, {-2, 0, 10, 10}}, 0.5);
  EXPECT_EQ(c.tp, 2u);
  c = match_boxes({}, {}, 0.5);
  EXPECT_EQ(c.recall(), 0.0);
  EXPECT_EQ(c.precision(), 0.0);
}
