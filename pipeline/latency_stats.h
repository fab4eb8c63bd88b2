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
