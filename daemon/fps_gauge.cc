#include "daemon/fps_gauge.h"

namespace cuetrack {

FpsGauge::FpsGauge(double window_s, double min_spacing_s) : window_(window_s), spacing_(min_spacing_s) {}

void FpsGauge::start(time_point t, std::uint64_t frames) {
  samples_.clear();
  samples_.push_back({t, frames});
}

void FpsGauge::sample(time_point t, std::uint64_t frames) {
  if (samples_.empty()) return;  // not started
  if (t < samples_.back().t) return;  // clocks are steady; ignore a stale caller
  if (samples_.size() >= 2 && t - samples_[samples_.size() - 2].t < spacing_)
    samples_.back() = {t, frames};  // merge with the previous close sample
  else
    samples_.push_back({t, frames});
  // Keep exactly one sample at or before t - window: the window's base.
  while (samples_.size() >= 2 && samples_[1].t <= t - window_) samples_.pop_front();
}

double FpsGauge::rate(time_point t, std::uint64_t frames) const {
  if (samples_.empty()) return 0;
  // The base: the newest sample at or before t - window, else the start.
  const Sample* base = &samples_.front();
  for (const Sample& s : samples_) {
    if (s.t > t - window_) break;
    base = &s;
  }
  const double secs = std::chrono::duration<double>(t - base->t).count();
  if (secs < kMinElapsedS || frames < base->frames) return 0;
  return double(frames - base->frames) / secs;
}

}  // namespace cuetrack
