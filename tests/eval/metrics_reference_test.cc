// Reproduces every value of /work/shared/data/metrics-reference/README.md,
// to the digits given there: the MOTChallenge devkit table (one decimal of
// percent), py-motmetrics' 1e-3 assertions, TrackEval's HOTA table (three
// decimals of percent) and EvalDeT/TrackEval on MOT20-01.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/mot_format.h"
#include "eval/metrics.h"

using namespace cuetrack;

namespace {

const std::string kRef = std::string(CUETRACK_SHARED_DIR) + "/data/metrics-reference";

bool have(const std::string& p) { return std::filesystem::exists(p); }

#define REQUIRE_REF(path) \
  if (!have(path)) GTEST_SKIP() << "reference data not found: " << (path) << " (set CUETRACK_SHARED_DIR)"

SequenceEval tud(const std::string& seq) {
  const std::string dir = kRef + "/TUD/" + seq;
  auto gt = read_mot_file(dir + "/gt.txt");
  auto res = read_mot_file(dir + "/test.txt");
  EXPECT_EQ(detect_rules(gt, dir + "/gt.txt"), EvalRules::Mot15);
  return evaluate(seq, gt, res, EvalRules::Mot15, dir + "/gt.txt", dir + "/test.txt");
}

// Value v rounded to `decimals` decimals equals the printed reference.
::testing::AssertionResult Rounds(double v, double ref, int decimals) {
  const double s = std::pow(10.0, decimals);
  if (std::llround(v * s) == std::llround(ref * s)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << v << " does not round to " << ref << " at " << decimals << " decimals";
}

struct Devkit {
  double idf1, idp, idr, rcll, prcn;
  long long gt, mt, pt, ml, fp, fn, ids, fm;
  double mota, motp;
};

void expect_devkit(const EvalMetrics& m, const Devkit& d) {
  EXPECT_TRUE(Rounds(100 * m.idf1, d.idf1, 1));
  EXPECT_TRUE(Rounds(100 * m.idp, d.idp, 1));
  EXPECT_TRUE(Rounds(100 * m.idr, d.idr, 1));
  EXPECT_TRUE(Rounds(100 * m.recall, d.rcll, 1));
  EXPECT_TRUE(Rounds(100 * m.precision, d.prcn, 1));
  EXPECT_EQ(m.gt_ids, d.gt);
  EXPECT_EQ(m.mt, d.mt);
  EXPECT_EQ(m.pt, d.pt);
  EXPECT_EQ(m.ml, d.ml);
  EXPECT_EQ(m.fp, d.fp);
  EXPECT_EQ(m.fn, d.fn);
  EXPECT_EQ(m.idsw, d.ids);
  EXPECT_EQ(m.frag, d.fm);
  EXPECT_TRUE(Rounds(100 * m.mota, d.mota, 1));
  EXPECT_TRUE(Rounds(100 * m.motp, d.motp, 1));
}

struct Motmetrics {
  double idf1, idp, idr, recall, precision, mota, motp_dist;
};

void expect_motmetrics(const EvalMetrics& m, const Motmetrics& r) {
  // py-motmetrics asserts with atol 1e-3; we hold ourselves to 1e-6, the
  // digits printed in the reference.
  EXPECT_NEAR(m.idf1, r.idf1, 1e-6);
  EXPECT_NEAR(m.idp, r.idp, 1e-6);
  EXPECT_NEAR(m.idr, r.idr, 1e-6);
  EXPECT_NEAR(m.recall, r.recall, 1e-6);
  EXPECT_NEAR(m.precision, r.precision, 1e-6);
  EXPECT_NEAR(m.mota, r.mota, 1e-6);
  EXPECT_NEAR(1.0 - m.motp, r.motp_dist, 1e-6);  // its motp is mean 1-IoU
}

void expect_hota(const EvalMetrics& m, double hota, double deta, double assa, double loca) {
  EXPECT_TRUE(Rounds(100 * m.hota, hota, 3));
  EXPECT_TRUE(Rounds(100 * m.deta, deta, 3));
  EXPECT_TRUE(Rounds(100 * m.assa, assa, 3));
  EXPECT_TRUE(Rounds(100 * m.loca, loca, 3));
}

struct Hota {
  double hota, deta, assa, loca;
};

// A TUD sequence's test.txt scored against its gt.txt gives the three references' values.
void expect_tud(const std::string& seq, const Devkit& d, const Motmetrics& r, const Hota& h) {
  SCOPED_TRACE(seq);
  const EvalMetrics m = tud(seq).metrics;
  expect_devkit(m, d);
  expect_motmetrics(m, r);
  expect_hota(m, h.hota, h.deta, h.assa, h.loca);
}

}  // namespace

TEST(EvalReference, TudCampus) {
  REQUIRE_REF(kRef + "/TUD/TUD-Campus/gt.txt");
  expect_tud("TUD-Campus", {55.8, 73.0, 45.1, 58.2, 94.1, 8, 1, 6, 1, 13, 150, 7, 7, 52.6, 72.3},
             {0.557659, 0.729730, 0.451253, 0.582173, 0.941441, 0.526462, 0.277201}, {39.140, 41.805, 36.912, 77.005});
}

TEST(EvalReference, TudStadtmitte) {
  REQUIRE_REF(kRef + "/TUD/TUD-Stadtmitte/gt.txt");
  expect_tud("TUD-Stadtmitte", {64.5, 82.0, 53.1, 60.9, 94.0, 10, 5, 4, 1, 45, 452, 7, 6, 56.4, 65.4},
             {0.644619, 0.819760, 0.531142, 0.608997, 0.939920, 0.564014, 0.345904}, {39.785, 39.227, 40.884, 73.752});
}

TEST(EvalReference, TudBothCombined) {
  REQUIRE_REF(kRef + "/TUD/TUD-Stadtmitte/gt.txt");
  const auto m = combine({tud("TUD-Campus"), tud("TUD-Stadtmitte")});
  expect_motmetrics(m, {0.624296, 0.799176, 0.512211, 0.602640, 0.940268, 0.555116, 0.330177});
  EXPECT_EQ(m.gt_ids, 18);
  EXPECT_EQ(m.mt, 6);
  EXPECT_EQ(m.pt, 10);
  EXPECT_EQ(m.ml, 2);
  EXPECT_EQ(m.fp, 58);
  EXPECT_EQ(m.fn, 602);
  EXPECT_EQ(m.idsw, 14);
  EXPECT_EQ(m.frag, 13);
  expect_hota(m, 39.996, 39.768, 41.245, 73.248);
}

// MOT15 ground truth with rows marked 0 in the conf column: TrackEval
// (benchmark MOT15) drops them before matching, with no distractor step.
TEST(EvalReference, TudCampusZeroMarkedRowsAreNotScored) {
  REQUIRE_REF(kRef + "/TUD/TUD-Campus-zero-marked/gt.txt");
  const auto s = tud("TUD-Campus-zero-marked");
  const EvalMetrics& m = s.metrics;
  EXPECT_EQ(m.gt_boxes, 338);
  EXPECT_EQ(m.tp, 193);
  EXPECT_EQ(m.fp, 29);
  EXPECT_EQ(m.fn, 145);
  EXPECT_EQ(m.idsw, 5);
  EXPECT_EQ(m.frag, 6);
  EXPECT_EQ(m.mt, 1);
  EXPECT_EQ(m.pt, 6);
  EXPECT_EQ(m.ml, 1);
  EXPECT_TRUE(Rounds(100 * m.mota, 47.041, 3));
  EXPECT_TRUE(Rounds(100 * m.motp, 72.580, 3));
  EXPECT_TRUE(Rounds(100 * m.idf1, 57.500, 3));
  EXPECT_TRUE(Rounds(100 * m.idp, 72.523, 3));
  EXPECT_TRUE(Rounds(100 * m.idr, 47.633, 3));
  expect_hota(m, 39.769, 41.485, 38.502, 76.385);
}

// The MOT15 sequences of the data set are recognised as MOT15 by --rules
// auto, so their zero-marked rows (if any) are dropped.
TEST(EvalReference, AutoRulesPickMot15ForMot15Sequences) {
  const std::string mot = std::string(CUETRACK_SHARED_DIR) + "/data/mot";
  int seen = 0;
  for (const char* seq : {"TUD-Campus", "TUD-Stadtmitte", "PETS09-S3MF1"}) {
    const std::string p = mot + "/" + seq + "/gt/gt.txt";
    if (!have(p)) continue;
    EXPECT_EQ(detect_rules(read_mot_file(p), p), EvalRules::Mot15) << p;
    ++seen;
  }
  if (seen == 0) GTEST_SKIP() << "no MOT15 sequence under " << mot;
  const std::string z = kRef + "/TUD/TUD-Campus-zero-marked/gt.txt";
  REQUIRE_REF(z);
  EXPECT_EQ(detect_rules(read_mot_file(z), z), EvalRules::Mot15);
}

TEST(EvalReference, Mot20_01WithMot20Preprocessing) {
  const std::string gtp = kRef + "/MOT20-01/MOT20-01_gt.csv", resp = kRef + "/MOT20-01/MOT20-01_MPNTrack_hyp.csv";
  REQUIRE_REF(gtp);
  const auto gt = read_mot_file(gtp);
  const auto res = read_mot_file(resp);
  ASSERT_EQ(detect_rules(gt, gtp), EvalRules::Mot20);
  const auto m = evaluate("MOT20-01", gt, res, EvalRules::Mot20, gtp, resp).metrics;
  // EvalDeT, 3 decimals.
  EXPECT_TRUE(Rounds(m.mota, 0.659, 3));
  EXPECT_TRUE(Rounds(100 * m.motp, 83.3, 1));
  EXPECT_EQ(m.fp, 391);
  EXPECT_EQ(m.fn, 6338);
  EXPECT_EQ(m.idsw, 53);
  EXPECT_TRUE(Rounds(m.idp, 0.822, 3));
  EXPECT_TRUE(Rounds(m.idr, 0.576, 3));
  EXPECT_TRUE(Rounds(m.idf1, 0.677, 3));
  // TrackEval, 4 decimals.
  EXPECT_TRUE(Rounds(m.hota, 0.5468, 4));
  EXPECT_TRUE(Rounds(m.deta, 0.5546, 4));
  EXPECT_TRUE(Rounds(m.assa, 0.5411, 4));
  EXPECT_TRUE(Rounds(m.loca, 0.8505, 4));
}
