// Parity and speed check of the exported appearance CNN in OpenCV's cv::dnn.
// Build: g++ -O2 -std=c++17 check_cvdnn.cc -o check_cvdnn $(pkg-config --cflags --libs opencv4)
// Usage: check_cvdnn model.onnx input.bin output.bin N [iters]
//   input.bin: N*3*128*64 float32 little-endian (NCHW, RGB, 0..255); output.bin: N*D float32.
// Prints max abs difference and the mean forward time per call.
#include <opencv2/dnn.hpp>
#include <opencv2/core.hpp>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>
static std::vector<float> readf(const char* p) {
  std::ifstream f(p, std::ios::binary);
  std::vector<char> b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::vector<float> v(b.size() / 4);
  std::memcpy(v.data(), b.data(), v.size() * 4);
  return v;
}
int main(int argc, char** argv) {
  if (argc < 5) { std::fprintf(stderr, "usage: %s model.onnx in.bin out.bin N [iters]\n", argv[0]); return 2; }
  int n = std::atoi(argv[4]);
  int iters = argc > 5 ? std::atoi(argv[5]) : 200;
  cv::setNumThreads(1);
  cv::dnn::Net net = cv::dnn::readNetFromONNX(argv[1]);
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  std::vector<float> in = readf(argv[2]), ref = readf(argv[3]);
  int sz[4] = {n, 3, 128, 64};
  cv::Mat blob(4, sz, CV_32F, in.data());
  net.setInput(blob);
  cv::Mat out = net.forward();
  double md = 0;
  const float* o = out.ptr<float>();
  for (size_t i = 0; i < ref.size() && i < out.total(); ++i) md = std::max(md, (double)std::fabs(o[i] - ref[i]));
  std::printf("out elements %zu ref %zu max_abs_diff %.3g\n", (size_t)out.total(), ref.size(), md);
  auto t0 = std::chrono::steady_clock::now();
  std::clock_t c0 = std::clock();
  for (int i = 0; i < iters; ++i) { net.setInput(blob); out = net.forward(); }
  double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / iters;
  double cms = 1000.0 * double(std::clock() - c0) / CLOCKS_PER_SEC / iters;
  std::printf("forward wall %.3f ms, cpu %.3f ms per call (batch %d, 1 thread) = %.3f ms cpu per crop\n", ms, cms, n,
              cms / n);
  return md < 1e-4 ? 0 : 1;
}
