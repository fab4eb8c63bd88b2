// Microseconds per frame of BaselineTracker::update() with N synthetic
// detections per frame (N people walking on straight lines with jitter,
// a few entering and leaving), no appearance features.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "pipeline/association/baseline_tracker.h"

namespace {

using namespace cuetrack;

// Precomputed frames so that the benchmark times only the tracker.
std::vector<std::vector<Detection>> make_frames(int n, int frames, bool features) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(0, 1800), uy(0, 800), uv(-3, 3), jit(-1.5, 1.5);
  struct Walker { double x, y, vx, vy, h; };
  std::vector<Walker> w(static_cast<std::size_t>(n));
  for (auto& p : w) p = {ux(rng), uy(rng), uv(rng), uv(rng), 80 + ux(rng) / 18};
  std::vector<std::vector<Detection>> out(static_cast<std::size_t>(frames));
  std::uniform_int_distribution<int> drop(0, 19);
  std::uniform_real_distribution<float> uf(0, 1);
  for (int f = 0; f < frames; ++f) {
    for (auto& p : w) {
      p.x += p.vx, p.y += p.vy;
      if (p.x < 0 || p.x > 1800 || p.y < 0 || p.y > 800) p = {ux(rng), uy(rng), uv(rng), uv(rng), p.h};  // a new person
      if (drop(rng) == 0) continue;  // 5% missed detections
      Detection d{Box{p.x + jit(rng), p.y + jit(rng), p.h * 0.4, p.h}, 1.0, {}};
      if (features) {
        d.feature.resize(64);
        float s = 0;
        for (float& v : d.feature) v = uf(rng), s += v * v;
        for (float& v : d.feature) v /= std::sqrt(s);
      }
      out[std::size_t(f)].push_back(std::move(d));
    }
  }
  return out;
}

void BM_TrackerUpdate(benchmark::State& state) {
  const int n = int(state.range(0));
  const bool features = state.range(1) != 0;
  const int frames = 200;
  const auto data = make_frames(n, frames, features);
  TrackerConfig cfg;
  // One packet per distinct frame, reused cyclically: update() only reads
  // detections, so the loop times the tracker alone (no copies, no pauses).
  std::vector<FramePacket> packets(static_cast<std::size_t>(frames));
  for (int k = 0; k < frames; ++k) {
    packets[std::size_t(k)].width = 1920, packets[std::size_t(k)].height = 1080;
    packets[std::size_t(k)].detections = data[std::size_t(k)];
  }
  auto tracker = make_tracker(cfg);
  int f = 0;
  for (auto _ : state) {
    FramePacket& p = packets[std::size_t(f % frames)];
    p.frame = ++f;
    tracker->update(p);
    benchmark::DoNotOptimize(p.tracks.data());
  }
  // Live targets (tracked + coasting) at the end: the rows of the cost matrix.
  if (auto* bt = dynamic_cast<BaselineTracker*>(tracker.get())) state.counters["live"] = double(bt->live_targets());
}
BENCHMARK(BM_TrackerUpdate)
    ->ArgsProduct({{10, 50, 100, 200}, {0, 1}})
    ->ArgNames({"dets", "features"})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
