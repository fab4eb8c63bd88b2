// Float32 inference layers for the learned similarity (Eigen in lstm.cc only).
//
// Matrices are PyTorch's: weight (out x in) row-major, as exported to CTW1.
// Batches are column-major panels: n samples of size d are a d x n array
// (sample j at data + j * d). Nothing here allocates: callers pass buffers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace cuetrack {

class CtwFile;

// y (out x n) = W x (accumulate: y += W x); W out x in row-major, x in x n column-major.
// AVX-512 or AVX2+FMA kernels as kernel_isa() says (isa.h), Eigen otherwise; no allocation.
void gemm_rowmajor(const float* w, int out, int in, const float* x, int n, float* y, bool accumulate);

struct DenseLayer {
  int in = 0, out = 0;
  std::vector<float> w;  // out x in, row-major
  std::vector<float> b;  // out (zeros when the layer has no bias)

  // Loads "<prefix>.weight" (out x in) and "<prefix>.bias" (out); in/out = 0 accept any size.
  static DenseLayer load(const CtwFile& f, const std::string& prefix, int in, int out);
  // Columns [c0, c0 + cn) of the weight, with the bias (with_bias) or zeros.
  DenseLayer columns(int c0, int cn, bool with_bias) const;

  // y (out x n) = W x (in x n) + b, then max(0, .) when relu.
  void forward(const float* x, int n, float* y, bool relu) const;
  // y += W x (no bias).
  void accumulate(const float* x, int n, float* y) const;
};

// One-layer LSTM, PyTorch gate order (i, f, g, o); bias = b_ih + b_hh.
//   z = W_ih x + W_hh h + b;  c = sigmoid(f) c + sigmoid(i) tanh(g);  h = sigmoid(o) tanh(c)
struct LstmLayer {
  int in = 0, hidden = 0;
  std::vector<float> w_ih;  // 4H x in
  std::vector<float> w_hh;  // 4H x H
  std::vector<float> b;     // 4H

  // Loads "<prefix>.weight_ih", "<prefix>.weight_hh", "<prefix>.bias"; in/hidden = 0 accept any.
  static LstmLayer load(const CtwFile& f, const std::string& prefix, int in, int hidden);

  // One step for n sequences in place: x (in x n), h and c (H x n), gates: scratch of 4H x n.
  // first = true: h and c are taken as zero (their content is ignored and overwritten).
  void step(const float* x, int n, float* h, float* c, float* gates, bool first) const;
  // gates (4H x n) = W_ih x + b: the input projection of n inputs (several steps at once).
  void project(const float* x, int n, float* gates) const;
  // Same, with the input projection W_ih x + b already in gates (4H x n): adds W_hh h and applies the cell.
  void step_projected(int n, float* h, float* c, float* gates, bool first) const;
};

}  // namespace cuetrack
