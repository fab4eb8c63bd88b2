// The `fps` gauge of a feed (/metrics, /api/sources, the status log): frames
// per second over the last `window` seconds, and, until the feed has run
// that long, over the time since it started, so a running feed never reads
// 0 in its first seconds.
//
// Not thread-safe: the owner guards it. start() when the feed begins
// processing, sample() now and then (a sample every few hundred ms is
// plenty; closer ones are merged), rate() at any time.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>

#include "core/clock.h"

namespace cuetrack {

class FpsGauge {
 public:
  using time_point = Clock::time_point;  // of the daemon's clock (core/clock.h)

  explicit FpsGauge(double window_s = 5.0, double min_spacing_s = 0.25);

  // The feed starts counting at `t` with `frames` already done (usually 0).
  void start(time_point t, std::uint64_t frames = 0);
  bool started() const { return !samples_.empty(); }

  // Records the frame count at `t`; samples older than the window are
  // forgotten except the newest of them, the base of the window.
  void sample(time_point t, std::uint64_t frames);

  // Frames per second at `t` with `frames` done: over the window when the
  // feed is older than it, else since start(). 0 before start() or in the
  // first `min_elapsed` after it (one frame over a millisecond is no rate).
  double rate(time_point t, std::uint64_t frames) const;

  static constexpr double kMinElapsedS = 0.1;

 private:
  struct Sample {
    time_point t;
    std::uint64_t frames;
  };
  std::chrono::duration<double> window_, spacing_;
  std::deque<Sample> samples_;  // oldest first; front() is the base
};

}  // namespace cuetrack
