// The MOTChallenge evaluator: CLEAR MOT (MOTA, MOTP, IDSW, Frag, MT/PT/ML),
// the identity measures (IDF1, IDP, IDR) and HOTA (HOTA, DetA, AssA, LocA),
// computed exactly as the official tools do:
//   * CLEAR MOT as the MOTChallenge devkit (and py-motmetrics): a pair of
//     boxes may match when IoU >= 0.5; a gt/result correspondence from the
//     previous frame is kept while still valid, the rest is matched by a
//     Hungarian assignment (most pairs, then least total 1-IoU);
//   * IDF1 as Ristani et al.: one global min-cost bipartite matching of
//     gt ids to result ids;
//   * HOTA as TrackEval: per-frame matching on the similarity score
//     (global alignment * IoU), 19 thresholds alpha = 0.05..0.95, averaged.
// See docs/evaluator.md for every rule and decision.
//
// Usage: evaluate() one sequence from parsed rows, summarize() its counts,
// or add the counts of several sequences and summarize() the sum: counts
// are additive, so combined figures follow the official combination rules
// (sum the counts, never average the per-sequence scores).
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "core/mot_format.h"

namespace cuetrack {

// Which ground-truth rule set applies.
//   Mot15: gt rows whose conf column (7, truncated to int) is 0 are
//          ignored, every other row is scored; no distractor step, so a
//          result box on an ignored row is a false positive.
//   Mot17: gt rows with consider flag (column 7) 0 are ignored and only
//          class 1 (column 8) is scored; result boxes matched (IoU >= 0.5,
//          per-frame Hungarian over all gt boxes) to gt of a distractor
//          class 2, 7, 8 or 12 are dropped before scoring.
//   Mot20: as Mot17, and class 6 (non-MOT vehicle) is a distractor too.
enum class EvalRules { Mot15, Mot17, Mot20 };

const char* rules_name(EvalRules r);  // "mot15", "mot17", "mot20"

// Picks the rules from the gt itself: 9-column rows (consider, class,
// visibility) => Mot17, or Mot20 when `gt_name` contains "MOT20"; anything
// else (10 columns with world coordinates, 6-8 columns) => Mot15.
EvalRules detect_rules(const std::vector<MotRow>& gt, std::string_view gt_name);

inline constexpr int kHotaAlphas = 19;
// The HOTA localisation thresholds, computed as numpy.arange(0.05, 0.99, 0.05).
inline double hota_alpha(int a) { return 0.05 + a * 0.05; }

// Additive per-sequence tallies; every metric is a function of these.
struct EvalCounts {
  long long frames = 0;        // frames spanned (1 .. last frame of gt or result)
  long long gt_boxes = 0;      // scored gt boxes
  long long res_boxes = 0;     // result boxes after preprocessing
  long long res_dropped = 0;   // result boxes dropped as matched to distractors
  long long gt_ids = 0;        // distinct scored gt ids
  long long res_ids = 0;       // distinct result ids after preprocessing
  // CLEAR MOT
  long long tp = 0, fp = 0, fn = 0, idsw = 0, frag = 0;
  long long mt = 0, pt = 0, ml = 0;
  double iou_sum = 0;  // sum of IoU over CLEAR matches (MOTP numerator)
  // Identity
  long long idtp = 0, idfp = 0, idfn = 0;
  // HOTA, one entry per alpha. ass_*_sum hold the numerators that TrackEval
  // divides by HOTA_TP (its AssA * HOTA_TP), loc_sum the summed similarity.
  std::array<double, kHotaAlphas> hota_tp{}, hota_fn{}, hota_fp{};
  std::array<double, kHotaAlphas> ass_a_sum{}, ass_re_sum{}, ass_pr_sum{}, loc_sum{};

  EvalCounts& operator+=(const EvalCounts& o);
};

// Ratios are fractions (0..1), not percent. Empty denominators follow
// TrackEval (max(1, denominator)): e.g. Recall of an empty gt is 0, MOTA of an
// empty gt is -FP, LocA with no match is 1.
struct EvalMetrics {
  double mota = 0, motp = 0;  // motp: mean IoU of the matches (devkit's, not 1-IoU)
  double idf1 = 0, idp = 0, idr = 0;
  double recall = 0, precision = 0;
  double hota = 0, deta = 0, assa = 0, loca = 0;
  double detre = 0, detpr = 0, assre = 0, asspr = 0;
  std::array<double, kHotaAlphas> hota_per_alpha{};
  long long gt_ids = 0, mt = 0, pt = 0, ml = 0;
  long long fp = 0, fn = 0, idsw = 0, frag = 0, tp = 0;
  long long gt_boxes = 0, res_boxes = 0, res_dropped = 0, frames = 0;
};

EvalMetrics summarize(const EvalCounts& c);

// Scores one sequence. `gt` and `res` are the rows of gt.txt and of the
// result file in any order; `gt_name`/`res_name` name them in errors.
// Throws InputError (naming file and lines) when an id appears twice in one
// frame of either file, which makes the matching ill-defined.
EvalCounts evaluate_counts(const std::vector<MotRow>& gt, const std::vector<MotRow>& res, EvalRules rules,
                           const std::string& gt_name = "gt", const std::string& res_name = "result");

struct SequenceEval {
  std::string name;
  EvalRules rules = EvalRules::Mot15;
  EvalCounts counts;
  EvalMetrics metrics;
};

// evaluate_counts + summarize, labelled with the sequence name.
SequenceEval evaluate(const std::string& name, const std::vector<MotRow>& gt, const std::vector<MotRow>& res,
                      EvalRules rules, const std::string& gt_name = "gt", const std::string& res_name = "result");

// The combined figures over sequences: counts summed, then summarized.
EvalMetrics combine(const std::vector<SequenceEval>& seqs);

}  // namespace cuetrack
