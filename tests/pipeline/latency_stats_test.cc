// pipeline/latency_stats: the latency histogram: quantiles within a
// bucket's resolution, and the cumulative counts Prometheus buckets read.
#include "pipeline/latency_stats.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cuetrack {
namespace {

TEST(LatencyHistogram, QuantilesWithinBucketResolution) {
  LatencyHistogram h;
  for (int i = 1; i <= 1000; ++i) h.add(i * 0.01);  // 0.01 .. 10 ms
  EXPECT_NEAR(h.quantile(0.5), 5.0, 5.0 * 0.02);
  EXPECT_NEAR(h.quantile(0.99), 9.9, 9.9 * 0.02);
  EXPECT_NEAR(h.mean(), 5.005, 1e-9);
  EXPECT_DOUBLE_EQ(h.max(), 10.0);
  EXPECT_EQ(LatencyHistogram{}.quantile(0.5), 0.0);
}

TEST(LatencyHistogramBuckets, CumulativeCountsAtEdges) {
  LatencyHistogram h;
  h.add(0);      // below range
  h.add(0.5);
  h.add(1.5);
  h.add(20);
  h.add(2e5);    // above range
  EXPECT_EQ(h.count_at_or_below(1e-4), 0u);
  EXPECT_EQ(h.count_at_or_below(1e-3), 1u);
  EXPECT_EQ(h.count_at_or_below(1.0), 2u);
  EXPECT_EQ(h.count_at_or_below(10.0), 3u);
  EXPECT_EQ(h.count_at_or_below(100.0), 4u);
  EXPECT_EQ(h.count_at_or_below(1e5), 4u);
  EXPECT_EQ(h.count_at_or_below(INFINITY), 5u);
  EXPECT_DOUBLE_EQ(h.sum(), 0 + 0.5 + 1.5 + 20 + 2e5);
  EXPECT_NEAR(LatencyHistogram::bucket_upper_ms(LatencyHistogram::kBuckets / 8 * 3), 1.0, 1e-9);
  // Existing behaviour is unchanged.
  EXPECT_EQ(h.count(), 5u);
  EXPECT_DOUBLE_EQ(h.max(), 2e5);
}

}  // namespace
}  // namespace cuetrack
