#include "pipeline/nn/lstm.h"

#include <Eigen/Core>

#include "core/error.h"
#include "pipeline/nn/ctw.h"
#include "pipeline/nn/isa.h"

namespace cuetrack {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ColMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
using CMapR = Eigen::Map<const RowMat>;
using CMapC = Eigen::Map<const ColMat>;
using MapC = Eigen::Map<ColMat>;

std::uint32_t u(int v) { return std::uint32_t(v < 0 ? 0 : v); }

// y (out x n, column-major) (+)= W (out x in, row-major) x (in x n, column-major).
// Dot-product form: a block of W rows stays in L1 while every column passes.
// With AVX2+FMA (checked at run time) a 4-row x 3-column register-blocked
// kernel; otherwise Eigen's matrix-vector product per column. Neither
// allocates (Eigen's matrix-matrix product would, for its packing buffers).
#if defined(__x86_64__) && defined(__GNUC__)
#define CUETRACK_HAVE_AVX2_KERNEL 1
#include <immintrin.h>

__attribute__((target("avx2,fma"))) inline float hsum(__m256 v) {
  __m128 s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps(v, 1));
  s = _mm_add_ps(s, _mm_movehl_ps(s, s));
  s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
  return _mm_cvtss_f32(s);
}

template <int R, int C>
__attribute__((target("avx2,fma"), always_inline)) inline void block(const float* w, int in, const float* x, int r0,
                                                                    int j0, int out, float* y, bool acc) {
  __m256 a[R][C];
  #pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
    #pragma GCC unroll 8
    for (int c = 0; c < C; ++c) a[r][c] = _mm256_setzero_ps();
  const float* wr[R];
  const float* xc[C];
  #pragma GCC unroll 8
  for (int r = 0; r < R; ++r) wr[r] = w + std::size_t(r0 + r) * in;
  #pragma GCC unroll 8
  for (int c = 0; c < C; ++c) xc[c] = x + std::size_t(j0 + c) * in;
  int k = 0;
  for (; k + 8 <= in; k += 8) {
    __m256 xv[C];
    #pragma GCC unroll 8
    for (int c = 0; c < C; ++c) xv[c] = _mm256_loadu_ps(xc[c] + k);
    #pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const __m256 wv = _mm256_loadu_ps(wr[r] + k);
      #pragma GCC unroll 8
      for (int c = 0; c < C; ++c) a[r][c] = _mm256_fmadd_ps(wv, xv[c], a[r][c]);
    }
  }
  #pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
    #pragma GCC unroll 8
    for (int c = 0; c < C; ++c) {
      float s = hsum(a[r][c]);
      for (int kk = k; kk < in; ++kk) s += wr[r][kk] * xc[c][kk];
      float& dst = y[std::size_t(j0 + c) * out + r0 + r];
      dst = acc ? dst + s : s;
    }
}

template <int R>
__attribute__((target("avx2,fma"), always_inline)) inline void rows(const float* w, int in, const float* x, int n,
                                                                   int r0, int out, float* y, bool acc) {
  int j = 0;
  for (; j + 3 <= n; j += 3) block<R, 3>(w, in, x, r0, j, out, y, acc);
  if (n - j == 2) block<R, 2>(w, in, x, r0, j, out, y, acc);
  else if (n - j == 1) block<R, 1>(w, in, x, r0, j, out, y, acc);
}

__attribute__((target("avx2,fma"))) void matmul_avx2(const float* w, int out, int in, const float* x, int n, float* y,
                                                     bool acc) {
  int r = 0;
  if (n == 1)  // one column: more rows in flight to hide the FMA latency
    for (; r + 8 <= out; r += 8) block<8, 1>(w, in, x, r, 0, out, y, acc);
  for (; r + 4 <= out; r += 4) rows<4>(w, in, x, n, r, out, y, acc);
  for (; r < out; ++r) rows<1>(w, in, x, n, r, out, y, acc);
}


template <int R, int C>
__attribute__((target("avx512f"), always_inline)) inline void block512(const float* w, int in, const float* x, int r0,
                                                                      int j0, int out, float* y, bool acc) {
  __m512 a[R][C];
  #pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
    #pragma GCC unroll 8
    for (int c = 0; c < C; ++c) a[r][c] = _mm512_setzero_ps();
  const float* wr[R];
  const float* xc[C];
  #pragma GCC unroll 8
  for (int r = 0; r < R; ++r) wr[r] = w + std::size_t(r0 + r) * in;
  #pragma GCC unroll 8
  for (int c = 0; c < C; ++c) xc[c] = x + std::size_t(j0 + c) * in;
  int k = 0;
  for (; k + 16 <= in; k += 16) {
    __m512 xv[C];
    #pragma GCC unroll 8
    for (int c = 0; c < C; ++c) xv[c] = _mm512_loadu_ps(xc[c] + k);
    #pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const __m512 wv = _mm512_loadu_ps(wr[r] + k);
      #pragma GCC unroll 8
      for (int c = 0; c < C; ++c) a[r][c] = _mm512_fmadd_ps(wv, xv[c], a[r][c]);
    }
  }
  if (k < in) {  // masked tail
    const __mmask16 m = __mmask16((1u << (in - k)) - 1u);
    __m512 xv[C];
    #pragma GCC unroll 8
    for (int c = 0; c < C; ++c) xv[c] = _mm512_maskz_loadu_ps(m, xc[c] + k);
    #pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const __m512 wv = _mm512_maskz_loadu_ps(m, wr[r] + k);
      #pragma GCC unroll 8
      for (int c = 0; c < C; ++c) a[r][c] = _mm512_fmadd_ps(wv, xv[c], a[r][c]);
    }
  }
  #pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
    #pragma GCC unroll 8
    for (int c = 0; c < C; ++c) {
      const float s = _mm512_reduce_add_ps(a[r][c]);
      float& dst = y[std::size_t(j0 + c) * out + r0 + r];
      dst = acc ? dst + s : s;
    }
}

template <int R>
__attribute__((target("avx512f"), always_inline)) inline void rows512(const float* w, int in, const float* x, int n,
                                                                     int r0, int out, float* y, bool acc) {
  int j = 0;
  for (; j + 4 <= n; j += 4) block512<R, 4>(w, in, x, r0, j, out, y, acc);
  switch (n - j) {
    case 3: block512<R, 3>(w, in, x, r0, j, out, y, acc); break;
    case 2: block512<R, 2>(w, in, x, r0, j, out, y, acc); break;
    case 1: block512<R, 1>(w, in, x, r0, j, out, y, acc); break;
    default: break;
  }
}

__attribute__((target("avx512f"))) void matmul_avx512(const float* w, int out, int in, const float* x, int n, float* y,
                                                      bool acc) {
  int r = 0;
  if (n == 1)
    for (; r + 8 <= out; r += 8) block512<8, 1>(w, in, x, r, 0, out, y, acc);
  for (; r + 4 <= out; r += 4) rows512<4>(w, in, x, n, r, out, y, acc);
  for (; r < out; ++r) rows512<1>(w, in, x, n, r, out, y, acc);
}
#endif

}  // namespace

void gemm_rowmajor(const float* w, int out, int in, const float* x, int n, float* y, bool acc) {
#ifdef CUETRACK_HAVE_AVX2_KERNEL
  switch (kernel_isa()) {
    case 2: return matmul_avx512(w, out, in, x, n, y, acc);
    case 1: return matmul_avx2(w, out, in, x, n, y, acc);
    default: break;
  }
#endif
  CMapR W(w, out, in);
  for (int j = 0; j < n; ++j) {
    Eigen::Map<Eigen::VectorXf> yj(y + std::size_t(j) * out, out);
    Eigen::Map<const Eigen::VectorXf> xj(x + std::size_t(j) * in, in);
    if (acc) yj.noalias() += W * xj;
    else yj.noalias() = W * xj;
  }
}

DenseLayer DenseLayer::load(const CtwFile& f, const std::string& prefix, int in, int out) {
  const CtwTensor& w = f.get(prefix + ".weight", {u(out), u(in)});
  const CtwTensor& b = f.get(prefix + ".bias", {w.shape[0]});
  DenseLayer d;
  d.out = int(w.shape[0]);
  d.in = int(w.shape[1]);
  if (d.in == 0 || d.out == 0) throw InputError(f.path() + ": tensor '" + prefix + ".weight': empty shape");
  d.w = w.data;
  d.b = b.data;
  return d;
}

DenseLayer DenseLayer::columns(int c0, int cn, bool with_bias) const {
  DenseLayer d;
  d.in = cn;
  d.out = out;
  d.w.resize(std::size_t(out) * cn);
  for (int r = 0; r < out; ++r)
    for (int c = 0; c < cn; ++c) d.w[std::size_t(r) * cn + c] = w[std::size_t(r) * in + c0 + c];
  d.b = with_bias ? b : std::vector<float>(std::size_t(out), 0.f);
  return d;
}

void DenseLayer::forward(const float* x, int n, float* y, bool relu) const {
  gemm_rowmajor(w.data(), out, in, x, n, y, false);
  MapC Y(y, out, n);
  Y.colwise() += Eigen::Map<const Eigen::VectorXf>(b.data(), out);
  if (relu) Y = Y.cwiseMax(0.f);
}

void DenseLayer::accumulate(const float* x, int n, float* y) const {
  gemm_rowmajor(w.data(), out, in, x, n, y, true);
}

LstmLayer LstmLayer::load(const CtwFile& f, const std::string& prefix, int in, int hidden) {
  const CtwTensor& hh = f.get(prefix + ".weight_hh", {hidden > 0 ? u(4 * hidden) : 0u, u(hidden)});
  const std::uint32_t H = hh.shape[1];
  if (H == 0 || hh.shape[0] != 4 * H)
    throw InputError(f.path() + ": tensor '" + prefix + ".weight_hh': expected shape [4H, H], got " +
                     shape_string(hh.shape));
  const CtwTensor& ih = f.get(prefix + ".weight_ih", {4 * H, u(in)});
  const CtwTensor& b = f.get(prefix + ".bias", {4 * H});
  if (ih.shape[1] == 0) throw InputError(f.path() + ": tensor '" + prefix + ".weight_ih': empty shape");
  LstmLayer l;
  l.in = int(ih.shape[1]);
  l.hidden = int(H);
  l.w_ih = ih.data;
  l.w_hh = hh.data;
  l.b = b.data;
  return l;
}

void LstmLayer::step_projected(int n, float* h, float* c, float* gates, bool first) const {
  const int H = hidden;
  MapC G(gates, 4 * H, n), Hm(h, H, n), Cm(c, H, n);
  if (!first) gemm_rowmajor(w_hh.data(), 4 * H, H, h, n, gates, true);
  // sigmoid(x) = (tanh(x / 2) + 1) / 2: Eigen vectorises tanh for float.
  for (int j = 0; j < n; ++j) {
    auto g = G.col(j).array();
    auto i_g = (g.segment(0, H) * 0.5f).tanh() * 0.5f + 0.5f;
    auto f_g = (g.segment(H, H) * 0.5f).tanh() * 0.5f + 0.5f;
    auto g_g = g.segment(2 * H, H).tanh();
    auto o_g = (g.segment(3 * H, H) * 0.5f).tanh() * 0.5f + 0.5f;
    auto cc = Cm.col(j).array();
    if (first) cc = i_g * g_g;
    else cc = f_g * cc + i_g * g_g;
    Hm.col(j).array() = o_g * cc.tanh();
  }
}

void LstmLayer::project(const float* x, int n, float* gates) const {
  gemm_rowmajor(w_ih.data(), 4 * hidden, in, x, n, gates, false);
  MapC G(gates, 4 * hidden, n);
  G.colwise() += Eigen::Map<const Eigen::VectorXf>(b.data(), 4 * hidden);
}

void LstmLayer::step(const float* x, int n, float* h, float* c, float* gates, bool first) const {
  gemm_rowmajor(w_ih.data(), 4 * hidden, in, x, n, gates, false);
  MapC G(gates, 4 * hidden, n);
  G.colwise() += Eigen::Map<const Eigen::VectorXf>(b.data(), 4 * hidden);
  step_projected(n, h, c, gates, first);
}

}  // namespace cuetrack
