// Small constructed cases whose every figure can be worked out by hand.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "tests/support/sanitizer.h"
#include "core/error.h"
#include "core/mot_format.h"
#include "eval/metrics.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;

namespace {

MotRow row(int frame, int id, double x, double y, double w, double h) {
  MotRow r;
  r.frame = frame;
  r.id = id;
  r.box = Box{x, y, w, h};
  r.columns = 10;
  return r;
}

// A MOT17-style gt row: consider flag and class.
MotRow gt17(int frame, int id, double x, double y, double w, double h, int consider, int cls) {
  MotRow r = row(frame, id, x, y, w, h);
  r.conf = consider;
  r.c8 = cls;
  r.c9 = 1.0;
  r.columns = 9;
  return r;
}

EvalMetrics run(const std::vector<MotRow>& gt, const std::vector<MotRow>& res, EvalRules rules = EvalRules::Mot15) {
  return evaluate("t", gt, res, rules).metrics;
}

}  // namespace

TEST(EvalUnit, PerfectTrackingScoresOne) {
  std::vector<MotRow> gt;
  for (int f = 1; f <= 3; ++f) gt.push_back(row(f, 1, 10, 10, 50, 100)), gt.push_back(row(f, 2, 200, 10, 50, 100));
  std::vector<MotRow> res = gt;
  for (auto& r : res) r.id += 40;  // ids need not agree, only be consistent
  const auto m = run(gt, res);
  EXPECT_DOUBLE_EQ(m.mota, 1.0);
  EXPECT_DOUBLE_EQ(m.motp, 1.0);
  EXPECT_DOUBLE_EQ(m.idf1, 1.0);
  EXPECT_DOUBLE_EQ(m.hota, 1.0);
  EXPECT_DOUBLE_EQ(m.deta, 1.0);
  EXPECT_DOUBLE_EQ(m.assa, 1.0);
  EXPECT_DOUBLE_EQ(m.loca, 1.0);
  EXPECT_EQ(m.mt, 2);
  EXPECT_EQ(m.gt_ids, 2);
  EXPECT_EQ(m.tp, 6);
  EXPECT_EQ(m.fp + m.fn + m.idsw + m.frag, 0);
}

TEST(EvalUnit, IdSwitchCountsOnceAndHalvesIdentityAndAssociation) {
  std::vector<MotRow> gt, res;
  for (int f = 1; f <= 4; ++f) {
    gt.push_back(row(f, 1, 0, 0, 10, 10));
    res.push_back(row(f, f <= 2 ? 10 : 11, 0, 0, 10, 10));
  }
  const auto m = run(gt, res);
  EXPECT_EQ(m.idsw, 1);
  EXPECT_EQ(m.frag, 0);
  EXPECT_DOUBLE_EQ(m.mota, 0.75);  // 1 - 1/4
  EXPECT_DOUBLE_EQ(m.idf1, 0.5);   // IDTP 2 of 4 + 4
  EXPECT_DOUBLE_EQ(m.deta, 1.0);
  // Each pair: 2 matches, Jaccard 2 / (4 + 2 - 2) = 0.5.
  EXPECT_DOUBLE_EQ(m.assa, 0.5);
  EXPECT_NEAR(m.hota, std::sqrt(0.5), 1e-12);
  EXPECT_EQ(m.mt, 1);
}

TEST(EvalUnit, SwitchBackToAnEarlierIdCountsAgain) {
  // a, b, a: two switches (the devkit compares with the last match).
  std::vector<MotRow> gt, res;
  const int ids[] = {5, 6, 5};
  for (int f = 1; f <= 3; ++f) gt.push_back(row(f, 1, 0, 0, 10, 10)), res.push_back(row(f, ids[f - 1], 0, 0, 10, 10));
  EXPECT_EQ(run(gt, res).idsw, 2);
}

TEST(EvalUnit, FragmentationWhenTrackingResumesAfterAMiss) {
  std::vector<MotRow> gt, res;
  for (int f = 1; f <= 5; ++f) {
    gt.push_back(row(f, 1, 0, 0, 10, 10));
    if (f != 3) res.push_back(row(f, 7, 0, 0, 10, 10));
  }
  const auto m = run(gt, res);
  EXPECT_EQ(m.frag, 1);
  EXPECT_EQ(m.idsw, 0);
  EXPECT_EQ(m.fn, 1);
  EXPECT_EQ(m.mt, 1);  // 4 of 5 frames: exactly 80 %
  EXPECT_DOUBLE_EQ(m.mota, 0.8);
}

TEST(EvalUnit, GapInTheGroundTruthAlsoFragments) {
  // The devkit scans every frame between the first and last tracked one; a
  // frame where the object is absent breaks the tracked run too.
  std::vector<MotRow> gt, res;
  for (int f : {1, 2, 4, 5}) gt.push_back(row(f, 1, 0, 0, 10, 10)), res.push_back(row(f, 7, 0, 0, 10, 10));
  const auto m = run(gt, res);
  EXPECT_EQ(m.frag, 1);
  EXPECT_EQ(m.idsw, 0);
  EXPECT_EQ(m.fn, 0);
}

TEST(EvalUnit, PreviousCorrespondenceIsKeptOverABetterOverlap) {
  // Frame 1: result 1 on gt 1. Frame 2: result 1 still overlaps gt 1 at
  // IoU 0.6 while result 2 overlaps it perfectly: the pair is kept (no
  // switch) and result 2 is a false positive.
  std::vector<MotRow> gt = {row(1, 1, 0, 0, 100, 100), row(2, 1, 0, 0, 100, 100)};
  std::vector<MotRow> res = {row(1, 1, 0, 0, 100, 100), row(2, 1, 0, 0, 100, 60), row(2, 2, 0, 0, 100, 100)};
  const auto m = run(gt, res);
  EXPECT_EQ(m.idsw, 0);
  EXPECT_EQ(m.fp, 1);
  EXPECT_EQ(m.tp, 2);
  EXPECT_DOUBLE_EQ(m.motp, 0.8);  // (1 + 0.6) / 2
}

TEST(EvalUnit, HungarianIsNotGreedy) {
  // gt A overlaps r1 (IoU 1) and r2 (0.55); gt B overlaps only r1 (0.67).
  // Greedy best-first would take A-r1 and leave B and r2 unmatched.
  std::vector<MotRow> gt = {row(1, 1, 0, 0, 100, 100), row(1, 2, 0, 20, 100, 100)};
  std::vector<MotRow> res = {row(1, 1, 0, 0, 100, 100), row(1, 2, 0, 0, 100, 55)};
  const auto m = run(gt, res);
  EXPECT_EQ(m.tp, 2);
  EXPECT_EQ(m.fp + m.fn, 0);
}

TEST(EvalUnit, MatchThresholdIsIouAtLeastHalf) {
  std::vector<MotRow> gt = {row(1, 1, 0, 0, 10, 10), row(2, 1, 0, 0, 10, 10)};
  std::vector<MotRow> res = {row(1, 1, 0, 0, 10, 20), row(2, 1, 0, 0, 10, 21)};  // IoU 0.5, then 100/210
  const auto m = run(gt, res);
  EXPECT_EQ(m.tp, 1);
  EXPECT_EQ(m.fn, 1);
  EXPECT_EQ(m.fp, 1);
  EXPECT_DOUBLE_EQ(m.idf1, 0.5);
}

TEST(EvalUnit, HotaAveragesOverAlpha) {
  // One frame, IoU 0.62: matched at the 12 alphas 0.05 .. 0.60 only.
  const auto m = run({row(1, 1, 0, 0, 100, 100)}, {row(1, 3, 0, 0, 100, 62)});
  EXPECT_NEAR(m.deta, 12.0 / 19, 1e-12);
  EXPECT_NEAR(m.assa, 12.0 / 19, 1e-12);
  EXPECT_NEAR(m.hota, 12.0 / 19, 1e-12);
  EXPECT_NEAR(m.loca, (12 * 0.62 + 7 * 1.0) / 19, 1e-12);  // no match: LocA 1 (TrackEval)
  for (int a = 0; a < kHotaAlphas; ++a) EXPECT_DOUBLE_EQ(m.hota_per_alpha[std::size_t(a)], a < 12 ? 1.0 : 0.0) << a;
  EXPECT_DOUBLE_EQ(m.motp, 0.62);
}

TEST(EvalUnit, HotaUsesGlobalAlignmentToPickMatches) {
  // Two overlapping gt (1, 2) and results (a, b) over 3 frames. In frames
  // 1-2 the pairing 1-a, 2-b is clear; in frame 3 both results overlap
  // gt 1 about equally, and the alignment score picks 1-a over 1-b.
  std::vector<MotRow> gt, res;
  for (int f = 1; f <= 2; ++f) {
    gt.push_back(row(f, 1, 0, 0, 100, 100)), gt.push_back(row(f, 2, 300, 0, 100, 100));
    res.push_back(row(f, 10, 0, 0, 100, 100)), res.push_back(row(f, 20, 300, 0, 100, 100));
  }
  gt.push_back(row(3, 1, 0, 0, 100, 100));
  res.push_back(row(3, 10, 0, 0, 100, 80));  // IoU 0.80
  res.push_back(row(3, 20, 0, 0, 100, 81));  // IoU 0.81, higher but a different track
  const auto m = run(gt, res);
  // At alpha 0.05: 5 matches, 1 FP. Association: 1-a has 3 matches, Jaccard
  // 3 / (3 + 3 - 3) = 1; 2-b has 2, Jaccard 2 / (2 + 3 - 2); AssA = 13/15.
  // (Picking 1-b in frame 3 would give AssA = 0.5067.)
  EXPECT_NEAR(m.hota_per_alpha[0], std::sqrt((5.0 / 6.0) * (13.0 / 15.0)), 1e-12);
  EXPECT_EQ(m.idsw, 0);
}

TEST(EvalUnit, DistractorMatchedResultIsDroppedBeforeScoring) {
  // gt 1 is a pedestrian; gt 2 a static person (class 7, distractor); gt 3
  // a car (class 3, not a distractor, not scored); gt 4 a pedestrian with
  // consider 0. Results on each of the four.
  std::vector<MotRow> gt = {gt17(1, 1, 0, 0, 10, 20, 1, 1), gt17(1, 2, 100, 0, 10, 20, 0, 7),
                            gt17(1, 3, 200, 0, 10, 20, 0, 3), gt17(1, 4, 300, 0, 10, 20, 0, 1)};
  std::vector<MotRow> res = {row(1, 1, 0, 0, 10, 20), row(1, 2, 100, 0, 10, 20), row(1, 3, 200, 0, 10, 20),
                             row(1, 4, 300, 0, 10, 20)};
  ASSERT_EQ(detect_rules(gt, "MOT17-02/gt/gt.txt"), EvalRules::Mot17);
  const auto m = run(gt, res, EvalRules::Mot17);
  EXPECT_EQ(m.gt_boxes, 1);
  EXPECT_EQ(m.res_dropped, 1);
  EXPECT_EQ(m.res_boxes, 3);
  EXPECT_EQ(m.tp, 1);
  EXPECT_EQ(m.fp, 2);  // on the car and on the consider-0 pedestrian
  EXPECT_EQ(m.gt_ids, 1);
  // Under MOT15 rules the zero-marked rows (column 7 = 0) are dropped too,
  // but there is no distractor step: the result on the static person stays
  // and is a false positive, as the other two.
  const auto m15 = run(gt, res, EvalRules::Mot15);
  EXPECT_EQ(m15.gt_boxes, 1);
  EXPECT_EQ(m15.res_dropped, 0);
  EXPECT_EQ(m15.tp, 1);
  EXPECT_EQ(m15.fp, 3);
  // A conf column that truncates to 0 is zero-marked (TrackEval's astype(int)).
  std::vector<MotRow> g2 = {row(1, 1, 0, 0, 10, 20), row(1, 2, 100, 0, 10, 20)};
  g2[1].conf = 0.5;
  EXPECT_EQ(run(g2, res, EvalRules::Mot15).gt_boxes, 1);
}

TEST(EvalUnit, DistractorMatchUsesTheBestAssignmentNotAnyOverlap) {
  // The result overlaps both a pedestrian (IoU 1) and a distractor (IoU
  // 0.5): the assignment pairs it with the pedestrian, so it is kept.
  std::vector<MotRow> gt = {gt17(1, 1, 0, 0, 10, 20, 1, 1), gt17(1, 2, 0, 10, 10, 10, 0, 8)};
  const auto m = run(gt, {row(1, 1, 0, 0, 10, 20)}, EvalRules::Mot17);
  EXPECT_EQ(m.res_dropped, 0);
  EXPECT_EQ(m.tp, 1);
}

TEST(EvalUnit, Mot20AddsNonMotVehicleAsDistractor) {
  std::vector<MotRow> gt = {gt17(1, 1, 0, 0, 10, 20, 1, 1), gt17(1, 2, 100, 0, 10, 20, 0, 6)};
  std::vector<MotRow> res = {row(1, 1, 0, 0, 10, 20), row(1, 2, 100, 0, 10, 20)};
  EXPECT_EQ(detect_rules(gt, "data/MOT20-01/gt/gt.txt"), EvalRules::Mot20);
  EXPECT_EQ(run(gt, res, EvalRules::Mot17).fp, 1);
  const auto m = run(gt, res, EvalRules::Mot20);
  EXPECT_EQ(m.fp, 0);
  EXPECT_EQ(m.res_dropped, 1);
}

TEST(EvalUnit, EmptyResult) {
  std::vector<MotRow> gt = {row(1, 1, 0, 0, 10, 10), row(2, 1, 0, 0, 10, 10), row(2, 2, 50, 0, 10, 10)};
  const auto m = run(gt, {});
  EXPECT_EQ(m.fn, 3);
  EXPECT_EQ(m.fp, 0);
  EXPECT_DOUBLE_EQ(m.mota, 0.0);
  EXPECT_DOUBLE_EQ(m.recall, 0.0);
  EXPECT_DOUBLE_EQ(m.idf1, 0.0);
  EXPECT_DOUBLE_EQ(m.hota, 0.0);
  EXPECT_DOUBLE_EQ(m.loca, 1.0);
  EXPECT_EQ(m.ml, 2);
  EXPECT_EQ(m.gt_ids, 2);
}

TEST(EvalUnit, EmptyGroundTruth) {
  const auto m = run({}, {row(1, 1, 0, 0, 10, 10), row(3, 1, 0, 0, 10, 10)});
  EXPECT_EQ(m.fp, 2);
  EXPECT_EQ(m.fn, 0);
  EXPECT_DOUBLE_EQ(m.mota, -2.0);  // (TP - FP - IDSW) / max(1, GT), as TrackEval
  EXPECT_DOUBLE_EQ(m.precision, 0.0);
  EXPECT_DOUBLE_EQ(m.hota, 0.0);
  EXPECT_EQ(m.gt_ids, 0);
  const auto none = run({}, {});
  EXPECT_DOUBLE_EQ(none.mota, 0.0);
  EXPECT_DOUBLE_EQ(none.hota, 0.0);
  EXPECT_EQ(none.frames, 0);
}

TEST(EvalUnit, DuplicateIdInAFrameIsAnInputErrorNamingTheLines) {
  auto res = parse_mot_text("1,4,0,0,10,10,1\n1,5,0,0,10,10,1\n1,4,20,0,10,10,1\n", "res.txt");
  auto gt = parse_mot_text("1,1,0,0,10,10,1\n", "gt.txt");
  EXPECT_EQ(message_of([&] { evaluate_counts(gt, res, EvalRules::Mot15, "gt.txt", "res.txt"); }),
            "res.txt:3: id 4 occurs twice in frame 1 (also line 1)");
}

TEST(EvalUnit, CombinedSumsCountsNotScores) {
  // Sequence A: 1 gt box, tracked. Sequence B: 3 gt boxes, none tracked.
  auto a = evaluate("a", {row(1, 1, 0, 0, 10, 10)}, {row(1, 1, 0, 0, 10, 10)}, EvalRules::Mot15);
  auto b = evaluate("b", {row(1, 1, 0, 0, 10, 10), row(2, 1, 0, 0, 10, 10), row(3, 1, 0, 0, 10, 10)}, {},
                    EvalRules::Mot15);
  const auto m = combine({a, b});
  EXPECT_DOUBLE_EQ(m.mota, 0.25);  // 1 - 3/4, not the mean 0.5
  EXPECT_DOUBLE_EQ(m.recall, 0.25);
  EXPECT_EQ(m.gt_ids, 2);
  EXPECT_DOUBLE_EQ(m.deta, 0.25);
  EXPECT_DOUBLE_EQ(m.assa, 1.0);  // weighted by HOTA_TP: only A's matches count
  EXPECT_DOUBLE_EQ(m.hota, 0.5);
}

TEST(EvalUnit, RulesDetection) {
  EXPECT_EQ(detect_rules(parse_mot_text("1,1,1,1,5,5,1,-1,-1,-1\n", "x"), "x"), EvalRules::Mot15);
  EXPECT_EQ(detect_rules(parse_mot_text("1,1,1,1,5,5,1,1,0.5\n", "x"), "MOT17-02/gt/gt.txt"), EvalRules::Mot17);
  EXPECT_EQ(detect_rules(parse_mot_text("1,1,1,1,5,5,1,1,0.5\n", "x"), "MOT20-01_gt.csv"), EvalRules::Mot20);
  EXPECT_EQ(detect_rules({}, "MOT20"), EvalRules::Mot15);
  EXPECT_STREQ(rules_name(EvalRules::Mot20), "mot20");
}

// MOT17-04-DPM-sized input (1050 frames, ~45 scored and ~100 gt boxes a
// frame): a result derived from the gt (jittered, ids switched every 60
// frames, every 7th box missing) and the public DPM detections, one id per
// box (the worst case for the identity matching).
TEST(EvalPerf, Mot17_04DpmSizedInputIsFast) {
  const std::string dir = std::string(CUETRACK_SHARED_DIR) + "/data/mot/MOT17-04-DPM";
  if (!std::filesystem::exists(dir + "/gt/gt.txt")) GTEST_SKIP() << "data not found: " << dir;
  const auto gt = read_mot_file(dir + "/gt/gt.txt");
  auto det = read_mot_file(dir + "/det/det.txt");
  std::vector<MotRow> res;
  int k = 0;
  for (const auto& r : gt) {
    if (r.conf == 0 || int(r.c8) != 1 || ++k % 7 == 0) continue;
    MotRow o = r;
    o.id = r.id * 1000 + r.frame / 60;
    o.box.x += (k % 5) - 2;
    o.box.w += (k % 3) - 1;
    o.columns = 10;
    res.push_back(o);
  }
  for (std::size_t i = 0; i < det.size(); ++i) det[i].id = int(i) + 1;

  const auto t0 = std::chrono::steady_clock::now();
  const auto m = evaluate("MOT17-04", gt, res, EvalRules::Mot17).metrics;
  const auto t1 = std::chrono::steady_clock::now();
  const auto d = evaluate("MOT17-04", gt, det, EvalRules::Mot17).metrics;
  const auto t2 = std::chrono::steady_clock::now();
  const double s1 = std::chrono::duration<double>(t1 - t0).count(), s2 = std::chrono::duration<double>(t2 - t1).count();
  std::printf("MOT17-04-DPM: derived result %.3f s, DPM detections as one-box tracks %.3f s\n", s1, s2);
  // Derived result: recall 6/7, one switch per gt id and minute, no FP.
  EXPECT_NEAR(m.recall, 6.0 / 7.0, 0.01);
  EXPECT_EQ(m.fp, 0);
  EXPECT_GT(m.idsw, 83);
  EXPECT_LT(m.idf1, m.recall);
  EXPECT_EQ(d.tp + d.fn, m.gt_boxes);
  EXPECT_LE(d.idf1, 2.0 * double(d.gt_ids) / double(d.gt_boxes + d.res_boxes) + 1e-12);  // one frame per id pair
#ifdef NDEBUG  // "well under a few seconds" on one core of a shared 2-core machine (sanitizers: slower)
  EXPECT_LT(s1, 3.0 * testing_util::kSanitizerSlowdown);
  EXPECT_LT(s2, 3.0 * testing_util::kSanitizerSlowdown);
#endif
}

// MOT20-sized synthetic crowd: 1000 frames x 200 people walking (MOT20-05
// has 3315 frames of up to ~200), 90 % detected with a few pixels of error,
// result ids renewed every 200 frames. Guards the sparse, component-wise
// matching: a dense 200 x 200 Hungarian per frame and step would take
// minutes here.
TEST(EvalPerf, Mot20ScaleCrowdIsFast) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<MotRow> gt, res;
  const int n = 200, frames = 1000;
  std::vector<double> x(n), y(n);
  for (int i = 0; i < n; ++i) x[std::size_t(i)] = u(rng) * 1800, y[std::size_t(i)] = u(rng) * 900;
  for (int f = 1; f <= frames; ++f)
    for (int i = 0; i < n; ++i) {
      x[std::size_t(i)] += u(rng) * 4 - 2;
      y[std::size_t(i)] += u(rng) * 2 - 1;
      gt.push_back(gt17(f, i + 1, x[std::size_t(i)], y[std::size_t(i)], 40, 100, 1, 1));
      if (u(rng) < 0.1) continue;
      MotRow r = row(f, (i + 1) * 100 + f / 200, x[std::size_t(i)] + u(rng) * 10 - 5, y[std::size_t(i)], 40, 100);
      res.push_back(r);
    }
  const auto t0 = std::chrono::steady_clock::now();
  const auto m = run(gt, res, EvalRules::Mot20);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("MOT20-scale crowd (%zu gt, %zu result boxes): %.3f s\n", gt.size(), res.size(), s);
  EXPECT_NEAR(m.recall, 0.9, 0.01);
  EXPECT_GE(m.idsw, 200 * 4);                // every id renewal is a switch
  EXPECT_NEAR(m.idf1, 200.0 / 1000, 0.02);  // each gt keeps one result id for 200 of 1000 frames
#ifdef NDEBUG  // timing is meaningful in optimised builds only
  EXPECT_LT(s, 3.0 * testing_util::kSanitizerSlowdown);
#endif
}
