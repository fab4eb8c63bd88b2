// Micro-benchmarks of the detection stage: det.txt lookup per frame and the
// built-in detector per vtest.avi frame on one thread.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "pipeline/detection/builtin.h"
#include "pipeline/detection/det_file.h"

using namespace cuetrack;

static void BM_DetFileLookup(benchmark::State& state) {
  // 1000 frames x 20 boxes, like a busy MOT17 sequence.
  std::string path = "/tmp/cuetrack_detector_bench_det.txt";
  {
    std::ofstream f(path);
    for (int fr = 1; fr <= 1000; ++fr)
      for (int i = 0; i < 20; ++i) f << fr << ",-1," << 10 * i << "," << fr % 500 << ",30,80," << 0.5 << ",-1,-1,-1\n";
  }
  DetFileDetector det(path);
  std::remove(path.c_str());
  cv::Mat none;
  int fr = 0;
  for (auto _ : state) {
    fr = fr % 1000 + 1;
    benchmark::DoNotOptimize(det.detect(none, fr));
  }
}
BENCHMARK(BM_DetFileLookup);

static void BM_BuiltinVtest(benchmark::State& state) {
  cv::setNumThreads(1);
  cv::VideoCapture cap(CUETRACK_VTEST);
  std::vector<cv::Mat> frames;
  cv::Mat f;
  while (frames.size() < 200 && cap.read(f)) frames.push_back(f.clone());
  if (frames.empty()) {
    state.SkipWithError("vtest.avi not readable");
    return;
  }
  BuiltinDetector det;
  // Warm the background model first, so the loop measures steady state.
  for (std::size_t i = 0; i < 50 && i < frames.size(); ++i) det.detect(frames[i], int(i) + 1);
  std::size_t i = 50 % frames.size();
  for (auto _ : state) {
    benchmark::DoNotOptimize(det.detect(frames[i], int(i) + 1));
    i = (i + 1) % frames.size();
  }
}
BENCHMARK(BM_BuiltinVtest)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
