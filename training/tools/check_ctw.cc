// Standalone C++/Eigen check of a CTW1 model file against its golden file: a worked
// example of the forward pass documented in docs/training.md (the tracker has its own).
// Build: g++ -O2 -std=c++17 -I/usr/include/eigen3 check_ctw.cc -o check_ctw
// Usage: check_ctw models/target_AMI.ctw models/golden/target_AMI.ctw   (exit 0 = max diff < 1e-4)
#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

using Vec = Eigen::VectorXf;
using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
struct Tensor { std::vector<uint32_t> shape; std::vector<float> data; };
using Tensors = std::map<std::string, Tensor>;

static Tensors load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open " + path);
  char magic[4]; f.read(magic, 4);
  if (std::string(magic, 4) != "CTW1") throw std::runtime_error("bad magic in " + path);
  uint32_t ver, count; f.read((char*)&ver, 4); f.read((char*)&count, 4);
  Tensors t;
  for (uint32_t i = 0; i < count; ++i) {
    uint32_t n; f.read((char*)&n, 4);
    std::string name(n, '\0'); f.read(name.data(), n);
    uint32_t nd; f.read((char*)&nd, 4);
    Tensor x; x.shape.resize(nd); size_t total = 1;
    for (auto& d : x.shape) { f.read((char*)&d, 4); total *= d; }
    x.data.resize(total); f.read((char*)x.data.data(), 4 * total);
    t[name] = std::move(x);
  }
  return t;
}
static bool has(const Tensors& t, const std::string& n) { return t.count(n) > 0; }
static Mat M(const Tensors& t, const std::string& n) {
  const Tensor& x = t.at(n);
  Mat m(x.shape[0], x.shape.size() > 1 ? x.shape[1] : 1);
  std::copy(x.data.begin(), x.data.end(), m.data());
  return m;
}
static Vec V(const Tensors& t, const std::string& n) {
  const Tensor& x = t.at(n);
  return Eigen::Map<const Vec>(x.data.data(), x.data.size());
}
static Vec relu(const Vec& v) { return v.cwiseMax(0.f); }
static Vec sigm(const Vec& v) { return (1.f / (1.f + (-v.array()).exp())).matrix(); }

// LSTM over rows of X (L x D): returns L x H, gate order i, f, g, o; bias = b_ih + b_hh.
static Mat lstm(const Mat& W, const Mat& U, const Vec& b, const Mat& X) {
  int H = U.cols();
  Vec h = Vec::Zero(H), c = Vec::Zero(H);
  Mat out(X.rows(), H);
  for (int t = 0; t < X.rows(); ++t) {
    Vec z = W * X.row(t).transpose() + U * h + b;
    Vec i = sigm(z.segment(0, H)), f = sigm(z.segment(H, H)), o = sigm(z.segment(3 * H, H));
    Vec g = z.segment(2 * H, H).array().tanh().matrix();
    c = f.cwiseProduct(c) + i.cwiseProduct(g);
    h = o.cwiseProduct(c.array().tanh().matrix());
    out.row(t) = h.transpose();
  }
  return out;
}

// Per-step phi of cue p for history X (L x D) and candidate x (D).
static Mat cue_phi(const Tensors& w, const std::string& p, const Mat& X, const Vec& x) {
  const int hist = 6;
  Mat Hs;
  bool fc = !has(w, p + ".lstm.weight_ih");
  if (!fc) {
    Hs = lstm(M(w, p + ".lstm.weight_ih"), M(w, p + ".lstm.weight_hh"), V(w, p + ".lstm.bias"), X);
  } else {  // most recent step first, zero padded
    int D = X.cols();
    Vec flat = Vec::Zero(hist * D);
    for (int j = 0; j < hist && j < X.rows(); ++j) flat.segment(j * D, D) = X.row(X.rows() - 1 - j).transpose();
    Hs = relu(M(w, p + ".hist.weight") * flat + V(w, p + ".hist.bias")).transpose();
  }
  Vec g = relu(M(w, p + ".cand.weight") * x + V(w, p + ".cand.bias"));
  Mat Wf = M(w, p + ".fc.weight");
  bool mult = Wf.cols() == 2 * g.size() + X.cols();
  Mat out(Hs.rows(), Wf.rows());
  for (int t = 0; t < Hs.rows(); ++t) {
    Vec z(Wf.cols());
    z << Hs.row(t).transpose(), g, (mult ? Vec(X.row(fc ? X.rows() - 1 : t).transpose().cwiseProduct(x)) : Vec());
    out.row(t) = relu(Wf * z + V(w, p + ".fc.bias")).transpose();
  }
  return out;
}

int main(int argc, char** argv) {
  if (argc < 3) { std::fprintf(stderr, "usage: %s model.ctw golden.ctw\n", argv[0]); return 2; }
  Tensors w = load(argv[1]), g = load(argv[2]);
  const float a_scale = std::sqrt(128.f);
  std::string cues;
  for (char c : std::string("AMI")) if (has(w, std::string(1, c) + ".fc.weight")) cues += c;
  bool target = has(w, "O.fc.weight");
  double worst = 0;
  for (int j = 0; has(g, "case" + std::to_string(j) + ".L"); ++j) {
    std::string p = "case" + std::to_string(j) + ".";
    auto in = [&](const std::string& n) { return M(g, p + n); };
    std::map<char, Mat> phis;
    for (char c : cues) {
      Mat X; Vec x;
      if (c == 'A') { X = in("app") * a_scale; x = V(g, p + "capp") * a_scale; }
      if (c == 'M') { X = in("vel"); x = V(g, p + "cvel"); }
      if (c == 'I') { X = in("grid"); x = V(g, p + "cgrid"); }
      phis[c] = cue_phi(w, std::string(1, c), X, x);
      worst = std::max(worst, (double)(phis[c] - in(std::string(1, c) + ".phi")).cwiseAbs().maxCoeff());
    }
    Vec logits;
    if (target) {
      int L = phis[cues[0]].rows(), k = phis[cues[0]].cols();
      Mat Z(L, k * cues.size());
      for (size_t i = 0; i < cues.size(); ++i) Z.block(0, i * k, L, k) = phis[cues[i]];
      Vec q = has(w, "O.lstm.weight_ih")
                  ? Vec(lstm(M(w, "O.lstm.weight_ih"), M(w, "O.lstm.weight_hh"), V(w, "O.lstm.bias"), Z).row(L - 1).transpose())
                  : relu(M(w, "O.fc_in.weight") * Z.row(L - 1).transpose() + V(w, "O.fc_in.bias"));
      Vec phi = relu(M(w, "O.fc.weight") * q + V(w, "O.fc.bias"));
      worst = std::max(worst, (double)(phi - V(g, p + "O.phi")).cwiseAbs().maxCoeff());
      logits = M(w, "O.cls.weight") * phi + V(w, "O.cls.bias");
    } else {
      std::string c(1, cues[0]);
      logits = M(w, c + ".cls.weight") * phis[cues[0]].row(phis[cues[0]].rows() - 1).transpose() + V(w, c + ".cls.bias");
    }
    float prob = 1.f / (1.f + std::exp(logits[0] - logits[1]));
    worst = std::max(worst, (double)std::fabs(prob - V(g, p + "prob")[0]));
    std::printf("case %d: p_match %.6f (golden %.6f)\n", j, prob, V(g, p + "prob")[0]);
  }
  std::printf("cues %s, max abs diff %.3g\n", cues.c_str(), worst);
  return worst < 1e-4 ? 0 : 1;
}
