// How the cost per frame grows with detections per frame and with the
// number of tracked targets, for the two ends of the configuration space:
//
//   BM_Baseline:  colour-histogram features + baseline lifecycle + hand-crafted similarity
//   BM_FullModel: project CNN features + MDP lifecycle + learned A+M+I similarity
//
// Each iteration is one frame through the features and tracker stages, on
// one thread (a 1-worker task arena), of a rendered 960x540 scene of N
// people (two-coloured textured boxes) walking on straight lines with
// jitter, 5% missed detections, people leaving and new ones entering, and
// optionally `clutter` false detections per frame at random places.
// 30 frames run before timing, so targets are born and histories full.
// Counters: features_ms / tracker_ms (CPU) per frame, live targets at the
// end. Report CPU time: the machine is shared (docs/benchmarks.md).
// bench/plot_scaling.py turns `--benchmark_out=FILE` JSON into
// docs/scaling.png (docs/benchmarks.md).
#include <benchmark/benchmark.h>

#include <time.h>

#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/task_arena.h>

#include "pipeline/association/baseline_tracker.h"
#include "pipeline/association/mdp_tracker.h"
#include "pipeline/association/tracker.h"
#include "pipeline/features/appearance.h"

namespace {

using namespace cuetrack;
// CPU seconds of this thread: the arena has one slot, so every stage (and
// OpenCV's own parallel loops, which run on oneTBB) runs on this thread, and
// CPU time is the cost even when other processes take the cores.
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
const std::string kModels = std::string(CUETRACK_SOURCE_DIR) + "/models";

constexpr int kWidth = 960, kHeight = 540;

// N walkers; render() draws the frame and lists its detections.
class Scene {
 public:
  Scene(int n, int clutter) : rng_(42), clutter_(clutter) {
    background_.create(kHeight, kWidth, CV_8UC3);
    cv::randu(background_, cv::Scalar(60, 60, 60), cv::Scalar(110, 110, 110));
    walkers_.resize(std::size_t(n));
    for (auto& w : walkers_) respawn(w);
  }
  void render(cv::Mat& img, std::vector<Detection>& dets) {
    background_.copyTo(img);
    dets.clear();
    std::uniform_real_distribution<double> jit(-0.75, 0.75);
    std::uniform_int_distribution<int> drop(0, 19);
    for (auto& w : walkers_) {
      w.x += w.vx, w.y += w.vy;
      if (w.x < 0 || w.x + 0.4 * w.h > kWidth || w.y < 0 || w.y + w.h > kHeight) respawn(w);
      const cv::Rect r(int(w.x), int(w.y), int(0.4 * w.h), int(w.h));
      cv::rectangle(img, cv::Rect(r.x, r.y, r.width, r.height / 2), w.top, cv::FILLED);
      cv::rectangle(img, cv::Rect(r.x, r.y + r.height / 2, r.width, r.height - r.height / 2), w.bottom, cv::FILLED);
      cv::line(img, {r.x, r.y + r.height / 4}, {r.x + r.width, r.y + r.height / 3}, cv::Scalar(20, 20, 20), 2);
      if (drop(rng_) == 0) continue;  // 5% missed detections
      dets.push_back(Detection{Box{w.x + jit(rng_), w.y + jit(rng_), 0.4 * w.h, w.h}, 0.9, {}});
    }
    // False detections at random places: more detections, no more people.
    std::uniform_real_distribution<double> uh(40, 90), u01(0, 1);
    for (int i = 0; i < clutter_; ++i) {
      const double h = uh(rng_);
      dets.push_back(Detection{Box{u01(rng_) * (kWidth - 0.4 * h), u01(rng_) * (kHeight - h), 0.4 * h, h}, 0.5, {}});
    }
  }

 private:
  struct Walker {
    double x, y, vx, vy, h;
    cv::Scalar top, bottom;
  };
  void respawn(Walker& w) {
    std::uniform_real_distribution<double> uh(40, 90), uv(-1.5, 1.5), uc(0, 255);
    w.h = uh(rng_);
    w.x = std::uniform_real_distribution<double>(0, kWidth - 0.4 * w.h)(rng_);
    w.y = std::uniform_real_distribution<double>(0, kHeight - w.h)(rng_);
    w.vx = uv(rng_), w.vy = uv(rng_) / 2;
    w.top = cv::Scalar(uc(rng_), uc(rng_), uc(rng_));
    w.bottom = cv::Scalar(uc(rng_), uc(rng_), uc(rng_));
  }
  std::mt19937 rng_;
  int clutter_;
  cv::Mat background_;
  std::vector<Walker> walkers_;
};

std::size_t live_targets(Tracker& t) {
  if (auto* b = dynamic_cast<BaselineTracker*>(&t)) return b->live_targets();
  if (auto* m = dynamic_cast<MdpTracker*>(&t)) return m->live_targets();
  return 0;
}

void run(benchmark::State& state, const FeaturesConfig& fc, const TrackerConfig& tc) {
  tbb::task_arena arena(1);
  arena.execute([&] {
    const int n = int(state.range(0));
    Scene scene(n, int(state.range(1)));
    auto features = make_appearance_extractor(fc);
    auto tracker = make_tracker(tc);
    FramePacket p;
    p.width = kWidth, p.height = kHeight;
    int frame = 0;
    double feat_s = 0, track_s = 0, dets = 0;
    auto step = [&](bool timed) {
      if (timed) state.PauseTiming();
      scene.render(p.image, p.detections);
      p.frame = ++frame;
      if (timed) state.ResumeTiming();
      const double t0 = thread_cpu_s();
      features->extract(p.image, p.detections);
      const double t1 = thread_cpu_s();
      tracker->update(p);
      const double t2 = thread_cpu_s();
      benchmark::DoNotOptimize(p.tracks.data());
      if (timed) {
        feat_s += t1 - t0;
        track_s += t2 - t1;
        dets += double(p.detections.size());
      }
    };
    for (int i = 0; i < 30; ++i) step(false);
    for (auto _ : state) step(true);
    const double it = double(state.iterations());
    state.counters["features_ms"] = 1e3 * feat_s / it;
    state.counters["tracker_ms"] = 1e3 * track_s / it;
    state.counters["dets"] = dets / it;
    state.counters["live"] = double(live_targets(*tracker));
  });
}

void BM_Baseline(benchmark::State& state) {
  FeaturesConfig fc;  // histogram
  TrackerConfig tc;   // baseline + handcrafted
  tc.learned.fps = 25;
  run(state, fc, tc);
}

void BM_FullModel(benchmark::State& state) {
  FeaturesConfig fc;
  fc.kind = "cnn";
  fc.model = kModels + "/appearance_cnn_b1.onnx";
  fc.nets = 1;
  TrackerConfig tc;
  tc.lifecycle = "mdp";
  tc.similarity = "learned";
  tc.learned.model_dir = kModels;
  tc.learned.fps = 25;
  run(state, fc, tc);
}

// people:N/clutter:0 — detections and targets grow together (N people, ~0.95 N
// detections). people:50/clutter:K — 50 targets, 50 + K detections.
void args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"people", "clutter"});
  for (int n : {10, 50, 100, 200}) b->Args({n, 0});
  for (int k : {50, 150}) b->Args({50, k});
  b->Unit(benchmark::kMillisecond);
}
// The full model with the batch-16 CNN (a frame's crops 16 at a time, the
// last batch unpadded: docs/benchmarks.md, the fix).
void BM_FullModelB16(benchmark::State& state) {
  FeaturesConfig fc;
  fc.kind = "cnn";
  fc.model = kModels + "/appearance_cnn_b16.onnx";
  fc.batch = 16;
  fc.nets = 1;
  TrackerConfig tc;
  tc.lifecycle = "mdp";
  tc.similarity = "learned";
  tc.learned.model_dir = kModels;
  tc.learned.fps = 25;
  run(state, fc, tc);
}

BENCHMARK(BM_Baseline)->Apply(args);
BENCHMARK(BM_FullModel)->Apply(args)->MinTime(2.0);
BENCHMARK(BM_FullModelB16)->Apply(args)->MinTime(2.0);

}  // namespace
