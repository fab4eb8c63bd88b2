#include "eval/metrics.h"

#include <algorithm>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

#include "core/error.h"
#include "core/hungarian.h"
#include "eval/component_matcher.h"

namespace cuetrack {
namespace {

// numpy's np.finfo(float).eps: the official tools compare "x >= t - eps".
constexpr double kEps = DBL_EPSILON;
constexpr double kMatchIou = 0.5;

// IoU computed with the same operations, in the same order, as TrackEval's
// _calculate_box_ious (corners first, areas from corners), so that boxes
// sitting exactly on a threshold fall on the same side as in the reference.
double box_iou(const Box& a, const Box& b) {
  const double ax1 = a.x + a.w, ay1 = a.y + a.h, bx1 = b.x + b.w, by1 = b.y + b.h;
  const double iw = std::max(std::min(ax1, bx1) - std::max(a.x, b.x), 0.0);
  const double ih = std::max(std::min(ay1, by1) - std::max(a.y, b.y), 0.0);
  const double inter = iw * ih;
  const double area_a = (ax1 - a.x) * (ay1 - a.y);
  const double area_b = (bx1 - b.x) * (by1 - b.y);
  const double uni = area_a + area_b - inter;
  if (area_a <= kEps || area_b <= kEps || uni <= kEps) return 0.0;
  const double r = inter / uni;
  return r >= 0.0 && r <= 1.0 ? r : 0.0;  // NaN from overflowing coordinates -> no overlap
}

bool can_match(double sim) { return sim >= kMatchIou - kEps; }

bool is_distractor(int cls, EvalRules rules) {
  // person_on_vehicle 2, static_person 7, distractor 8, reflection 12;
  // MOT20 adds non_mot_vehicle 6 (TrackEval's distractor_class_names).
  return cls == 2 || cls == 7 || cls == 8 || cls == 12 || (rules == EvalRules::Mot20 && cls == 6);
}

// Columns 7 and 8 of MOT17-style gt, truncated to int as TrackEval's
// astype(int) does; a non-finite or absurd value is an input error rather
// than undefined behaviour.
int int_column(double v, const MotRow& r, const std::string& name, const char* what) {
  if (!std::isfinite(v) || std::fabs(v) > 1e9)
    throw InputError(name + ":" + std::to_string(r.line) + ": " + what + " must be a number, got " + std::to_string(v));
  return int(v);
}
int consider_of(const MotRow& r, const std::string& name) { return int_column(r.conf, r, name, "consider flag (column 7)"); }
int class_of(const MotRow& r, const std::string& name) { return int_column(r.c8, r, name, "class (column 8)"); }

// One frame after preprocessing: dense ids and the non-zero IoUs. Kept
// sparse because a frame of MOT20 has ~150 x 150 pairs of which only a few
// hundred overlap; a dense matrix per frame would need gigabytes.
struct Sim {
  int i = 0, j = 0;  // row (gt) and column (result) within the frame
  double s = 0;      // IoU > 0
};
struct Frame {
  int number = 0;
  std::vector<int> g;  // dense gt ids
  std::vector<int> h;  // dense result ids
  std::vector<Sim> sims;       // sorted by (i, j)
  std::vector<int> row_start;  // g.size() + 1 offsets into sims
  double at(std::size_t i, std::size_t j) const {
    for (int k = row_start[i]; k < row_start[i + 1]; ++k)
      if (std::size_t(sims[std::size_t(k)].j) == j) return sims[std::size_t(k)].s;
    return 0.0;
  }
};


// Row indices of `rows` grouped by frame, in file order within a frame.
std::vector<std::size_t> order_by_frame(const std::vector<MotRow>& rows) {
  std::vector<std::size_t> idx(rows.size());
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return rows[a].frame < rows[b].frame; });
  return idx;
}

// The official tools refuse an id that occurs twice in one frame.
void check_unique(const std::vector<MotRow>& rows, const std::vector<std::size_t>& span, const std::string& name) {
  if (span.size() < 2) return;
  std::vector<std::size_t> s = span;
  std::sort(s.begin(), s.end(), [&](std::size_t a, std::size_t b) {
    return rows[a].id != rows[b].id ? rows[a].id < rows[b].id : rows[a].line < rows[b].line;
  });
  for (std::size_t k = 1; k < s.size(); ++k)
    if (rows[s[k]].id == rows[s[k - 1]].id)
      throw InputError(name + ":" + std::to_string(rows[s[k]].line) + ": id " + std::to_string(rows[s[k]].id) +
                       " occurs twice in frame " + std::to_string(rows[s[k]].frame) + " (also line " +
                       std::to_string(rows[s[k - 1]].line) + ")");
}

std::uint64_t pair_key(int g, int h) { return (std::uint64_t(std::uint32_t(g)) << 32) | std::uint32_t(h); }

struct PairStat {
  double potential = 0;  // HOTA: summed per-frame normalised similarity
  long long id_frames = 0;  // IDF1: frames in which the pair could match
  std::array<int, kHotaAlphas> matches{};  // HOTA: frames matched at each alpha
};

// Every pair (i, j) with IoU(a[i], b[j]) > 0, sorted by (i, j). A sweep
// over b sorted by left edge visits only boxes whose left edge lies within
// (a.left - widest b - 1, a.right + 1): exact (the slack absorbs rounding;
// box_iou decides), and near-linear for person-sized boxes, where all pairs
// of a 200-person MOT20 frame would cost 40 000 IoUs.
void overlaps(const std::vector<const Box*>& a, const std::vector<const Box*>& b, std::vector<Sim>& out,
              std::vector<int>& order) {
  out.clear();
  if (a.empty() || b.empty()) return;
  order.resize(b.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int x, int y) { return b[std::size_t(x)]->x < b[std::size_t(y)]->x; });
  double wmax = 0;
  for (const Box* q : b) wmax = std::max(wmax, q->w);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Box& p = *a[i];
    const double lo = p.x - wmax - 1.0, hi = p.x + p.w + 1.0;
    auto it = std::lower_bound(order.begin(), order.end(), lo,
                               [&](int x, double v) { return b[std::size_t(x)]->x < v; });
    const std::size_t first = out.size();
    for (; it != order.end() && b[std::size_t(*it)]->x <= hi; ++it) {
      const double sim = box_iou(p, *b[std::size_t(*it)]);
      if (sim > 0) out.push_back({int(i), *it, sim});
    }
    std::sort(out.begin() + std::ptrdiff_t(first), out.end(), [](const Sim& x, const Sim& y) { return x.j < y.j; });
  }
}

// Builds the preprocessed frames. Ids are made dense in order of appearance.
std::vector<Frame> build_frames(const std::vector<MotRow>& gt, const std::vector<MotRow>& res, EvalRules rules,
                                const std::string& gt_name, const std::string& res_name, EvalCounts& c,
                                int& n_gt_ids, int& n_res_ids) {
  const auto go = order_by_frame(gt), ro = order_by_frame(res);
  const bool mot17 = rules != EvalRules::Mot15;
  std::unordered_map<int, int> gmap, hmap;
  std::vector<Frame> frames;
  ComponentMatcher matcher;
  std::vector<AssignmentEdge> edges;
  std::vector<std::size_t> gs, rs, kept_g;
  std::vector<const Box*> gb, rb;
  std::vector<Sim> all;
  std::vector<int> order, row_new, col_new;

  std::size_t gi = 0, ri = 0;
  while (gi < go.size() || ri < ro.size()) {
    int f = INT_MAX;
    if (gi < go.size()) f = std::min(f, gt[go[gi]].frame);
    if (ri < ro.size()) f = std::min(f, res[ro[ri]].frame);
    gs.clear();
    rs.clear();
    while (gi < go.size() && gt[go[gi]].frame == f) gs.push_back(go[gi++]);
    while (ri < ro.size() && res[ro[ri]].frame == f) rs.push_back(ro[ri++]);
    check_unique(res, rs, res_name);
    gb.clear();
    rb.clear();
    for (std::size_t k : gs) gb.push_back(&gt[k].box);
    for (std::size_t k : rs) rb.push_back(&res[k].box);
    overlaps(gb, rb, all, order);  // every gt row (scored or not) x every result

    // MOT17/MOT20 preprocessing: match all gt boxes of the frame (any class,
    // any consider flag) to the results, maximising the summed IoU over
    // pairs with IoU >= 0.5 (TrackEval: linear_sum_assignment on the
    // negated, thresholded scores), then drop the results matched to a
    // distractor class.
    col_new.assign(rs.size(), 0);
    if (mot17 && !all.empty()) {
      edges.clear();
      for (const Sim& e : all)
        if (can_match(e.s)) edges.push_back({e.i, e.j, -e.s});
      const auto& a = matcher.solve(gs.size(), rs.size(), edges, 0.0);
      for (std::size_t i = 0; i < gs.size(); ++i)
        if (a[i] >= 0 && is_distractor(class_of(gt[gs[i]], gt_name), rules)) col_new[std::size_t(a[i])] = -1;
    }

    // Scored gt rows and kept results get their indices in the frame.
    kept_g.clear();
    row_new.assign(gs.size(), -1);
    for (std::size_t i = 0; i < gs.size(); ++i) {
      const MotRow& r = gt[gs[i]];
      // Every rule set drops zero-marked rows (TrackEval's zero_marked,
      // column 7 truncated to int); MOT17/MOT20 also keep only class 1.
      if (consider_of(r, gt_name) == 0 || (mot17 && class_of(r, gt_name) != 1)) continue;
      row_new[i] = int(kept_g.size());
      kept_g.push_back(gs[i]);
    }
    check_unique(gt, kept_g, gt_name);

    Frame fr;
    fr.number = f;
    for (std::size_t k : kept_g) fr.g.push_back(gmap.try_emplace(gt[k].id, int(gmap.size())).first->second);
    for (std::size_t j = 0; j < rs.size(); ++j) {
      if (col_new[j] < 0) {
        ++c.res_dropped;
        continue;
      }
      col_new[j] = int(fr.h.size());
      fr.h.push_back(hmap.try_emplace(res[rs[j]].id, int(hmap.size())).first->second);
    }
    // Both renumberings keep order, so the sims stay sorted by (i, j).
    fr.row_start.assign(fr.g.size() + 1, 0);
    for (const Sim& e : all) {
      const int i = row_new[std::size_t(e.i)], j = col_new[std::size_t(e.j)];
      if (i < 0 || j < 0) continue;
      fr.sims.push_back({i, j, e.s});
      ++fr.row_start[std::size_t(i) + 1];
    }
    for (std::size_t i = 0; i < fr.g.size(); ++i) fr.row_start[i + 1] += fr.row_start[i];
    c.gt_boxes += static_cast<long long>(fr.g.size());
    c.res_boxes += static_cast<long long>(fr.h.size());
    frames.push_back(std::move(fr));
  }
  n_gt_ids = int(gmap.size());
  n_res_ids = int(hmap.size());
  c.frames = static_cast<long long>(frames.size());
  c.gt_ids = n_gt_ids;
  c.res_ids = n_res_ids;
  return frames;
}

// CLEAR MOT as the devkit's clearMOT: keep last frame's pairs while valid,
// Hungarian for the rest; IDSW when a gt is matched to another result than
// the one it was last matched to (at any earlier frame); Frag when a gt is
// tracked again after a frame (number) in which it was not tracked.
void clear_mot(const std::vector<Frame>& frames, int n_gt, int n_res, EvalCounts& c) {
  std::vector<int> last_match(std::size_t(n_gt), -1);
  std::vector<int> last_tracked(std::size_t(n_gt), INT_MIN);
  std::vector<long long> tracked(std::size_t(n_gt), 0), present(std::size_t(n_gt), 0);
  std::vector<int> pos_in_frame(std::size_t(n_res), -1);  // result id -> column in the current frame
  std::vector<int> row_match;
  std::vector<char> col_used;
  std::vector<AssignmentEdge> edges;
  ComponentMatcher matcher;

  for (const Frame& fr : frames) {
    const std::size_t ng = fr.g.size(), nh = fr.h.size();
    for (std::size_t j = 0; j < nh; ++j) pos_in_frame[std::size_t(fr.h[j])] = int(j);
    row_match.assign(ng, -1);
    col_used.assign(nh, 0);

    // 1. Correspondences of the previous frame that are still valid.
    for (std::size_t i = 0; i < ng; ++i) {
      const int g = fr.g[i];
      if (last_tracked[std::size_t(g)] != fr.number - 1) continue;
      const int j = pos_in_frame[std::size_t(last_match[std::size_t(g)])];
      if (j < 0 || col_used[std::size_t(j)] || !can_match(fr.at(i, std::size_t(j)))) continue;
      row_match[i] = j;
      col_used[std::size_t(j)] = 1;
    }
    // 2. Hungarian on the rest: most pairs at IoU >= 0.5, then least 1-IoU.
    edges.clear();
    for (const Sim& e : fr.sims)
      if (row_match[std::size_t(e.i)] < 0 && !col_used[std::size_t(e.j)] && can_match(e.s))
        edges.push_back({e.i, e.j, 1.0 - e.s});
    if (!edges.empty()) {
      const auto& a = matcher.solve(ng, nh, edges, CostMatrix::kForbidden);
      for (std::size_t i = 0; i < ng; ++i)
        if (a[i] >= 0) row_match[i] = a[i];
    }
    // 3. Tally.
    for (std::size_t i = 0; i < ng; ++i) {
      const auto g = std::size_t(fr.g[i]);
      ++present[g];
      if (row_match[i] < 0) continue;
      const auto j = std::size_t(row_match[i]);
      const int h = fr.h[j];
      ++c.tp;
      c.iou_sum += fr.at(i, j);
      if (last_match[g] >= 0 && last_match[g] != h) ++c.idsw;
      if (last_match[g] >= 0 && last_tracked[g] != fr.number - 1) ++c.frag;
      last_match[g] = h;
      last_tracked[g] = fr.number;
      ++tracked[g];
    }
    for (std::size_t j = 0; j < nh; ++j) pos_in_frame[std::size_t(fr.h[j])] = -1;
  }
  c.fn = c.gt_boxes - c.tp;
  c.fp = c.res_boxes - c.tp;
  // Mostly tracked: tracked in >= 80% of its frames; mostly lost: < 20%.
  for (std::size_t g = 0; g < std::size_t(n_gt); ++g) {
    if (present[g] == 0) continue;
    if (5 * tracked[g] >= 4 * present[g])
      ++c.mt;
    else if (5 * tracked[g] < present[g])
      ++c.ml;
    else
      ++c.pt;
  }
}

// IDF1 (Ristani et al.): the one-to-one gt-id/result-id matching maximising
// the number of frames where the matched pair overlaps at IoU >= 0.5 (which
// is py-motmetrics' min-cost assignment of IDFP + IDFN).
void identity(std::unordered_map<std::uint64_t, PairStat>& pairs, EvalCounts& c) {
  // A result id that overlaps a single gt id ("private" to it) can only
  // ever be matched to that gt, and the gt uses at most one of its private
  // ids, so only its best private id can be in an optimal matching. Pruning
  // the others keeps the assignment small for trackers that emit thousands
  // of short tracks, without changing the optimum.
  std::unordered_map<int, int> degree;  // result id -> number of gt ids it overlaps
  for (const auto& [k, p] : pairs)
    if (p.id_frames > 0) ++degree[int(std::uint32_t(k))];
  std::unordered_map<int, std::pair<long long, int>> best_private;  // gt id -> (frames, result id)
  for (const auto& [k, p] : pairs) {
    const int g = int(k >> 32), h = int(std::uint32_t(k));
    if (p.id_frames == 0 || degree[h] != 1) continue;
    auto [it, fresh] = best_private.try_emplace(g, p.id_frames, h);
    if (!fresh && (p.id_frames > it->second.first || (p.id_frames == it->second.first && h < it->second.second)))
      it->second = {p.id_frames, h};
  }
  std::unordered_map<int, int> rows, cols;
  std::vector<std::pair<std::uint64_t, long long>> edges;
  for (const auto& [k, p] : pairs) {
    const int g = int(k >> 32), h = int(std::uint32_t(k));
    if (p.id_frames == 0) continue;
    if (degree[h] == 1 && best_private[g].second != h) continue;
    rows.try_emplace(g, int(rows.size()));
    cols.try_emplace(h, int(cols.size()));
    edges.emplace_back(k, p.id_frames);
  }
  long long idtp = 0;
  if (!edges.empty()) {
    // Pairs that never overlap cost 0 (fill), not forbidden, so that the
    // solver's "most pairs first" rule cannot trade overlap for cardinality.
    std::vector<AssignmentEdge> e;
    e.reserve(edges.size());
    for (const auto& [k, n] : edges) e.push_back({rows[int(k >> 32)], cols[int(std::uint32_t(k))], -double(n)});
    ComponentMatcher matcher;
    const auto& a = matcher.solve(rows.size(), cols.size(), e, 0.0);
    for (const AssignmentEdge& x : e)
      if (a[std::size_t(x.r)] == x.c) idtp += static_cast<long long>(-x.cost);
  }
  c.idtp = idtp;
  c.idfn = c.gt_boxes - idtp;
  c.idfp = c.res_boxes - idtp;
}

// HOTA as TrackEval's metrics/hota.py.
void hota(const std::vector<Frame>& frames, int n_gt, int n_res, std::unordered_map<std::uint64_t, PairStat>& pairs,
          EvalCounts& c) {
  std::vector<double> gt_count(std::size_t(n_gt), 0.0), res_count(std::size_t(n_res), 0.0);
  std::vector<double> rsum, csum;
  // Pass 1: global alignment between ids, from per-frame similarities
  // normalised as a soft IoU over the frame's row and column sums.
  for (const Frame& fr : frames) {
    const std::size_t ng = fr.g.size(), nh = fr.h.size();
    for (int g : fr.g) gt_count[std::size_t(g)] += 1;
    for (int h : fr.h) res_count[std::size_t(h)] += 1;
    rsum.assign(ng, 0.0);
    csum.assign(nh, 0.0);
    for (const Sim& e : fr.sims) rsum[std::size_t(e.i)] += e.s, csum[std::size_t(e.j)] += e.s;
    for (const Sim& e : fr.sims) {  // pairs that never overlap stay out of the map
      PairStat& p = pairs[pair_key(fr.g[std::size_t(e.i)], fr.h[std::size_t(e.j)])];
      if (can_match(e.s)) ++p.id_frames;
      const double denom = csum[std::size_t(e.j)] + rsum[std::size_t(e.i)] - e.s;
      if (denom > kEps) p.potential += e.s / denom;
    }
  }
  auto alignment = [&](const PairStat& p, int g, int h) {
    return p.potential / (gt_count[std::size_t(g)] + res_count[std::size_t(h)] - p.potential);
  };

  // Pass 2: per frame, match maximising alignment * similarity, then count
  // the matches whose similarity reaches each alpha.
  ComponentMatcher matcher;
  std::vector<AssignmentEdge> edges;
  std::vector<PairStat*> cell;  // per edge
  std::vector<int> edge_of_row;
  for (const Frame& fr : frames) {
    const std::size_t ng = fr.g.size(), nh = fr.h.size();
    if (ng == 0 || nh == 0) {
      for (int a = 0; a < kHotaAlphas; ++a) c.hota_fp[std::size_t(a)] += double(nh), c.hota_fn[std::size_t(a)] += double(ng);
      continue;
    }
    // TrackEval solves the full matrix of scores, 0 where boxes do not
    // overlap; those pairs never reach an alpha, so only overlaps matter.
    edges.clear();
    cell.clear();
    for (const Sim& e : fr.sims) {
      const int g = fr.g[std::size_t(e.i)], h = fr.h[std::size_t(e.j)];
      PairStat& p = pairs.find(pair_key(g, h))->second;
      edges.push_back({e.i, e.j, -(alignment(p, g, h) * e.s)});
      cell.push_back(&p);
    }
    const auto& m = matcher.solve(ng, nh, edges, 0.0);
    // The edge (sims index) of each matched row.
    edge_of_row.assign(ng, -1);
    for (std::size_t k = 0; k < fr.sims.size(); ++k)
      if (m[std::size_t(fr.sims[k].i)] == fr.sims[k].j) edge_of_row[std::size_t(fr.sims[k].i)] = int(k);
    for (int a = 0; a < kHotaAlphas; ++a) {
      const double alpha = hota_alpha(a);
      int n = 0;
      double loc = 0;
      for (std::size_t i = 0; i < ng; ++i) {
        if (edge_of_row[i] < 0) continue;
        const auto k = std::size_t(edge_of_row[i]);
        const double s = fr.sims[k].s;
        if (s < alpha - kEps) continue;
        ++n;
        loc += s;
        ++cell[k]->matches[std::size_t(a)];
      }
      c.hota_tp[std::size_t(a)] += n;
      c.hota_fn[std::size_t(a)] += double(ng) - n;
      c.hota_fp[std::size_t(a)] += double(nh) - n;
      c.loc_sum[std::size_t(a)] += loc;
    }
  }
  // Association: per matched id pair, its Jaccard over frames, weighted by
  // the number of its matches (TrackEval's AssA * HOTA_TP).
  for (const auto& [k, p] : pairs) {
    const double gc = gt_count[std::size_t(k >> 32)], tc = res_count[std::size_t(std::uint32_t(k))];
    for (std::size_t a = 0; a < std::size_t(kHotaAlphas); ++a) {
      const double mc = p.matches[a];
      if (mc == 0) continue;
      c.ass_a_sum[a] += mc * (mc / std::max(1.0, gc + tc - mc));
      c.ass_re_sum[a] += mc * (mc / std::max(1.0, gc));
      c.ass_pr_sum[a] += mc * (mc / std::max(1.0, tc));
    }
  }
}

double ratio(double num, double den) { return num / std::max(1.0, den); }

}  // namespace

const char* rules_name(EvalRules r) {
  switch (r) {
    case EvalRules::Mot15: return "mot15";
    case EvalRules::Mot17: return "mot17";
    case EvalRules::Mot20: return "mot20";
  }
  return "?";
}

EvalRules detect_rules(const std::vector<MotRow>& gt, std::string_view gt_name) {
  const bool nine = !gt.empty() && std::all_of(gt.begin(), gt.end(), [](const MotRow& r) { return r.columns == 9; });
  if (!nine) return EvalRules::Mot15;
  return gt_name.find("MOT20") != std::string_view::npos ? EvalRules::Mot20 : EvalRules::Mot17;
}

EvalCounts& EvalCounts::operator+=(const EvalCounts& o) {
  frames += o.frames;
  gt_boxes += o.gt_boxes;
  res_boxes += o.res_boxes;
  res_dropped += o.res_dropped;
  gt_ids += o.gt_ids;
  res_ids += o.res_ids;
  tp += o.tp, fp += o.fp, fn += o.fn, idsw += o.idsw, frag += o.frag;
  mt += o.mt, pt += o.pt, ml += o.ml;
  iou_sum += o.iou_sum;
  idtp += o.idtp, idfp += o.idfp, idfn += o.idfn;
  for (std::size_t a = 0; a < std::size_t(kHotaAlphas); ++a) {
    hota_tp[a] += o.hota_tp[a];
    hota_fn[a] += o.hota_fn[a];
    hota_fp[a] += o.hota_fp[a];
    ass_a_sum[a] += o.ass_a_sum[a];
    ass_re_sum[a] += o.ass_re_sum[a];
    ass_pr_sum[a] += o.ass_pr_sum[a];
    loc_sum[a] += o.loc_sum[a];
  }
  return *this;
}

EvalMetrics summarize(const EvalCounts& c) {
  EvalMetrics m;
  m.gt_ids = c.gt_ids;
  m.mt = c.mt, m.pt = c.pt, m.ml = c.ml;
  m.fp = c.fp, m.fn = c.fn, m.idsw = c.idsw, m.frag = c.frag, m.tp = c.tp;
  m.gt_boxes = c.gt_boxes, m.res_boxes = c.res_boxes, m.res_dropped = c.res_dropped, m.frames = c.frames;
  // 1 - (FN + FP + IDSW) / GT, written as TrackEval does so that an empty
  // gt gives -FP - IDSW rather than 1 - FP.
  m.mota = ratio(double(c.tp - c.fp - c.idsw), double(c.gt_boxes));
  m.motp = ratio(c.iou_sum, double(c.tp));
  m.recall = ratio(double(c.tp), double(c.gt_boxes));
  m.precision = ratio(double(c.tp), double(c.tp + c.fp));
  m.idp = ratio(double(c.idtp), double(c.idtp + c.idfp));
  m.idr = ratio(double(c.idtp), double(c.idtp + c.idfn));
  m.idf1 = ratio(2.0 * double(c.idtp), double(c.gt_boxes + c.res_boxes));
  // TrackEval's _compute_final_fields per alpha, then the mean over alpha.
  for (std::size_t a = 0; a < std::size_t(kHotaAlphas); ++a) {
    const double tp = c.hota_tp[a];
    const double deta = ratio(tp, tp + c.hota_fn[a] + c.hota_fp[a]);
    const double assa = ratio(c.ass_a_sum[a], tp);
    m.hota_per_alpha[a] = std::sqrt(deta * assa);
    m.hota += m.hota_per_alpha[a];
    m.deta += deta;
    m.assa += assa;
    m.detre += ratio(tp, tp + c.hota_fn[a]);
    m.detpr += ratio(tp, tp + c.hota_fp[a]);
    m.assre += ratio(c.ass_re_sum[a], tp);
    m.asspr += ratio(c.ass_pr_sum[a], tp);
    m.loca += std::max(1e-10, c.loc_sum[a]) / std::max(1e-10, tp);
  }
  for (double* v : {&m.hota, &m.deta, &m.assa, &m.detre, &m.detpr, &m.assre, &m.asspr, &m.loca}) *v /= kHotaAlphas;
  return m;
}

EvalCounts evaluate_counts(const std::vector<MotRow>& gt, const std::vector<MotRow>& res, EvalRules rules,
                           const std::string& gt_name, const std::string& res_name) {
  EvalCounts c;
  int n_gt = 0, n_res = 0;
  const auto frames = build_frames(gt, res, rules, gt_name, res_name, c, n_gt, n_res);
  clear_mot(frames, n_gt, n_res, c);
  std::unordered_map<std::uint64_t, PairStat> pairs;
  hota(frames, n_gt, n_res, pairs, c);
  identity(pairs, c);
  return c;
}

SequenceEval evaluate(const std::string& name, const std::vector<MotRow>& gt, const std::vector<MotRow>& res,
                      EvalRules rules, const std::string& gt_name, const std::string& res_name) {
  SequenceEval s;
  s.name = name;
  s.rules = rules;
  s.counts = evaluate_counts(gt, res, rules, gt_name, res_name);
  s.metrics = summarize(s.counts);
  return s;
}

EvalMetrics combine(const std::vector<SequenceEval>& seqs) {
  EvalCounts total;
  for (const auto& s : seqs) total += s.counts;
  return summarize(total);
}

}  // namespace cuetrack
