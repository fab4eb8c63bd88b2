// The paper's learned similarity networks (section 3), as trained by
// training/cues.py and exported to CTW1 files (docs/training.md):
//
//   cue X in {A, M, I}, input size D (A: the CNN embedding, M: 2, I: 49):
//     A's inputs (history and candidate) are the L2-normalised embeddings times sqrt(D)
//     h_1..h_L = LSTM(x_1..x_L)                 (or, variant "fc": one step
//                                                h = relu(W_hist [x_L; x_L-1; ...; 0]))
//     g        = relu(W_cand x_cand + b_cand)
//     phi_X(t) = relu(W_fc [h_t; g] + b_fc)      (k), every step t
//                A (W_fc is k x (2H + D)): relu(W_fc [h_t; g; x_t * x_cand] + b_fc),
//                x_t * x_cand elementwise (variant "fc": x_L * x_cand)
//     p_X      = softmax(W_cls phi_X(L) + b_cls)[1]   (pretraining head)
//   target O over the model's cues C:
//     q = LSTM([phi_A(t); phi_M(t); phi_I(t)], t = 1..L)_L   (or relu(W_in [..](L) + b_in))
//     phi(t, d) = relu(W_fc q + b_fc) (k);  p(match) = softmax(W_cls phi + b_cls)[1]
//
// LearnedModel::forward() is the straightforward, one-pair implementation:
// the reference that the parity tests hold against PyTorch's golden outputs
// and against LearnedSimilarity's batched, cached path.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pipeline/nn/lstm.h"

namespace cuetrack {

class CtwFile;

inline constexpr int kCueA = 0, kCueM = 1, kCueI = 2;
inline constexpr char kCueNames[3] = {'A', 'M', 'I'};
inline constexpr int kMotionDim = 2;
inline constexpr int kGridSide = 7;            // 7x7 sub-grid of a 15x15 image grid (section 4.1)
inline constexpr int kGridFull = 15;
inline constexpr int kGridDim = kGridSide * kGridSide;

struct CueNetwork {
  int cue = kCueA;
  int din = 0, H = 0, k = 0;
  bool lstm = true;     // false: the "FC for all RNNs" variant (hist over hist_steps zero-padded steps)
  LstmLayer rnn;
  DenseLayer hist;
  int hist_steps = 0;
  DenseLayer cand;      // D -> H
  DenseLayer fc_h, fc_g;  // the [h_t; g] parts of fc: fc_h carries the bias
  bool mult = false;      // fc also takes x_t * x_cand (A: fc is k x (2H + D))
  DenseLayer fc_x;        // that third part (k x D, no bias)
  float in_scale = 1.f;   // inputs are multiplied by this (A: sqrt(D), training/cues.py A_SCALE)
  DenseLayer cls;       // k -> 2

  // Loads the tensors "<X>.*" of `f` (X = kCueNames[cue]); din = 0 accepts any input size.
  static CueNetwork load(const CtwFile& f, int cue, int din);

  // Reference: xs (L x din, step after step), cand (din) -> phi (steps x k, steps = L or 1 for "fc").
  // xs and cand are the raw inputs (A: unit embeddings); in_scale is applied here.
  void phi(const float* xs, int L, const float* cand, std::vector<float>& out) const;
  // softmax(cls(phi))[1].
  float prob(const float* phi) const;
};

// The inputs of one (target, detection) pair, L history steps (oldest first).
struct PairInputs {
  int L = 0;
  std::vector<float> app, vel, grid;   // L x D_A, L x 2, L x 49
  std::vector<float> capp, cvel, cgrid;  // the candidate's
};

struct PairOutputs {
  std::array<std::vector<float>, 3> cue_phi;  // per cue present: steps x k
  std::vector<float> phi;                     // k
  float prob = 0;
};

class LearnedModel {
 public:
  // A target model file (target_<cues>[_fcO|_fcall].ctw): the cues are the
  // prefixes A/M/I present; O is an LSTM or an FC. Throws InputError naming
  // the file and the tensor on any missing tensor or inconsistent shape.
  static LearnedModel load(const std::string& path);

  const std::string& path() const { return path_; }
  const std::string& cues() const { return cues_; }  // e.g. "AMI", "MI"
  bool has(int cue) const { return slot_[cue] >= 0; }
  const CueNetwork& cue(int c) const { return nets_[std::size_t(slot_[c])]; }
  const std::vector<CueNetwork>& nets() const { return nets_; }
  bool target_lstm() const { return target_lstm_; }
  bool subnet_lstm() const { return nets_.front().lstm; }
  int H() const { return H_; }
  int k() const { return k_; }
  int appearance_dim() const { return has(kCueA) ? cue(kCueA).din : 0; }
  // "lstm" (the paper's model), "fcO" (Table 2 Exp 1: O is an FC) or "fcall" (Exp 2: every RNN an FC).
  std::string variant() const;

  const LstmLayer& o_rnn() const { return o_rnn_; }
  const DenseLayer& o_fc_in() const { return o_fc_in_; }
  const DenseLayer& o_fc() const { return o_fc_; }
  const DenseLayer& o_cls() const { return o_cls_; }

  // Reference forward pass for one pair (allocates; tests and tools only).
  PairOutputs forward(const PairInputs& in) const;

 private:
  std::string path_, cues_;
  std::vector<CueNetwork> nets_;
  std::array<int, 3> slot_{-1, -1, -1};
  bool target_lstm_ = true;
  int H_ = 0, k_ = 0;
  LstmLayer o_rnn_;
  DenseLayer o_fc_in_, o_fc_, o_cls_;
};

// softmax(l)[1] of two logits.
float match_probability(float l0, float l1);
// The velocity transform of training/samples.py: sign(v) * log(1 + |v|).
float velocity_transform(double v);

}  // namespace cuetrack
