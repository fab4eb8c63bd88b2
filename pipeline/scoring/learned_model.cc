#include "pipeline/scoring/learned_model.h"

#include <cmath>

#include "core/error.h"
#include "pipeline/nn/ctw.h"

namespace cuetrack {

float match_probability(float l0, float l1) { return float(1.0 / (1.0 + std::exp(double(l0) - double(l1)))); }

float velocity_transform(double v) { return float((v > 0 ? 1.0 : v < 0 ? -1.0 : 0.0) * std::log1p(std::fabs(v))); }

CueNetwork CueNetwork::load(const CtwFile& f, int cue, int din) {
  const std::string p(1, kCueNames[cue]);
  CueNetwork n;
  n.cue = cue;
  n.lstm = f.has(p + ".lstm.weight_ih");
  n.cand = DenseLayer::load(f, p + ".cand", din, 0);
  n.din = n.cand.in;
  n.H = n.cand.out;
  if (n.lstm) {
    n.rnn = LstmLayer::load(f, p + ".lstm", n.din, n.H);
  } else {
    if (!f.has(p + ".hist.weight"))
      throw InputError(f.path() + ": tensor '" + p + ".lstm.weight_ih' (or '" + p + ".hist.weight') is missing");
    n.hist = DenseLayer::load(f, p + ".hist", 0, n.H);
    if (n.hist.in % n.din != 0)
      throw InputError(f.path() + ": tensor '" + p + ".hist.weight': input size " + std::to_string(n.hist.in) +
                       " is not a multiple of the cue's input size " + std::to_string(n.din));
    n.hist_steps = n.hist.in / n.din;
  }
  const DenseLayer fc = DenseLayer::load(f, p + ".fc", 0, 0);
  if (fc.in != 2 * n.H && !(cue == kCueA && fc.in == 2 * n.H + n.din))
    throw InputError(f.path() + ": tensor '" + p + ".fc.weight': expected " + std::to_string(2 * n.H) +
                     (cue == kCueA ? " or " + std::to_string(2 * n.H + n.din) : std::string()) + " columns, got " +
                     std::to_string(fc.in));
  n.k = fc.out;
  n.fc_h = fc.columns(0, n.H, true);
  n.fc_g = fc.columns(n.H, n.H, false);
  n.mult = fc.in == 2 * n.H + n.din;
  if (n.mult) n.fc_x = fc.columns(2 * n.H, n.din, false);
  if (cue == kCueA) n.in_scale = float(std::sqrt(double(n.din)));
  n.cls = DenseLayer::load(f, p + ".cls", n.k, 2);
  return n;
}

void CueNetwork::phi(const float* xs_raw, int L, const float* c_raw, std::vector<float>& out) const {
  std::vector<float> xsv(xs_raw, xs_raw + std::size_t(L) * din), cv(c_raw, c_raw + din);
  for (auto& v : xsv) v *= in_scale;
  for (auto& v : cv) v *= in_scale;
  const float* xs = xsv.data();
  const float* c = cv.data();
  std::vector<float> h;  // steps x H
  int steps = 0;
  if (lstm) {
    steps = L;
    h.resize(std::size_t(L) * H);
    std::vector<float> hs(std::size_t(H), 0.f), cs(std::size_t(H), 0.f), gates(std::size_t(4 * H), 0.f);
    for (int t = 0; t < L; ++t) {
      rnn.step(xs + std::size_t(t) * din, 1, hs.data(), cs.data(), gates.data(), t == 0);
      std::copy(hs.begin(), hs.end(), h.begin() + std::ptrdiff_t(t) * H);
    }
  } else {
    steps = 1;
    std::vector<float> flat(std::size_t(hist.in), 0.f);
    for (int j = 0; j < hist_steps && j < L; ++j)
      std::copy(xs + std::size_t(L - 1 - j) * din, xs + std::size_t(L - j) * din, flat.begin() + std::ptrdiff_t(j) * din);
    h.resize(std::size_t(H));
    hist.forward(flat.data(), 1, h.data(), true);
  }
  std::vector<float> g(std::size_t(H), 0.f), gk(std::size_t(k), 0.f);
  cand.forward(c, 1, g.data(), true);
  fc_g.forward(g.data(), 1, gk.data(), false);
  out.resize(std::size_t(steps) * k);
  std::vector<float> u(std::size_t(din), 0.f);
  for (int t = 0; t < steps; ++t) {
    float* o = out.data() + std::size_t(t) * k;
    fc_h.forward(h.data() + std::size_t(t) * H, 1, o, false);
    if (mult) {  // x_t * c, the FC variant uses its single (most recent) step
      const float* xt = xs + std::size_t(lstm ? t : L - 1) * din;
      for (int d = 0; d < din; ++d) u[std::size_t(d)] = xt[d] * c[d];
      fc_x.accumulate(u.data(), 1, o);
    }
    for (int i = 0; i < k; ++i) o[i] = std::max(0.f, o[i] + gk[std::size_t(i)]);
  }
}

float CueNetwork::prob(const float* phi) const {
  float l[2];
  cls.forward(phi, 1, l, false);
  return match_probability(l[0], l[1]);
}

LearnedModel LearnedModel::load(const std::string& path) {
  const CtwFile f = CtwFile::load(path);
  LearnedModel m;
  m.path_ = path;
  for (int c = 0; c < 3; ++c) {
    const std::string p(1, kCueNames[c]);
    if (!f.has(p + ".fc.weight")) continue;
    const int din = c == kCueM ? kMotionDim : c == kCueI ? kGridDim : 0;
    m.slot_[c] = int(m.nets_.size());
    m.nets_.push_back(CueNetwork::load(f, c, din));
    m.cues_ += kCueNames[c];
  }
  if (m.nets_.empty())
    throw InputError(path + ": no cue network found (tensors 'A.fc.weight', 'M.fc.weight' or 'I.fc.weight')");
  const CueNetwork& first = m.nets_.front();
  m.H_ = first.H;
  m.k_ = first.k;
  for (const auto& n : m.nets_) {
    const std::string p(1, kCueNames[n.cue]);
    if (n.H != m.H_ || n.k != m.k_)
      throw InputError(path + ": tensor '" + p + ".fc.weight': sizes H=" + std::to_string(n.H) + ", k=" +
                       std::to_string(n.k) + " differ from the other cues' H=" + std::to_string(m.H_) +
                       ", k=" + std::to_string(m.k_));
    if (n.lstm != first.lstm) throw InputError(path + ": tensor '" + p + ".*': cue networks mix LSTM and FC variants");
  }
  const int zin = int(m.nets_.size()) * m.k_;
  m.target_lstm_ = f.has("O.lstm.weight_ih");
  if (m.target_lstm_) m.o_rnn_ = LstmLayer::load(f, "O.lstm", zin, 0);
  else m.o_fc_in_ = DenseLayer::load(f, "O.fc_in", zin, 0);
  const int Ho = m.target_lstm_ ? m.o_rnn_.hidden : m.o_fc_in_.out;
  m.o_fc_ = DenseLayer::load(f, "O.fc", Ho, 0);
  m.o_cls_ = DenseLayer::load(f, "O.cls", m.o_fc_.out, 2);
  if (!first.lstm && m.target_lstm_)
    throw InputError(path + ": tensor 'O.lstm.weight_ih': an LSTM target over FC cue networks is not a trained variant");
  return m;
}

std::string LearnedModel::variant() const {
  if (!subnet_lstm()) return "fcall";
  return target_lstm_ ? "lstm" : "fcO";
}

PairOutputs LearnedModel::forward(const PairInputs& in) const {
  PairOutputs out;
  if (in.L < 1) throw InputError("learned model: a pair needs at least one history step");
  int steps = 0;
  for (const auto& n : nets_) {
    const std::vector<float>& xs = n.cue == kCueA ? in.app : n.cue == kCueM ? in.vel : in.grid;
    const std::vector<float>& c = n.cue == kCueA ? in.capp : n.cue == kCueM ? in.cvel : in.cgrid;
    if (xs.size() != std::size_t(in.L) * n.din || c.size() != std::size_t(n.din))
      throw InputError(path_ + ": cue " + std::string(1, kCueNames[n.cue]) + " expects inputs of size " +
                       std::to_string(n.din) + " per step");
    n.phi(xs.data(), in.L, c.data(), out.cue_phi[std::size_t(n.cue)]);
    steps = int(out.cue_phi[std::size_t(n.cue)].size()) / k_;
  }
  const int zin = int(nets_.size()) * k_;
  std::vector<float> z(std::size_t(steps) * zin);
  for (int t = 0; t < steps; ++t)
    for (std::size_t s = 0; s < nets_.size(); ++s) {
      const auto& p = out.cue_phi[std::size_t(nets_[s].cue)];
      std::copy(p.begin() + std::ptrdiff_t(t) * k_, p.begin() + std::ptrdiff_t(t + 1) * k_,
                z.begin() + std::ptrdiff_t(t) * zin + std::ptrdiff_t(s) * k_);
    }
  std::vector<float> q;
  if (target_lstm_) {
    const int H = o_rnn_.hidden;
    q.resize(std::size_t(H));
    std::vector<float> c(std::size_t(H), 0.f), gates(std::size_t(4 * H), 0.f);
    for (int t = 0; t < steps; ++t) o_rnn_.step(z.data() + std::size_t(t) * zin, 1, q.data(), c.data(), gates.data(), t == 0);
  } else {
    q.resize(std::size_t(o_fc_in_.out));
    o_fc_in_.forward(z.data() + std::size_t(steps - 1) * zin, 1, q.data(), true);
  }
  out.phi.resize(std::size_t(o_fc_.out));
  o_fc_.forward(q.data(), 1, out.phi.data(), true);
  float l[2];
  o_cls_.forward(out.phi.data(), 1, l, false);
  out.prob = match_probability(l[0], l[1]);
  return out;
}

}  // namespace cuetrack
