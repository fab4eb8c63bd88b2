// Test and benchmark helper (header-only, not product code): replays a
// MOTChallenge det.txt through a Tracker and scores the Tracked rows against
// gt.txt with CLEAR MOT (MOTA) and IDF1 at IoU 0.5. It is a compact cross-
// check for tuning the baseline; the product's evaluator lives in eval/.
//
// Scoring rules (as the MOTChallenge devkit / TrackEval): MOT17-style gt
// (9 columns) keeps only class 1 with consider flag 1; result boxes matched
// to distractor classes (2, 7, 8, 12) are dropped first. MOT15-style gt (10
// columns) is all pedestrians.
#pragma once

#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "core/hungarian.h"
#include "core/mot_format.h"
#include "core/seqinfo.h"
#include "pipeline/association/tracker.h"

namespace cuetrack::motcheck {

struct ResultRow {
  int frame, id;
  Box box;
};

struct ReplayOutput {
  std::vector<ResultRow> rows;  // Tracked rows only, as in a result file
  std::vector<TrackEnd> ended;
  int frames = 0;
  int max_id = 0;
  double scoring_ms = 0, association_ms = 0;
};

// Runs frames 1..length (length from seqinfo.ini, or the last det frame).
// `prepare`, when set, runs on each packet before the tracker (e.g. to load
// pixels and fill detection features).
inline ReplayOutput replay(const std::string& seq_dir, const TrackerConfig& cfg, double min_score = -1e300,
                           const std::function<void(FramePacket&)>& prepare = {}) {
  const SeqInfo info = read_seqinfo(seq_dir + "/seqinfo.ini");
  const std::vector<MotRow> det = read_mot_file(seq_dir + "/det/det.txt");
  int length = info.length;
  for (const MotRow& r : det) length = std::max(length, r.frame);
  std::vector<std::vector<Detection>> by_frame(std::size_t(length) + 1);
  for (const MotRow& r : det)
    if (r.conf >= min_score) by_frame[std::size_t(r.frame)].push_back(Detection{r.box, r.conf, {}});

  ReplayOutput out;
  auto tracker = make_tracker(cfg);
  FramePacket p;
  p.source = info.name;
  p.width = info.width;
  p.height = info.height;
  for (int f = 1; f <= length; ++f) {
    p.frame = f;
    p.detections = by_frame[std::size_t(f)];
    if (prepare) prepare(p);
    const auto t0 = std::chrono::steady_clock::now();
    tracker->update(p);
    const double update_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    out.scoring_ms += p.stage_ms[int(Stage::Scoring)];
    out.association_ms += std::max(0.0, update_ms - p.stage_ms[int(Stage::Scoring)]);
    for (const TrackOutput& t : p.tracks) {
      out.max_id = std::max(out.max_id, t.id);
      if (t.state == TrackState::Tracked) out.rows.push_back({f, t.id, t.box});
    }
    out.ended.insert(out.ended.end(), p.ended.begin(), p.ended.end());
  }
  p.ended.clear();
  tracker->finish(p);
  out.ended.insert(out.ended.end(), p.ended.begin(), p.ended.end());
  out.frames = length;
  return out;
}

struct Scores {
  long gt = 0, tp = 0, fp = 0, fn = 0, idsw = 0;
  double mota = 0, idf1 = 0;
  int gt_ids = 0, tr_ids = 0;
};

inline Scores score_mot(const std::string& gt_path, const std::vector<ResultRow>& res) {
  const std::vector<MotRow> all = read_mot_file(gt_path);
  int last = 0;
  for (const auto& r : all) last = std::max(last, r.frame);
  for (const auto& r : res) last = std::max(last, r.frame);
  std::vector<std::vector<MotRow>> gt(std::size_t(last) + 1), ign(std::size_t(last) + 1);
  for (const MotRow& r : all) {
    const bool mot17 = r.columns == 9;
    if (!mot17 || (r.conf != 0 && int(r.c8) == 1)) gt[std::size_t(r.frame)].push_back(r);
    else if (int(r.c8) == 2 || int(r.c8) == 7 || int(r.c8) == 8 || int(r.c8) == 12) ign[std::size_t(r.frame)].push_back(r);
  }
  std::vector<std::vector<ResultRow>> tr(std::size_t(last) + 1);
  for (const ResultRow& r : res) tr[std::size_t(r.frame)].push_back(r);

  Scores s;
  std::map<int, int> last_match;                 // gt id -> track id of its last match
  std::map<std::pair<int, int>, long> overlaps;  // (gt id, track id) -> frames with IoU >= 0.5
  std::set<int> gt_ids, tr_ids;
  std::map<int, long> gt_count, tr_count;
  AssignmentSolver solver;
  for (int f = 1; f <= last; ++f) {
    auto& g = gt[std::size_t(f)];
    auto& t = tr[std::size_t(f)];
    // Drop results that match a distractor (jointly with the real gt, as the devkit).
    if (!ign[std::size_t(f)].empty() && !t.empty()) {
      std::vector<MotRow> both = g;
      both.insert(both.end(), ign[std::size_t(f)].begin(), ign[std::size_t(f)].end());
      CostMatrix m(both.size(), t.size());
      for (std::size_t i = 0; i < both.size(); ++i)
        for (std::size_t j = 0; j < t.size(); ++j) {
          const double o = iou(both[i].box, t[j].box);
          m.at(i, j) = o >= 0.5 ? 1 - o : CostMatrix::kForbidden;
        }
      const auto& a = solver.solve(m);
      std::vector<char> drop(t.size(), 0);
      for (std::size_t i = g.size(); i < both.size(); ++i)
        if (a[i] >= 0) drop[std::size_t(a[i])] = 1;
      std::vector<ResultRow> kept;
      for (std::size_t j = 0; j < t.size(); ++j)
        if (!drop[j]) kept.push_back(t[j]);
      t = kept;
    }
    for (const auto& r : g) gt_ids.insert(r.id), ++gt_count[r.id];
    for (const auto& r : t) tr_ids.insert(r.id), ++tr_count[r.id];
    s.gt += long(g.size());
    // CLEAR MOT: prefer continuing last frame's pairs (cost bonus), then min 1 - IoU.
    CostMatrix m(g.size(), t.size());
    for (std::size_t i = 0; i < g.size(); ++i)
      for (std::size_t j = 0; j < t.size(); ++j) {
        const double o = iou(g[i].box, t[j].box);
        if (o >= 0.5) ++overlaps[{g[i].id, t[j].id}];
        auto it = last_match.find(g[i].id);
        const bool cont = it != last_match.end() && it->second == t[j].id;
        m.at(i, j) = o >= 0.5 ? (cont ? 0.0 : 1000.0) + (1 - o) : CostMatrix::kForbidden;
      }
    const auto& a = solver.solve(m);
    long matched = 0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      if (a[i] < 0) continue;
      ++matched;
      const int tid = t[std::size_t(a[i])].id;
      auto it = last_match.find(g[i].id);
      if (it != last_match.end() && it->second != tid) ++s.idsw;
      last_match[g[i].id] = tid;
    }
    s.tp += matched;
    s.fn += long(g.size()) - matched;
    s.fp += long(t.size()) - matched;
  }
  s.mota = s.gt ? 1.0 - double(s.fn + s.fp + s.idsw) / double(s.gt) : 0.0;
  // IDF1: the one-to-one gt-id <-> track-id matching with most overlapping frames.
  std::vector<int> gi(gt_ids.begin(), gt_ids.end()), ti(tr_ids.begin(), tr_ids.end());
  CostMatrix m(gi.size(), ti.size(), 0.0);
  for (const auto& [k, n] : overlaps) {
    const auto r = std::lower_bound(gi.begin(), gi.end(), k.first) - gi.begin();
    const auto c = std::lower_bound(ti.begin(), ti.end(), k.second) - ti.begin();
    m.at(std::size_t(r), std::size_t(c)) = -double(n);
  }
  const auto& a = solver.solve(m);
  double idtp = 0;
  for (std::size_t i = 0; i < gi.size(); ++i)
    if (a[i] >= 0) idtp -= m.at(i, std::size_t(a[i]));
  long ngt = 0, ntr = 0;
  for (auto& [k, n] : gt_count) ngt += n;
  for (auto& [k, n] : tr_count) ntr += n;
  s.idf1 = ngt + ntr ? 2 * idtp / double(ngt + ntr) : 0.0;
  s.gt_ids = int(gi.size());
  s.tr_ids = int(ti.size());
  return s;
}

}  // namespace cuetrack::motcheck
