#include "pipeline/latency_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cuetrack {
namespace {
constexpr double kMinMs = 1e-3, kMaxMs = 1e5;
const double kLogSpan = std::log(kMaxMs / kMinMs);
}  // namespace

void LatencyHistogram::add(double ms) {
  int b;
  if (!(ms >= kMinMs)) b = 0;
  else if (ms >= kMaxMs) b = kBuckets + 1;
  else b = 1 + std::min(kBuckets - 1, int(std::log(ms / kMinMs) / kLogSpan * kBuckets));
  ++buckets_[std::size_t(b)];
  ++count_;
  sum_ += ms;
  max_ = std::max(max_, ms);
}

double LatencyHistogram::quantile(double q) const {
  if (count_ == 0) return 0;
  const std::uint64_t rank = std::uint64_t(std::ceil(std::clamp(q, 0.0, 1.0) * double(count_)));
  std::uint64_t seen = 0;
  for (int b = 0; b < kBuckets + 2; ++b) {
    seen += buckets_[std::size_t(b)];
    if (seen >= std::max<std::uint64_t>(rank, 1)) {
      if (b == 0) return 0.0;
      if (b == kBuckets + 1) return max_;
      const double lo = kMinMs * std::exp(kLogSpan * (b - 1) / kBuckets);
      const double hi = kMinMs * std::exp(kLogSpan * b / kBuckets);
      return std::min(std::sqrt(lo * hi), max_);
    }
  }
  return max_;
}

double LatencyHistogram::bucket_upper_ms(int b) {
  if (b <= 0) return kMinMs;
  if (b > kBuckets) return std::numeric_limits<double>::infinity();
  return kMinMs * std::exp(kLogSpan * b / kBuckets);
}

std::uint64_t LatencyHistogram::count_at_or_below(double le_ms) const {
  if (!(le_ms >= kMinMs)) return 0;
  if (le_ms == std::numeric_limits<double>::infinity()) return count_;
  // Tolerance so that an edge given in decimal (0.1 ms) includes its bucket.
  const double limit = le_ms * (1 + 1e-9);
  static const std::array<double, kBuckets + 1> upper = [] {
    std::array<double, kBuckets + 1> u{};
    for (int b = 0; b <= kBuckets; ++b) u[std::size_t(b)] = bucket_upper_ms(b);
    return u;
  }();
  std::uint64_t n = buckets_[0];
  for (int b = 1; b <= kBuckets && upper[std::size_t(b)] <= limit; ++b) n += buckets_[std::size_t(b)];
  return n;
}

void LatencyHistogram::merge(const LatencyHistogram& o) {
  for (std::size_t i = 0; i < buckets_.size(); ++i) buckets_[i] += o.buckets_[i];
  count_ += o.count_;
  sum_ += o.sum_;
  max_ = std::max(max_, o.max_);
}

void LatencyStats::add(const FramePacket& p) {
  double sum = 0;
  for (int s = 0; s < kStageCount; ++s) {
    stage[std::size_t(s)].add(p.stage_ms[std::size_t(s)]);
    sum += p.stage_ms[std::size_t(s)];
  }
  total.add(sum);
}

}  // namespace cuetrack
