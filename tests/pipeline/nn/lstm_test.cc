// The float LSTM/FC layers (pipeline/nn/lstm.h) against an independent
// double reference, with every kernel the CPU-dispatch switch (isa.h) picks.
#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "pipeline/nn/ctw.h"
#include "pipeline/nn/isa.h"
#include "pipeline/nn/lstm.h"
#include "tests/pipeline/scoring/learned_fixture.h"

namespace cuetrack {
namespace {

using testing::RandomModelSpec;
using testing::Vec;

std::vector<float> rand_vec(std::mt19937& rng, std::size_t n, float lo = -1, float hi = 1) {
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = u(rng);
  return v;
}

TEST(Lstm, MatchesTheDoubleReferenceInBothKernels) {
  RandomModelSpec s;
  s.cues = "M";
  s.H = 13;
  const auto tensors = testing::random_model_tensors(s);
  const std::string p = testing::temp_path("lstm.ctw");
  CtwFile::save(p, tensors);
  const CtwFile f = CtwFile::load(p);
  const LstmLayer l = LstmLayer::load(f, "M.lstm", 2, 13);
  const auto w = testing::index(tensors);
  std::mt19937 rng(3);
  const int n = 5, T = 6;  // 5 sequences at once
  std::vector<std::vector<float>> xs(T);
  for (auto& x : xs) x = rand_vec(rng, 2 * n, -2, 2);
  for (int isa : {0, 1, 2}) {
    limit_kernel_isa(isa);
    const bool portable = isa == 0;
    std::vector<float> h(13 * n), c(13 * n), gates(52 * n);
    for (int t = 0; t < T; ++t) l.step(xs[std::size_t(t)].data(), n, h.data(), c.data(), gates.data(), t == 0);
    for (int j = 0; j < n; ++j) {
      std::vector<Vec> seq;
      for (int t = 0; t < T; ++t) seq.push_back(Vec(xs[std::size_t(t)].begin() + 2 * j, xs[std::size_t(t)].begin() + 2 * j + 2));
      const Vec ref = testing::ref_lstm(w, "M.lstm", seq).back();
      for (int i = 0; i < 13; ++i) EXPECT_NEAR(h[std::size_t(j * 13 + i)], ref[std::size_t(i)], 2e-6) << portable;
    }
  }
  limit_kernel_isa(2);
}

TEST(Gemm, KernelsAgreeOnOddSizes) {
  std::mt19937 rng(5);
  for (int out : {1, 3, 4, 7, 33}) {
    for (int in : {1, 2, 7, 8, 9, 49, 300}) {
      for (int n : {1, 2, 3, 4, 7}) {
        const auto w = rand_vec(rng, std::size_t(out * in)), x = rand_vec(rng, std::size_t(in * n));
        for (int isa : {0, 1, 2}) {
          limit_kernel_isa(isa);
          std::vector<float> y(std::size_t(out * n), 1.f), y0(std::size_t(out * n), 7.f);
          gemm_rowmajor(w.data(), out, in, x.data(), n, y.data(), true);
          gemm_rowmajor(w.data(), out, in, x.data(), n, y0.data(), false);
          for (int j = 0; j < n; ++j)
            for (int r = 0; r < out; ++r) {
              double ref = 0;
              for (int k = 0; k < in; ++k) ref += double(w[std::size_t(r * in + k)]) * x[std::size_t(j * in + k)];
              EXPECT_NEAR(y[std::size_t(j * out + r)], ref + 1, 1e-4) << kernel_isa_name();
              EXPECT_NEAR(y0[std::size_t(j * out + r)], ref, 1e-4) << kernel_isa_name();
            }
        }
        limit_kernel_isa(2);
      }
    }
  }
}

}  // namespace
}  // namespace cuetrack
