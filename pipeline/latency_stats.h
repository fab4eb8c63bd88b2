// Per-stage latency distributions with constant memory: a log-spaced
// histogram from 1 us to 100 s (1.9% bucket width), so a daemon running for
// months reports percentiles without keeping every sample.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "pipeline/frame.h"

namespace cuetrack {

class LatencyHistogram {
 public:
  static constexpr int kBuckets = 1000;
  void add(double ms);
  // q in [0, 1]; 0 when empty. Returns the bucket's geometric centre.
  double quantile(double q) const;
  std::uint64_t count() const { return count_; }
  double mean() const { return count_ ? sum_ / double(count_) : 0.0; }
  double max() const { return max_; }
  double sum() const { return sum_; }  // milliseconds
  // Samples in the buckets whose upper edge is <= le_ms: a cumulative count
  // for Prometheus `le` buckets. Exact when le_ms is a bucket edge (every
  // power of ten from 1e-3 to 1e5 ms is one), else it leaves out the one
  // bucket that straddles le_ms (1.9% wide). Values below 1 us count for any
  // le_ms >= 1e-3; values >= 100 s only for +inf (count()).
  std::uint64_t count_at_or_below(double le_ms) const;
  // Upper edge in ms of bucket b (1..kBuckets); bucket 0 holds values below
  // 1e-3 ms and bucket kBuckets+1 values >= 1e5 ms.
  static double bucket_upper_ms(int b);
  void merge(const LatencyHistogram& o);

 private:
  std::array<std::uint64_t, kBuckets + 2> buckets_{};  // [0]: below range, [kBuckets+1]: above
  std::uint64_t count_ = 0;
  double sum_ = 0, max_ = 0;
};

// One histogram per stage plus end-to-end ("total", capture to output).
struct LatencyStats {
  std::array<LatencyHistogram, kStageCount> stage;
  LatencyHistogram total;
  void add(const FramePacket& p);
};

}  // namespace cuetrack
