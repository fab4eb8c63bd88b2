// Speed of the learned similarity (docs/learned-model.md):
//   BM_Cnn/<model>/<batch>    ms per crop of the appearance CNN (native engine, or cv::dnn with auto:0)
//   BM_CnnEngine/...          ms per crop on each engine (cv::dnn, native, XNNPACK), one core, batch 1 and 16
//   BM_Score/<pairs gated>    LSTM + scoring of a frame of T targets x D detections (A+M+I, H=128, k=100)
//   BM_Frame                  CNN for 10 detections + A+M+I similarity of 10 x 10, one thread
// Threads: the last argument (1 or 2) caps oneTBB and cv::dnn.
// The similarity uses random weights of the trained sizes (speed does not depend on the values);
// the CNN benchmarks need models/appearance_cnn_b{1,16}.onnx (skipped when absent) and the
// OSNet file from /work/shared/models (user-model example).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <random>

#include <opencv2/core.hpp>
#include <tbb/global_control.h>

#include "core/error.h"
#include "pipeline/features/cnn_appearance.h"
#include "pipeline/scoring/learned_similarity.h"
#include "tests/pipeline/scoring/learned_fixture.h"

namespace cuetrack {
namespace {

// The trained models: $CUETRACK_MODELS_DIR, else the repository's models/.
const std::string kModels = std::getenv("CUETRACK_MODELS_DIR") ? std::getenv("CUETRACK_MODELS_DIR")
                                                                : std::string(CUETRACK_SOURCE_DIR) + "/models";

struct Threads {
  tbb::global_control gc;
  explicit Threads(int n) : gc(tbb::global_control::max_allowed_parallelism, std::size_t(n)) { cv::setNumThreads(n); }
};

const std::string& ami_model() {
  static const std::string p = [] {
    testing::RandomModelSpec s;
    s.H = 128;
    s.k = 100;
    s.dA = 128;
    s.scale = 0.08f;
    return testing::write_random_model(s, "bench_AMI.ctw");
  }();
  return p;
}

std::vector<float> unit(std::mt19937& rng, std::size_t n) {
  std::normal_distribution<float> g;
  std::vector<float> v(n);
  double s = 0;
  for (auto& x : v) x = g(rng), s += double(x) * x;
  for (auto& x : v) x = float(x / std::sqrt(s));
  return v;
}

// T walkers with 6 matched frames of history, then one frame of D detections.
struct ScoreScene {
  std::unique_ptr<LearnedSimilarity> sim;
  std::vector<std::unique_ptr<Target>> targets;
  std::vector<const Target*> view;
  FramePacket now;

  ScoreScene(int T, int D, bool prefilter) {
    LearnedParams p;
    p.model = ami_model();
    p.prefilter = prefilter;
    p.min_prob = 0;
    sim = std::make_unique<LearnedSimilarity>(p);
    std::mt19937 rng(1);
    std::vector<std::vector<float>> look;
    for (int i = 0; i < std::max(T, D); ++i) look.push_back(unit(rng, 128));
    auto dets_at = [&](int f, int n) {
      std::vector<Detection> d(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) {
        const double cx = 100 + 150 * (i % 12) + 3 * f, cy = 300 + 250 * (i / 12);
        d[std::size_t(i)].box = {cx - 30, cy - 80, 60, 160};
        d[std::size_t(i)].feature = look[std::size_t(i)];
      }
      return d;
    };
    for (int f = 1; f <= 7; ++f) {
      FramePacket p;
      p.frame = f;
      p.width = 1920;
      p.height = 1080;
      p.detections = dets_at(f, T);
      sim->begin_frame(p);
      for (int i = 0; i < T; ++i) {
        if (f == 1) {
          targets.push_back(std::make_unique<Target>(8));
          targets.back()->id = i + 1;
          view.push_back(targets.back().get());
          sim->on_target_created(*targets.back(), p.detections[std::size_t(i)]);
        } else {
          sim->on_target_updated(*targets[std::size_t(i)], &p.detections[std::size_t(i)]);
        }
        targets[std::size_t(i)]->predicted = p.detections[std::size_t(i)].box;
      }
    }
    now.frame = 8;
    now.width = 1920;
    now.height = 1080;
    now.detections = dets_at(8, D);
  }
};

// args: targets, detections, prefilter, threads. Each iteration scores every pair; the
// per-target history features are cached (as for targets missed in the previous frame).
void BM_Score(benchmark::State& st) {
  const int T = int(st.range(0)), D = int(st.range(1));
  Threads th(int(st.range(3)));
  ScoreScene sc(T, D, st.range(2) != 0);
  CostMatrix cost;
  std::size_t scored = 0;
  for (auto _ : st) {
    sc.sim->begin_frame(sc.now);
    sc.sim->score(sc.view, sc.now.detections, cost);
    benchmark::DoNotOptimize(cost.cost.data());
  }
  for (float x : sc.sim->last_probabilities()) scored += !std::isnan(x);
  st.counters["pairs_scored"] = double(scored);
  st.counters["us_per_pair"] = benchmark::Counter(double(scored) * 1e-6, benchmark::Counter::kIsIterationInvariantRate |
                                                                             benchmark::Counter::kInvert);
}
// Cached: targets whose history did not change since the last frame (missed), only the pairs.
BENCHMARK(BM_Score)->ArgNames({"T", "D", "prefilter", "threads"})
    ->Args({10, 10, 0, 1})->Args({10, 10, 1, 1})->Args({10, 10, 0, 2})->Args({50, 50, 1, 1})->Args({50, 50, 1, 2})
    ->Unit(benchmark::kMicrosecond);

// The full per-frame cost when every target was matched in the previous frame: the hooks push
// the new observation, so score() recomputes every target's cue LSTMs over its window, then the pairs.
void BM_ScoreFresh(benchmark::State& st) {
  const int T = int(st.range(0)), D = int(st.range(1));
  Threads th(int(st.range(3)));
  ScoreScene sc(T, D, st.range(2) != 0);
  CostMatrix cost;
  FramePacket p = sc.now;
  for (auto _ : st) {
    sc.sim->begin_frame(p);
    sc.sim->score(sc.view, p.detections, cost);
    for (int i = 0; i < T; ++i) sc.sim->on_target_updated(*sc.targets[std::size_t(i)], &p.detections[std::size_t(i % D)]);
    ++p.frame;
    benchmark::DoNotOptimize(cost.cost.data());
  }
}
BENCHMARK(BM_ScoreFresh)->ArgNames({"T", "D", "prefilter", "threads"})
    ->Args({10, 10, 0, 1})->Args({10, 10, 1, 1})->Args({10, 10, 0, 2})->Args({50, 50, 1, 1})->Args({50, 50, 1, 2})
    ->Unit(benchmark::kMicrosecond);

cv::Mat frame_image() {
  static const cv::Mat img = [] {
    cv::Mat m(1080, 1920, CV_8UC3);
    cv::randu(m, 0, 255);
    return m;
  }();
  return img;
}

std::unique_ptr<CnnAppearanceExtractor> make_cnn(const std::string& which, int batch, benchmark::State& st,
                                                 const std::string& engine = "auto") {
  FeaturesConfig c;
  c.kind = "cnn";
  c.nets = 2;
  c.engine = engine;
  if (which == "project") {
    c.model = kModels + "/appearance_cnn_b" + std::to_string(batch) + ".onnx";
    c.batch = batch;
  } else {
    c.model = std::string(CUETRACK_SHARED_DIR) + "/models/osnet_x0_25_msmt17.onnx";
    c.input_width = 128;
    c.input_height = 256;
    c.batch = batch;
    c.scale = 1.0 / 255;
    c.mean = {0.485, 0.456, 0.406};
    c.stddev = {0.229, 0.224, 0.225};
  }
  if (!std::filesystem::exists(c.model)) {
    st.SkipWithError((c.model + " absent").c_str());
    return nullptr;
  }
  return std::make_unique<CnnAppearanceExtractor>(c);
}

// args: model (0 project, 1 osnet), batch, crops, threads, engine (1 auto: native for the project's CNN, 0 cv::dnn)
void BM_Cnn(benchmark::State& st) {
  Threads th(int(st.range(3)));
  auto ex = make_cnn(st.range(0) == 0 ? "project" : "osnet", int(st.range(1)), st, st.range(4) ? "auto" : "opencv");
  if (!ex) return;
  st.SetLabel(ex->engine());
  std::vector<Detection> d(std::size_t(st.range(2)));
  for (std::size_t i = 0; i < d.size(); ++i) d[i].box = {50.0 + 100 * double(i), 200, 60, 160};
  for (auto _ : st) ex->extract(frame_image(), d);
  st.counters["ms_per_crop"] = benchmark::Counter(double(d.size()) * 1e-3, benchmark::Counter::kIsIterationInvariantRate |
                                                                                benchmark::Counter::kInvert);
}
BENCHMARK(BM_Cnn)->ArgNames({"osnet", "batch", "crops", "threads", "auto"})
    ->Args({0, 1, 1, 1, 1})->Args({0, 1, 10, 1, 1})->Args({0, 16, 10, 1, 1})->Args({0, 16, 32, 1, 1})
    ->Args({0, 1, 10, 2, 1})->Args({0, 16, 32, 2, 1})
    ->Args({0, 1, 1, 1, 0})->Args({0, 1, 10, 1, 0})->Args({0, 16, 10, 1, 0})->Args({0, 16, 16, 1, 0})
    ->Args({0, 16, 32, 1, 0})->Args({0, 1, 10, 2, 0})->Args({0, 16, 32, 2, 0})->Args({1, 1, 1, 1, 1})
    ->Args({1, 1, 10, 2, 1})
    ->Unit(benchmark::kMillisecond);

// Each engine on one core: ms per crop for 16 crops at batch 1 (each crop alone) and at batch 16
// (one batch; the native engine runs crops one by one whatever the batch).
// args: model (0 project, 1 osnet), batch, engine (0 opencv, 1 native, 2 xnnpack)
void BM_CnnEngine(benchmark::State& st) {
  Threads th(1);
  static const char* names[] = {"opencv", "native", "xnnpack"};
  std::unique_ptr<CnnAppearanceExtractor> ex;
  try {
    ex = make_cnn(st.range(0) == 0 ? "project" : "osnet", int(st.range(1)), st, names[st.range(2)]);
  } catch (const InputError& e) {
    st.SkipWithError(e.what());
    return;
  }
  if (!ex) return;
  st.SetLabel(ex->engine());
  std::vector<Detection> d(16);
  for (std::size_t i = 0; i < d.size(); ++i) d[i].box = {50.0 + 100 * double(i), 200, 60, 160};
  for (auto _ : st) ex->extract(frame_image(), d);
  st.counters["ms_per_crop"] = benchmark::Counter(double(d.size()) * 1e-3, benchmark::Counter::kIsIterationInvariantRate |
                                                                                benchmark::Counter::kInvert);
}
BENCHMARK(BM_CnnEngine)->ArgNames({"osnet", "batch", "engine"})
    ->Args({0, 1, 0})->Args({0, 1, 1})->Args({0, 1, 2})->Args({0, 16, 0})->Args({0, 16, 1})->Args({0, 16, 2})
    ->Args({1, 1, 0})->Args({1, 1, 2})->Args({1, 16, 2})
    ->Unit(benchmark::kMillisecond);

// The target: CNN of 10 detections + the A+M+I similarity of 10 targets x 10 detections, one core.
void BM_Frame(benchmark::State& st) {
  Threads th(1);
  auto ex = make_cnn("project", int(st.range(0)), st, st.range(2) ? "auto" : "opencv");
  if (!ex) return;
  st.SetLabel(ex->engine());
  ScoreScene sc(10, 10, st.range(1) != 0);
  CostMatrix cost;
  FramePacket p = sc.now;
  for (auto _ : st) {
    sc.sim->begin_frame(p);
    ex->extract(frame_image(), p.detections);
    sc.sim->score(sc.view, p.detections, cost);
    for (int i = 0; i < 10; ++i) sc.sim->on_target_updated(*sc.targets[std::size_t(i)], &p.detections[std::size_t(i)]);
    ++p.frame;
    benchmark::DoNotOptimize(cost.cost.data());
  }
}
BENCHMARK(BM_Frame)->ArgNames({"batch", "prefilter", "auto"})
    ->Args({16, 0, 1})->Args({16, 1, 1})->Args({1, 0, 1})->Args({1, 1, 1})
    ->Args({16, 0, 0})->Args({16, 1, 0})->Args({1, 0, 0})->Args({1, 1, 0})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace cuetrack
