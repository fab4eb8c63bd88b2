#include "pipeline/scoring/learned_similarity.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <tuple>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "core/error.h"
#include "core/tsan.h"

namespace cuetrack {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Grows `v` to at least n elements; allocates only when it has to grow.
template <class T>
T* room(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

// Occupancy grid of training/samples.py: cells of W/15 x H/15 around (x, y),
// a 7x7 sub-grid; cell (m, n) = floor(d/cell + 3.5); index n * 7 + m.
void occupancy(double x, double y, const std::vector<Detection>& dets, std::size_t skip, double W, double H, float* g) {
  std::fill(g, g + kGridDim, 0.f);
  const double cw = W / kGridFull, ch = H / kGridFull;
  for (std::size_t j = 0; j < dets.size(); ++j) {
    if (j == skip) continue;
    const double m = std::floor((dets[j].box.cx() - x) / cw + 3.5);
    const double n = std::floor((dets[j].box.cy() - y) / ch + 3.5);
    if (m >= 0 && m < kGridSide && n >= 0 && n < kGridSide) g[int(n) * kGridSide + int(m)] = 1.f;
  }
}

struct Obs {
  int frame = 0;
  double cx = 0, cy = 0, h = 0;
  bool has_app = false;
  std::vector<float> app;
  float grid[kGridDim] = {};
};

struct Cache {
  bool valid = false;
  int steps = 0;                   // history steps of O (L, or 1 for the FC variant)
  std::array<std::vector<float>, 3> P;  // per cue: steps x k, fc_h(h_t) + b_fc
};

struct Slot {
  int id = -1;
  std::vector<Obs> obs;  // oldest first, capacity window + 1 (one before the window, for velocities)
  int n = 0;
  Cache cache[2];
  int L(int window) const { return std::min(n, window); }
  bool app_ok(int window) const {
    for (int a = n - L(window); a < n; ++a)
      if (!obs[std::size_t(a)].has_app) return false;
    return true;
  }
};

struct Workspace {
  std::vector<float> xs, gates, hbuf, h, c, z, q, qc, phi, logits, g, gm, cvel, flat, gx, u, pall;
};

}  // namespace

struct LearnedSimilarity::Impl {
  LearnedParams p;
  std::vector<LearnedModel> models;  // [0] main, [1] without appearance (optional)
  HandcraftedSimilarity gate;

  int frame = 0;
  double W = 0, H = 0;
  const std::vector<Detection>* frame_dets = nullptr;
  long frame_serial = 0;

  std::vector<Slot> slots;
  std::vector<int> free_slots;
  std::vector<std::pair<int, int>> by_id;  // (id, slot), sorted by id (ids only grow)

  // Per-detection work of the current frame (reused by every score() of the frame).
  long det_serial = -1;
  const Detection* det_data = nullptr;
  std::size_t det_count = 0;
  std::vector<float> det_grid;     // ndet x 49
  std::vector<char> det_app;       // has a usable feature
  std::vector<float> det_x, det_g;  // packed inputs, candidate branch
  std::vector<float> det_ax;        // A's scaled candidate inputs, ndet x D
  std::array<std::array<std::vector<float>, 3>, 2> G;  // [model][cue]: ndet x k (A and I)

  std::vector<int> slot_of;  // per target of the current score()
  std::vector<float> probs;
  tbb::enumerable_thread_specific<Workspace> ws;

  Impl(const LearnedParams& prm, const HandcraftedParams& gates) : p(prm), gate(make_gate(prm, gates)) {
    if (p.fps == 0) p.fps = kDefaultLearnedFps;  // neither the options nor the source gave one
  }

  static HandcraftedParams make_gate(const LearnedParams& prm, HandcraftedParams g) {
    g.gate_min_iou = prm.gate_min_iou;
    g.gate_max_center_dist = prm.gate_max_center_dist;
    g.gate_min_appearance = 0;  // the networks judge appearance
    g.appearance_weight = 0;
    return g;
  }

  int find(int id) const {
    auto it = std::lower_bound(by_id.begin(), by_id.end(), std::make_pair(id, -1));
    return it != by_id.end() && it->first == id ? it->second : -1;
  }

  // A slot for a new target `id` (a freed one if any), indexed in by_id.
  Slot& add_slot(int id) {
    int slot;
    if (!free_slots.empty()) {
      slot = free_slots.back();
      free_slots.pop_back();
    } else {
      slot = int(slots.size());
      slots.emplace_back();
    }
    by_id.insert(std::lower_bound(by_id.begin(), by_id.end(), std::make_pair(id, -1)), {id, slot});
    Slot& sl = slots[std::size_t(slot)];
    sl.id = id;
    return sl;
  }

  void push(Slot& s, const Detection& det) {
    const int cap = p.window + 1;
    if (int(s.obs.size()) < cap) s.obs.resize(std::size_t(cap));
    if (s.n == cap) {
      std::rotate(s.obs.begin(), s.obs.begin() + 1, s.obs.end());
      --s.n;
    }
    Obs& o = s.obs[std::size_t(s.n++)];
    o.frame = frame;
    o.cx = det.box.cx();
    o.cy = det.box.cy();
    o.h = det.box.h;
    o.has_app = !det.feature.empty();
    o.app.assign(det.feature.begin(), det.feature.end());
    std::size_t skip = std::numeric_limits<std::size_t>::max();
    const std::vector<Detection> none;
    const std::vector<Detection>& all = frame_dets ? *frame_dets : none;
    if (!all.empty() && &det >= all.data() && &det < all.data() + all.size()) skip = std::size_t(&det - all.data());
    else
      for (std::size_t j = 0; j < all.size(); ++j)
        if (all[j].box == det.box) { skip = j; break; }
    if (W > 0 && H > 0) occupancy(o.cx, o.cy, all, skip, W, H, o.grid);
    else std::fill(o.grid, o.grid + kGridDim, 0.f);
    s.cache[0].valid = s.cache[1].valid = false;
  }

  // The history inputs of cue `cue` (L x din) into xs (A: times `scale`).
  void history_inputs(const Slot& s, int cue, int din, float* xs, float scale = 1.f) const {
    const int L = s.L(p.window), a0 = s.n - L;
    const double href = std::max(1e-6, s.obs[std::size_t(s.n - 1)].h);
    for (int t = 0; t < L; ++t) {
      const Obs& o = s.obs[std::size_t(a0 + t)];
      float* x = xs + std::size_t(t) * din;
      if (cue == kCueA) {
        for (int d = 0; d < din; ++d) x[d] = o.app[std::size_t(d)] * scale;
      } else if (cue == kCueM) {
        if (a0 + t == 0) {
          x[0] = x[1] = 0.f;
        } else {
          const Obs& q = s.obs[std::size_t(a0 + t - 1)];
          const double dt = std::max(1, o.frame - q.frame) / p.fps;
          x[0] = velocity_transform((o.cx - q.cx) / (href * dt));
          x[1] = velocity_transform((o.cy - q.cy) / (href * dt));
        }
      } else {
        std::copy(o.grid, o.grid + kGridDim, x);
      }
    }
  }

  void candidate_velocity(const Slot& s, const Detection& d, float* v) const {
    const Obs& last = s.obs[std::size_t(s.n - 1)];
    const double href = std::max(1e-6, last.h);
    const double dt = std::max(1, frame - last.frame) / p.fps;
    v[0] = velocity_transform((d.box.cx() - last.cx) / (href * dt));
    v[1] = velocity_transform((d.box.cy() - last.cy) / (href * dt));
  }

  // Per-target history features of model m: each cue's h_t, then fc_h(h_t) + b.
  void compute_cache(Slot& s, int m, Workspace& w) {
    const LearnedModel& md = models[std::size_t(m)];
    Cache& c = s.cache[m];
    const int L = s.L(p.window), k = md.k();
    for (const CueNetwork& net : md.nets()) {
      const int H = net.H;
      float* xs = room(w.xs, std::size_t(L) * net.din);
      history_inputs(s, net.cue, net.din, xs, net.in_scale);
      std::vector<float>& P = c.P[std::size_t(net.cue)];
      if (net.lstm) {
        float* gates = room(w.gates, std::size_t(4 * H) * L);
        float* hb = room(w.hbuf, std::size_t(H) * L);
        float* cc = room(w.c, std::size_t(H));
        net.rnn.project(xs, L, gates);
        for (int t = 0; t < L; ++t) {
          float* ht = hb + std::size_t(t) * H;
          if (t > 0) std::copy(hb + std::size_t(t - 1) * H, hb + std::size_t(t) * H, ht);
          net.rnn.step_projected(1, ht, cc, gates + std::size_t(t) * 4 * H, t == 0);
        }
        room(P, std::size_t(L) * k);
        net.fc_h.forward(hb, L, P.data(), false);
        c.steps = L;
      } else {
        float* flat = room(w.flat, std::size_t(net.hist.in));
        std::fill(flat, flat + net.hist.in, 0.f);
        for (int j = 0; j < net.hist_steps && j < L; ++j)
          std::copy(xs + std::size_t(L - 1 - j) * net.din, xs + std::size_t(L - j) * net.din, flat + std::size_t(j) * net.din);
        float* hb = room(w.hbuf, std::size_t(H));
        net.hist.forward(flat, 1, hb, true);
        room(P, std::size_t(k));
        net.fc_h.forward(hb, 1, P.data(), false);
        c.steps = 1;
      }
    }
    c.valid = true;
  }

  // compute_cache for n targets at once (model m, LSTM cue networks, all with the same window
  // length L): the columns of every product are (step t, target q) at t * n + q.
  void compute_caches(const int* slot_ids, int n, int m, Workspace& w) {
    const LearnedModel& md = models[std::size_t(m)];
    if (!md.subnet_lstm() || n == 1) {
      for (int q = 0; q < n; ++q) compute_cache(slots[std::size_t(slot_ids[q])], m, w);
      return;
    }
    const int L = slots[std::size_t(slot_ids[0])].L(p.window), k = md.k();
    const std::size_t cols = std::size_t(L) * n;
    for (const CueNetwork& net : md.nets()) {
      const int H = net.H, din = net.din;
      float* xs = room(w.xs, std::size_t(din) * cols);
      float* one = room(w.flat, std::size_t(din) * L);
      for (int q = 0; q < n; ++q) {
        history_inputs(slots[std::size_t(slot_ids[q])], net.cue, din, one, net.in_scale);
        for (int t = 0; t < L; ++t)
          std::copy(one + std::size_t(t) * din, one + std::size_t(t + 1) * din, xs + (std::size_t(t) * n + q) * din);
      }
      float* gates = room(w.gates, std::size_t(4 * H) * cols);
      float* hb = room(w.hbuf, std::size_t(H) * cols);
      float* cc = room(w.c, std::size_t(H) * n);
      net.rnn.project(xs, int(cols), gates);
      for (int t = 0; t < L; ++t) {
        float* ht = hb + std::size_t(t) * n * H;
        if (t > 0) std::copy(ht - std::size_t(n) * H, ht, ht);
        net.rnn.step_projected(n, ht, cc, gates + std::size_t(t) * n * 4 * H, t == 0);
      }
      float* P = room(w.pall, std::size_t(k) * cols);
      net.fc_h.forward(hb, int(cols), P, false);
      for (int q = 0; q < n; ++q) {
        std::vector<float>& dst = slots[std::size_t(slot_ids[q])].cache[m].P[std::size_t(net.cue)];
        room(dst, std::size_t(L) * k);
        for (int t = 0; t < L; ++t)
          std::copy(P + (std::size_t(t) * n + q) * k, P + (std::size_t(t) * n + q + 1) * k, dst.begin() + std::ptrdiff_t(t) * k);
      }
    }
    for (int q = 0; q < n; ++q) {
      Cache& cch = slots[std::size_t(slot_ids[q])].cache[m];
      cch.steps = L;
      cch.valid = true;
    }
  }

  void prepare_detections(const std::vector<Detection>& dets) {
    if (det_serial == frame_serial && det_data == dets.data() && det_count == dets.size()) return;
    det_serial = frame_serial;
    det_data = dets.data();
    det_count = dets.size();
    const std::size_t nd = dets.size();
    room(det_grid, nd * kGridDim);
    room(det_app, nd);
    for (std::size_t j = 0; j < nd; ++j) det_app[j] = !dets[j].feature.empty();
    for (std::size_t j = 0; j < nd; ++j) {
      if (W > 0 && H > 0) occupancy(dets[j].box.cx(), dets[j].box.cy(), dets, j, W, H, det_grid.data() + j * kGridDim);
      else std::fill(det_grid.begin() + std::ptrdiff_t(j * kGridDim), det_grid.begin() + std::ptrdiff_t((j + 1) * kGridDim), 0.f);
    }
    for (std::size_t m = 0; m < models.size(); ++m) {
      const LearnedModel& md = models[m];
      for (const CueNetwork& net : md.nets()) {
        if (net.cue == kCueM) continue;
        const int din = net.din;
        float* x = room(det_x, nd * din);
        for (std::size_t j = 0; j < nd; ++j) {
          float* xj = x + j * din;
          if (net.cue == kCueI) {
            std::copy(det_grid.begin() + std::ptrdiff_t(j * kGridDim), det_grid.begin() + std::ptrdiff_t((j + 1) * kGridDim), xj);
          } else {
            const auto& f = dets[j].feature;
            const bool ok = f.size() == std::size_t(din);
            if (!f.empty() && !ok)
              throw InputError(md.path() + ": tensor 'A.cand.weight' expects " + std::to_string(din) +
                               "-d appearance features, the detections have " + std::to_string(f.size()) +
                               " (set features.kind: cnn with the model this cue was trained on)");
            for (int d = 0; d < din; ++d) xj[d] = ok ? f[std::size_t(d)] * net.in_scale : 0.f;
          }
        }
        if (net.cue == kCueA) std::copy(x, x + nd * din, room(det_ax, nd * din));  // for x_t * x_cand
        float* g = room(det_g, nd * net.H);
        net.cand.forward(x, int(nd), g, true);
        net.fc_g.forward(g, int(nd), room(G[m][std::size_t(net.cue)], nd * md.k()), false);
      }
    }
  }

  // One (target, detection) pair to score: its row, column, target slot, model and O's steps.
  struct PairRef {
    int i = 0, j = 0, slot = 0, m = 0, steps = 0;
  };

  // Scores n pairs that share the model m and the number of steps, batched as the columns of
  // every product (the pairs may belong to different targets).
  void score_chunk(const PairRef* pr, int n, const std::vector<Detection>& dets, CostMatrix& cost, Workspace& w) {
    const int m = pr[0].m, steps = pr[0].steps;
    const LearnedModel& md = models[std::size_t(m)];
    const int k = md.k(), zin = int(md.nets().size()) * k;
    const std::size_t nd = dets.size();
    auto slot = [&](int j) -> const Slot& { return slots[std::size_t(pr[j].slot)]; };
    float* GM = nullptr;
    if (md.has(kCueM)) {
      const CueNetwork& net = md.cue(kCueM);
      float* v = room(w.cvel, std::size_t(2) * n);
      for (int j = 0; j < n; ++j) candidate_velocity(slot(j), dets[std::size_t(pr[j].j)], v + 2 * j);
      float* g = room(w.g, std::size_t(net.H) * n);
      net.cand.forward(v, n, g, true);
      GM = room(w.gm, std::size_t(k) * n);
      net.fc_g.forward(g, n, GM, false);
    }
    // A with x_t * x_cand: fc_x (x_t * x_cand) for every pair, per step.
    const CueNetwork* na = md.has(kCueA) && md.cue(kCueA).mult ? &md.cue(kCueA) : nullptr;
    float* GX = na ? room(w.gx, std::size_t(k) * n) : nullptr;
    float* z = room(w.z, std::size_t(zin) * n);
    const bool olstm = md.target_lstm();
    const int Ho = olstm ? md.o_rnn().hidden : md.o_fc_in().out;
    float* q = room(w.q, std::size_t(Ho) * n);
    float* qc = room(w.qc, std::size_t(Ho) * n);
    float* gates = olstm ? room(w.gates, std::size_t(4 * Ho) * n) : nullptr;
    for (int t = olstm ? 0 : steps - 1; t < steps; ++t) {
      if (na) {
        const int din = na->din;
        float* u = room(w.u, std::size_t(din) * n);
        for (int j = 0; j < n; ++j) {
          const Slot& s = slot(j);
          const int L = s.L(p.window);
          const Obs& o = s.obs[std::size_t(s.n - L + (na->lstm ? t : L - 1))];
          const float* cj = det_ax.data() + std::size_t(pr[j].j) * din;
          for (int d = 0; d < din; ++d) u[std::size_t(j) * din + d] = o.app[std::size_t(d)] * na->in_scale * cj[d];
        }
        gemm_rowmajor(na->fc_x.w.data(), k, din, u, n, GX, false);
      }
      for (std::size_t sidx = 0; sidx < md.nets().size(); ++sidx) {
        const int cue = md.nets()[sidx].cue;
        for (int j = 0; j < n; ++j) {
          const float* P = slot(j).cache[m].P[std::size_t(cue)].data() + std::size_t(t) * k;
          const float* Gj = cue == kCueM ? GM + std::size_t(j) * k
                                         : G[std::size_t(m)][std::size_t(cue)].data() + std::size_t(pr[j].j) * k;
          float* zj = z + std::size_t(j) * zin + sidx * k;
          if (cue == kCueA && na) {
            const float* X = GX + std::size_t(j) * k;
            for (int e = 0; e < k; ++e) zj[e] = std::max(0.f, P[e] + Gj[e] + X[e]);
          } else {
            for (int e = 0; e < k; ++e) zj[e] = std::max(0.f, P[e] + Gj[e]);
          }
        }
      }
      if (olstm) md.o_rnn().step(z, n, q, qc, gates, t == 0);
      else md.o_fc_in().forward(z, n, q, true);
    }
    float* phi = room(w.phi, std::size_t(md.o_fc().out) * n);
    md.o_fc().forward(q, n, phi, true);
    float* l = room(w.logits, std::size_t(2) * n);
    md.o_cls().forward(phi, n, l, false);
    for (int j = 0; j < n; ++j) {
      const std::size_t i = std::size_t(pr[j].i), dj = std::size_t(pr[j].j);
      const float prob = match_probability(l[2 * j], l[2 * j + 1]);
      probs[i * nd + dj] = prob;
      cost.at(i, dj) = prob >= p.min_prob ? 1.0 - double(prob) : CostMatrix::kForbidden;
    }
  }

  std::vector<PairRef> pairs;                     // this score()'s pairs, reused
  std::vector<std::pair<int, int>> chunks;        // [begin, end) into pairs
  std::vector<char> need;                         // per target: bit m = model m is needed
  std::vector<std::array<int, 3>> todo;           // (model, window length, slot) of caches to compute
  std::vector<int> todo_slots;
  std::vector<std::pair<int, int>> todo_chunks;
};

std::string learned_cues_problem(const std::string& cues) {
  if (cues.empty()) return "must name at least one of the cues A, M, I";
  std::string seen;
  for (char ch : cues) {
    if (ch != 'A' && ch != 'M' && ch != 'I') return "'" + cues + "': only A, M and I are cues";
    if (seen.find(ch) != std::string::npos) return "'" + cues + "': a cue is repeated";
    seen += ch;
  }
  return "";
}

namespace {
// <dir>/target_<cues in AMI order, of `keep`>[_fcO|_fcall].ctw
std::filesystem::path model_in_dir(const LearnedParams& p, const std::string& keep) {
  std::string cues;
  for (char ch : keep)
    if (p.cues.find(ch) != std::string::npos) cues += ch;
  const std::string suffix = p.variant == "lstm" ? "" : "_" + p.variant;
  return std::filesystem::path(p.model_dir) / ("target_" + cues + suffix + ".ctw");
}
}  // namespace

std::string learned_model_path(const LearnedParams& p) {
  return p.model.empty() ? model_in_dir(p, "AMI").string() : p.model;
}

std::string learned_model_no_appearance_path(const LearnedParams& p) {
  if (p.model_no_appearance == "none") return "";
  if (!p.model_no_appearance.empty()) return p.model_no_appearance;
  if (!p.model.empty() || p.cues.find('A') == std::string::npos || p.cues == "A") return "";
  const auto path = model_in_dir(p, "MI");
  std::error_code ec;
  return std::filesystem::exists(path, ec) ? path.string() : "";
}

LearnedSimilarity::LearnedSimilarity(const LearnedParams& p, const HandcraftedParams& gates) {
  validate_options("tracker.learned", p);
  impl_ = std::make_unique<Impl>(p, gates);
  const std::string path = learned_model_path(p);
  impl_->models.push_back(LearnedModel::load(path));
  const LearnedModel& m = impl_->models[0];
  if (p.model.empty()) {  // the file is named after the cues: check they are what it holds
    std::string want;
    for (char c : std::string("AMI"))
      if (p.cues.find(c) != std::string::npos) want += c;
    if (want != m.cues())
      throw InputError("tracker.learned.cues: '" + p.cues + "' but " + path + " holds the cues " + m.cues());
  }
  const std::string no_app = learned_model_no_appearance_path(p);
  if (!no_app.empty() && m.has(kCueA)) {
    impl_->models.push_back(LearnedModel::load(no_app));
    if (impl_->models[1].has(kCueA))
      throw InputError(no_app + ": tracker.learned.model_no_appearance must be a model without the A cue, it holds " +
                       impl_->models[1].cues());
  }
}

LearnedSimilarity::~LearnedSimilarity() = default;

const LearnedModel& LearnedSimilarity::model() const { return impl_->models[0]; }
const LearnedModel* LearnedSimilarity::model_no_appearance() const {
  return impl_->models.size() > 1 ? &impl_->models[1] : nullptr;
}
const std::vector<float>& LearnedSimilarity::last_probabilities() const { return impl_->probs; }
std::size_t LearnedSimilarity::live_states() const { return impl_->by_id.size(); }

void LearnedSimilarity::begin_frame(const FramePacket& p) {
  Impl& s = *impl_;
  s.frame = p.frame;
  s.W = p.width > 0 ? p.width : p.image.cols;
  s.H = p.height > 0 ? p.height : p.image.rows;
  s.frame_dets = &p.detections;
  ++s.frame_serial;
}

void LearnedSimilarity::on_target_created(const Target& t, const Detection& det) {
  Impl& s = *impl_;
  Slot& sl = s.add_slot(t.id);
  sl.n = 0;
  s.push(sl, det);
}

void LearnedSimilarity::on_target_updated(const Target& t, const Detection* det) {
  if (!det) return;  // missed: the history (and its cached features) stays as it is
  Impl& s = *impl_;
  const int slot = s.find(t.id);
  if (slot < 0) throw InputError("learned similarity: target " + std::to_string(t.id) + " was never created");
  s.push(s.slots[std::size_t(slot)], *det);
}

void LearnedSimilarity::on_target_shifted(int id, double dx, double dy) {
  Impl& s = *impl_;
  const int slot = s.find(id);
  if (slot < 0) return;
  Slot& sl = s.slots[std::size_t(slot)];
  for (int k = 0; k < sl.n; ++k) {
    sl.obs[std::size_t(k)].cx += dx;
    sl.obs[std::size_t(k)].cy += dy;
  }
}

void LearnedSimilarity::on_target_removed(int id) {
  Impl& s = *impl_;
  auto it = std::lower_bound(s.by_id.begin(), s.by_id.end(), std::make_pair(id, -1));
  if (it == s.by_id.end() || it->first != id) return;
  s.slots[std::size_t(it->second)].id = -1;
  s.free_slots.push_back(it->second);
  s.by_id.erase(it);
}

// Layout: n, then per observation frame, cx, cy, h, feature size, feature, kGridDim grid cells.
void LearnedSimilarity::save_target(int id, std::vector<double>& out) const {
  const Impl& s = *impl_;
  const int slot = s.find(id);
  if (slot < 0) {
    out.push_back(0);
    return;
  }
  const Slot& sl = s.slots[std::size_t(slot)];
  out.push_back(sl.n);
  for (int k = 0; k < sl.n; ++k) {
    const Obs& o = sl.obs[std::size_t(k)];
    out.insert(out.end(), {double(o.frame), o.cx, o.cy, o.h, o.has_app ? double(o.app.size()) : -1.0});
    if (o.has_app) out.insert(out.end(), o.app.begin(), o.app.end());
    out.insert(out.end(), o.grid, o.grid + kGridDim);
  }
}

void LearnedSimilarity::restore_target(const Target& t, const double* d, std::size_t n) {
  Impl& s = *impl_;
  auto bad = [&](const char* what) {
    throw InputError("learned similarity: restored state of target " + std::to_string(t.id) + ": " + what);
  };
  std::size_t pos = 0;
  auto next = [&] {
    if (pos >= n) bad("truncated");
    return d[pos++];
  };
  const double steps = next();
  const int cap = s.p.window + 1;
  if (!(steps >= 0 && steps <= 1000000) || steps != std::floor(steps)) bad("bad observation count");
  std::vector<Obs> obs(static_cast<std::size_t>(cap));
  int kept = 0;
  const int total = int(steps);
  for (int k = 0; k < total; ++k) {
    Obs o;
    const double frame = next();
    if (!(frame >= 0 && frame <= 2e9)) bad("bad observation frame");
    o.frame = int(frame);
    o.cx = next(), o.cy = next(), o.h = next();
    const double na = next();
    if (!(na >= -1 && na <= 65536) || na != std::floor(na)) bad("bad feature size");
    o.has_app = na >= 0;
    for (int a = 0; a < int(na); ++a) o.app.push_back(float(next()));
    for (float& g : o.grid) g = float(next());
    if (total - k <= cap) obs[std::size_t(kept++)] = std::move(o);  // a shorter window keeps the newest
  }
  if (pos != n) bad("trailing values");
  if (s.find(t.id) >= 0) bad("the target exists already");
  Slot& sl = s.add_slot(t.id);
  sl.obs = std::move(obs);
  sl.n = kept;
  sl.cache[0].valid = sl.cache[1].valid = false;
}

double LearnedSimilarity::accept_cost() const { return 1.0 - impl_->p.min_prob; }

void LearnedSimilarity::score(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                              CostMatrix& cost) {
  Impl& s = *impl_;
  const std::size_t nt = targets.size(), nd = dets.size();
  if (s.p.prefilter) {
    s.gate.score(targets, dets, cost);
  } else {
    cost.rows = nt;
    cost.cols = nd;
    cost.cost.assign(nt * nd, 0.0);
  }
  score_candidates(targets, dets, cost);
}

void LearnedSimilarity::score_candidates(const std::vector<const Target*>& targets, const std::vector<Detection>& dets,
                                         CostMatrix& cost) {
  Impl& s = *impl_;
  const std::size_t nt = targets.size(), nd = dets.size();
  if (cost.rows != nt || cost.cols != nd || cost.cost.size() != nt * nd)
    throw InputError("learned similarity: the candidate matrix must be targets x detections");
  s.probs.assign(nt * nd, kNaN);
  if (nt == 0 || nd == 0) return;
  const LearnedModel& main = s.models[0];
  if (main.has(kCueI) && !(s.W > 0 && s.H > 0))
    throw InputError("learned similarity: the interaction cue needs the frame size (FramePacket width/height)");
  s.slot_of.resize(nt);
  for (std::size_t i = 0; i < nt; ++i) {
    s.slot_of[i] = s.find(targets[i]->id);
    if (s.slot_of[i] < 0)
      throw InputError("learned similarity: target " + std::to_string(targets[i]->id) +
                       " has no state (on_target_created was not called)");
  }
  s.prepare_detections(dets);
  // Pairs without appearance need the second model: check before going parallel.
  if (main.has(kCueA) && s.models.size() < 2) {
    bool all = true;
    for (std::size_t j = 0; j < nd && all; ++j) all = s.det_app[j];
    for (std::size_t i = 0; i < nt && all; ++i) all = s.slots[std::size_t(s.slot_of[i])].app_ok(s.p.window);
    if (!all)
      throw InputError("tracker.learned.model_no_appearance: " + main.path() + " uses appearance (cues " + main.cues() +
                       ") but some detections or targets have no features; set a model without A (e.g. target_MI.ctw)");
  }
  // 1. The pairs that pass the pre-filter, and the model each one uses.
  s.pairs.clear();
  s.need.assign(nt, 0);
  for (std::size_t i = 0; i < nt; ++i) {
    const Slot& sl = s.slots[std::size_t(s.slot_of[i])];
    const bool app_ok = !main.has(kCueA) || sl.app_ok(s.p.window);
    for (std::size_t j = 0; j < nd; ++j) {
      if (!std::isfinite(cost.at(i, j))) continue;
      const int m = (!main.has(kCueA) || (app_ok && s.det_app[j])) ? 0 : 1;
      s.pairs.push_back({int(i), int(j), s.slot_of[i], m, 0});
      s.need[i] = char(s.need[i] | (1 << m));
    }
  }
  // 2. The cue LSTMs over the window of every target whose history changed, batched across
  //    targets with the same model and window length (chunks of up to 16), in parallel.
  s.todo.clear();
  for (std::size_t i = 0; i < nt; ++i)
    for (int m = 0; m < 2; ++m) {
      const Slot& sl = s.slots[std::size_t(s.slot_of[i])];
      if ((s.need[i] >> m & 1) && !sl.cache[m].valid) s.todo.push_back({m, sl.L(s.p.window), s.slot_of[i]});
    }
  std::sort(s.todo.begin(), s.todo.end());
  s.todo_slots.resize(s.todo.size());
  s.todo_chunks.clear();
  for (int b = 0; b < int(s.todo.size());) {
    int e = b;
    while (e < int(s.todo.size()) && e - b < 16 && s.todo[std::size_t(e)][0] == s.todo[std::size_t(b)][0] &&
           s.todo[std::size_t(e)][1] == s.todo[std::size_t(b)][1]) {
      s.todo_slots[std::size_t(e)] = s.todo[std::size_t(e)][2];
      ++e;
    }
    s.todo_chunks.push_back({b, e});
    b = e;
  }
  tsan_release(&s.todo_chunks);  // oneTBB's handoffs are invisible to TSan (core/tsan.h)
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.todo_chunks.size(), 1),
                    tsan_task(&s.todo_chunks, [&](const tbb::blocked_range<std::size_t>& r) {
    Workspace& w = s.ws.local();
    for (std::size_t ch = r.begin(); ch != r.end(); ++ch) {
      const auto [b, e] = s.todo_chunks[ch];
      s.compute_caches(s.todo_slots.data() + b, e - b, s.todo[std::size_t(b)][0], w);
    }
  }));
  tsan_acquire(&s.todo_chunks);
  // 3. Pairs grouped by (model, steps), in chunks of at most kChunk columns, scored in parallel.
  constexpr int kChunk = 16;
  for (auto& pr : s.pairs) pr.steps = s.slots[std::size_t(pr.slot)].cache[pr.m].steps;
  std::sort(s.pairs.begin(), s.pairs.end(), [](const Impl::PairRef& a, const Impl::PairRef& b) {
    return std::tie(a.m, a.steps, a.i, a.j) < std::tie(b.m, b.steps, b.i, b.j);
  });
  s.chunks.clear();
  for (int b = 0; b < int(s.pairs.size());) {
    int e = b + 1;
    while (e < int(s.pairs.size()) && e - b < kChunk && s.pairs[std::size_t(e)].m == s.pairs[std::size_t(b)].m &&
           s.pairs[std::size_t(e)].steps == s.pairs[std::size_t(b)].steps)
      ++e;
    s.chunks.push_back({b, e});
    b = e;
  }
  tsan_release(&s.chunks);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.chunks.size(), 1),
                    tsan_task(&s.chunks, [&](const tbb::blocked_range<std::size_t>& r) {
    Workspace& w = s.ws.local();
    for (std::size_t c = r.begin(); c != r.end(); ++c) {
      const auto [b, e] = s.chunks[c];
      s.score_chunk(s.pairs.data() + b, e - b, dets, cost, w);
    }
  }));
  tsan_acquire(&s.chunks);
}

PairInputs LearnedSimilarity::pair_inputs(int target_id, std::size_t dj, const std::vector<Detection>& dets,
                                          bool with_appearance) const {
  const Impl& s = *impl_;
  const int slot = s.find(target_id);
  if (slot < 0) throw InputError("learned similarity: no state for target " + std::to_string(target_id));
  const Slot& sl = s.slots[std::size_t(slot)];
  PairInputs in;
  in.L = sl.L(s.p.window);
  in.vel.resize(std::size_t(in.L) * 2);
  in.grid.resize(std::size_t(in.L) * kGridDim);
  s.history_inputs(sl, kCueM, 2, in.vel.data());
  s.history_inputs(sl, kCueI, kGridDim, in.grid.data());
  in.cvel.resize(2);
  s.candidate_velocity(sl, dets[dj], in.cvel.data());
  in.cgrid.resize(kGridDim);
  occupancy(dets[dj].box.cx(), dets[dj].box.cy(), dets, dj, s.W, s.H, in.cgrid.data());
  if (with_appearance) {
    const std::size_t D = dets[dj].feature.size();
    in.app.resize(std::size_t(in.L) * D);
    s.history_inputs(sl, kCueA, int(D), in.app.data());
    in.capp = dets[dj].feature;
  }
  return in;
}

}  // namespace cuetrack
