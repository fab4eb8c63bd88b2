// Test fixtures for the learned similarity: random CTW1 model files written
// in the layout of training/cues.py (tensors_of_target), and an independent
// double-precision reference of the networks (written from the formulas in
// training/reference.py, sharing no code with pipeline/scoring/).
#pragma once

#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "pipeline/nn/ctw.h"

namespace cuetrack::testing {

// Random inputs: uniform in [lo, hi), and L2-normalised.
inline std::vector<float> rand_vec(std::mt19937& rng, std::size_t n, float lo = -1, float hi = 1) {
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = u(rng);
  return v;
}

inline std::vector<float> unit_vec(std::mt19937& rng, std::size_t n) {
  auto v = rand_vec(rng, n);
  double s = 0;
  for (float x : v) s += double(x) * x;
  for (auto& x : v) x = float(x / std::sqrt(s));
  return v;
}

struct RandomModelSpec {
  std::string cues = "AMI";
  std::string variant = "lstm";  // lstm | fcO | fcall
  int H = 16, k = 12, dA = 10, hist = 6;
  bool mult = true;  // A's fc also takes x_t * x_cand (training/cues.py MULT)
  unsigned seed = 1;
  float scale = 0.4f;
};

inline std::vector<CtwTensor> random_model_tensors(const RandomModelSpec& s) {
  std::mt19937 rng(s.seed);
  std::uniform_real_distribution<float> u(-s.scale, s.scale);
  std::vector<CtwTensor> t;
  auto add = [&](const std::string& name, std::vector<std::uint32_t> shape) {
    CtwTensor x;
    x.name = name;
    x.shape = shape;
    std::size_t n = 1;
    for (auto d : shape) n *= d;
    x.data.resize(n);
    for (auto& v : x.data) v = u(rng);
    t.push_back(std::move(x));
  };
  const std::uint32_t H = std::uint32_t(s.H), k = std::uint32_t(s.k);
  const bool sub_lstm = s.variant != "fcall";
  for (char c : s.cues) {
    const std::uint32_t d = c == 'A' ? std::uint32_t(s.dA) : c == 'M' ? 2u : 49u;
    const std::string p(1, c);
    if (sub_lstm) {
      add(p + ".lstm.weight_ih", {4 * H, d});
      add(p + ".lstm.weight_hh", {4 * H, H});
      add(p + ".lstm.bias", {4 * H});
    } else {
      add(p + ".hist.weight", {H, std::uint32_t(s.hist) * d});
      add(p + ".hist.bias", {H});
    }
    add(p + ".cand.weight", {H, d});
    add(p + ".cand.bias", {H});
    add(p + ".fc.weight", {k, 2 * H + (c == 'A' && s.mult ? d : 0u)});
    add(p + ".fc.bias", {k});
    add(p + ".cls.weight", {2, k});
    add(p + ".cls.bias", {2});
  }
  const std::uint32_t zin = std::uint32_t(s.cues.size()) * k;
  if (s.variant == "lstm") {
    add("O.lstm.weight_ih", {4 * H, zin});
    add("O.lstm.weight_hh", {4 * H, H});
    add("O.lstm.bias", {4 * H});
  } else {
    add("O.fc_in.weight", {H, zin});
    add("O.fc_in.bias", {H});
  }
  add("O.fc.weight", {k, H});
  add("O.fc.bias", {k});
  add("O.cls.weight", {2, k});
  add("O.cls.bias", {2});
  return t;
}

inline std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("cuetrack-learned-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

inline std::string write_random_model(const RandomModelSpec& s, const std::string& name) {
  const std::string p = temp_path(name);
  CtwFile::save(p, random_model_tensors(s));
  return p;
}

// ---- Independent double reference (training/reference.py) ----
using Vec = std::vector<double>;
using Weights = std::map<std::string, const CtwTensor*>;

inline Weights index(const std::vector<CtwTensor>& t) {
  Weights w;
  for (const auto& x : t) w[x.name] = &x;
  return w;
}

inline Vec matvec(const CtwTensor& W, const Vec& x) {
  const std::size_t r = W.shape[0], c = W.shape[1];
  Vec y(r, 0.0);
  for (std::size_t i = 0; i < r; ++i)
    for (std::size_t j = 0; j < c; ++j) y[i] += double(W.data[i * c + j]) * x[j];
  return y;
}
inline Vec addv(Vec a, const CtwTensor& b) {
  for (std::size_t i = 0; i < a.size(); ++i) a[i] += b.data[i];
  return a;
}
inline Vec relu(Vec a) {
  for (auto& v : a) v = std::max(0.0, v);
  return a;
}
inline double sig(double x) { return 1.0 / (1.0 + std::exp(-x)); }

inline std::vector<Vec> ref_lstm(const Weights& w, const std::string& p, const std::vector<Vec>& xs) {
  const std::size_t H = w.at(p + ".weight_hh")->shape[1];
  Vec h(H, 0.0), c(H, 0.0);
  std::vector<Vec> out;
  for (const auto& x : xs) {
    Vec z = addv(matvec(*w.at(p + ".weight_ih"), x), *w.at(p + ".bias"));
    const Vec zh = matvec(*w.at(p + ".weight_hh"), h);
    for (std::size_t i = 0; i < z.size(); ++i) z[i] += zh[i];
    for (std::size_t i = 0; i < H; ++i) {
      c[i] = sig(z[H + i]) * c[i] + sig(z[i]) * std::tanh(z[2 * H + i]);
      h[i] = sig(z[3 * H + i]) * std::tanh(c[i]);
    }
    out.push_back(h);
  }
  return out;
}

inline std::vector<Vec> ref_cue_phi(const Weights& w, const std::string& p, std::vector<Vec> xs, Vec cand,
                                    int hist_steps = 6) {
  if (p == "A") {  // A_SCALE = sqrt(D)
    const double sc = std::sqrt(double(cand.size()));
    for (auto& x : xs)
      for (auto& v : x) v *= sc;
    for (auto& v : cand) v *= sc;
  }
  const bool mult = w.at(p + ".fc.weight")->shape[1] == 2 * w.at(p + ".cand.weight")->shape[0] + cand.size();
  std::vector<Vec> h;
  if (w.count(p + ".lstm.weight_ih")) {
    h = ref_lstm(w, p + ".lstm", xs);
  } else {
    const std::size_t D = cand.size();
    Vec flat(std::size_t(hist_steps) * D, 0.0);
    for (std::size_t j = 0; j < std::size_t(hist_steps) && j < xs.size(); ++j)
      for (std::size_t d = 0; d < D; ++d) flat[j * D + d] = xs[xs.size() - 1 - j][d];
    h.push_back(relu(addv(matvec(*w.at(p + ".hist.weight"), flat), *w.at(p + ".hist.bias"))));
  }
  const Vec g = relu(addv(matvec(*w.at(p + ".cand.weight"), cand), *w.at(p + ".cand.bias")));
  std::vector<Vec> out;
  for (std::size_t t = 0; t < h.size(); ++t) {
    Vec cat = h[t];
    cat.insert(cat.end(), g.begin(), g.end());
    if (mult) {
      const Vec& xt = h.size() == xs.size() ? xs[t] : xs.back();
      for (std::size_t d = 0; d < cand.size(); ++d) cat.push_back(xt[d] * cand[d]);
    }
    out.push_back(relu(addv(matvec(*w.at(p + ".fc.weight"), cat), *w.at(p + ".fc.bias"))));
  }
  return out;
}

inline double ref_softmax1(const Vec& l) { return 1.0 / (1.0 + std::exp(l[0] - l[1])); }

struct RefPair {
  std::map<char, std::vector<Vec>> xs;  // per cue: history steps
  std::map<char, Vec> cand;
};

inline double ref_target_prob(const Weights& w, const std::string& cues, const RefPair& in, Vec* phi_out = nullptr) {
  std::vector<std::vector<Vec>> phis;
  for (char c : cues) phis.push_back(ref_cue_phi(w, std::string(1, c), in.xs.at(c), in.cand.at(c)));
  std::vector<Vec> z(phis[0].size());
  for (std::size_t t = 0; t < z.size(); ++t)
    for (const auto& p : phis) z[t].insert(z[t].end(), p[t].begin(), p[t].end());
  Vec q;
  if (w.count("O.lstm.weight_ih")) q = ref_lstm(w, "O.lstm", z).back();
  else q = relu(addv(matvec(*w.at("O.fc_in.weight"), z.back()), *w.at("O.fc_in.bias")));
  const Vec phi = relu(addv(matvec(*w.at("O.fc.weight"), q), *w.at("O.fc.bias")));
  if (phi_out) *phi_out = phi;
  return ref_softmax1(addv(matvec(*w.at("O.cls.weight"), phi), *w.at("O.cls.bias")));
}

}  // namespace cuetrack::testing
