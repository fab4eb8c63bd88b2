#include "pipeline/scoring/similarity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/error.h"

namespace cuetrack {
namespace {

Target target_at(const Box& predicted, int time_since_update = 1) {
  Target t(4);
  t.id = 1;
  t.predicted = predicted;
  t.time_since_update = time_since_update;
  TargetObservation& o = t.history.push();
  o.box = predicted;
  return t;
}

std::vector<float> unit(std::vector<float> v) {
  double s = 0;
  for (float x : v) s += double(x) * x;
  for (float& x : v) x = float(x / std::sqrt(s));
  return v;
}

TEST(Appearance, IsTheBhattacharyyaCoefficientOfSqrtHistograms) {
  // p = (0.5, 0.5, 0), q = (0.25, 0.25, 0.5): BC = sum sqrt(p q) = 2 * sqrt(0.125).
  const std::vector<float> a{std::sqrt(0.5f), std::sqrt(0.5f), 0.f};
  const std::vector<float> b{0.5f, 0.5f, std::sqrt(0.5f)};
  EXPECT_NEAR(appearance_similarity(a, b), 2 * std::sqrt(0.125), 1e-6);
  EXPECT_NEAR(appearance_similarity(a, a), 1.0, 1e-6);
  EXPECT_DOUBLE_EQ(appearance_similarity(a, {0, 0, 1}), 0.0);
  EXPECT_LT(appearance_similarity(a, {}), 0.0);
  EXPECT_THROW(appearance_similarity(a, {1.f, 0.f}), InputError);
}

TEST(Handcrafted, WithoutFeaturesTheAppearanceTermIsDroppedAndWeightsRenormalised) {
  HandcraftedParams p;
  p.iou_weight = 2.0;
  p.center_weight = 1.0;
  p.appearance_weight = 5.0;  // must not matter without features
  HandcraftedSimilarity sim(p);
  const Target t = target_at(Box{100, 100, 40, 100});
  const Detection d{Box{104, 100, 40, 100}, 1.0, {}};
  const double ov = iou(t.predicted, d.box);
  const double prox = 1.0 - (4.0 / 100.0) / p.gate_max_center_dist;
  EXPECT_NEAR(sim.pair_cost(t, d), 1.0 - (2.0 * ov + 1.0 * prox) / 3.0, 1e-12);

  // A perfect match costs 0, features or not.
  EXPECT_NEAR(sim.pair_cost(t, Detection{t.predicted, 1.0, {}}), 0.0, 1e-12);
  // Features on one side only: still dropped.
  EXPECT_NEAR(sim.pair_cost(t, Detection{d.box, 1.0, unit({1, 1})}), 1.0 - (2.0 * ov + prox) / 3.0, 1e-12);
}

TEST(Handcrafted, WithFeaturesAppearanceIsWeightedIn) {
  HandcraftedParams p;
  p.gate_min_appearance = 0.2;
  HandcraftedSimilarity sim(p);
  Target t = target_at(Box{100, 100, 40, 100});
  t.feature = unit({1, 1, 0});
  const Box db{104, 100, 40, 100};
  const double ov = iou(t.predicted, db), prox = 1.0 - 0.04 / p.gate_max_center_dist;
  const std::vector<float> f = unit({1, 0, 0});
  const double app = appearance_similarity(t.feature, f);
  const double want = 1.0 - (p.iou_weight * ov + p.center_weight * prox + p.appearance_weight * app) /
                                (p.iou_weight + p.center_weight + p.appearance_weight);
  EXPECT_NEAR(sim.pair_cost(t, Detection{db, 1.0, f}), want, 1e-9);
  // Same place, better appearance: cheaper.
  EXPECT_LT(sim.pair_cost(t, Detection{db, 1.0, t.feature}), want);
}

TEST(Handcrafted, GatesForbidFarSmallOrDissimilarDetections) {
  HandcraftedSimilarity sim;  // defaults: min IoU 0.3 or centre within 0.2 h; height ratio 1.6; appearance 0.5
  const Target t = target_at(Box{100, 100, 40, 100});
  // Far away: no overlap, centre 3 heights off.
  EXPECT_EQ(sim.pair_cost(t, Detection{Box{400, 100, 40, 100}, 1, {}}), CostMatrix::kForbidden);
  // Same centre, far smaller: the height ratio gate.
  EXPECT_EQ(sim.pair_cost(t, Detection{Box{115, 130, 10, 40}, 1, {}}), CostMatrix::kForbidden);
  // Unusable detection box.
  EXPECT_EQ(sim.pair_cost(t, Detection{Box{100, 100, 0, 100}, 1, {}}), CostMatrix::kForbidden);
  EXPECT_EQ(sim.pair_cost(t, Detection{Box{NAN, 100, 40, 100}, 1, {}}), CostMatrix::kForbidden);
  // Low IoU (0.25) but the centre is close in relation to the height (0.12 h): passes.
  const Target narrow = target_at(Box{100, 100, 20, 100});
  const Box shifted{112, 100, 20, 100};
  EXPECT_LT(iou(narrow.predicted, shifted), 0.3);
  EXPECT_TRUE(std::isfinite(sim.pair_cost(narrow, Detection{shifted, 1, {}})));
  // Dissimilar appearance blocks an otherwise perfect match.
  Target tf = t;
  tf.feature = unit({1, 0});
  EXPECT_EQ(sim.pair_cost(tf, Detection{t.predicted, 1, unit({0, 1})}), CostMatrix::kForbidden);
  EXPECT_LT(sim.pair_cost(tf, Detection{t.predicted, 1, unit({1, 0.1f})}), 0.01);
}

TEST(Handcrafted, CentreGateWidensForCoastingTargets) {
  HandcraftedSimilarity sim;
  const Box pred{100, 100, 40, 100};
  const Detection far{Box{130, 100, 40, 100}, 1, {}};  // IoU 0.14, centre 0.3 h off
  ASSERT_LT(iou(pred, far.box), 0.3);
  EXPECT_EQ(sim.pair_cost(target_at(pred, 1), far), CostMatrix::kForbidden);
  // After 10 missed frames the gate is 0.2 * (1 + 0.1 * 9) = 0.38 h.
  EXPECT_LT(sim.pair_cost(target_at(pred, 10), far), 1.0);
}

TEST(Handcrafted, ScoreFillsTheWholeMatrix) {
  HandcraftedSimilarity sim;
  const Target a = target_at(Box{0, 0, 40, 100}), b = target_at(Box{300, 0, 40, 100});
  const std::vector<const Target*> ts{&a, &b};
  const std::vector<Detection> ds{{Box{302, 0, 40, 100}, 1, {}}, {Box{1, 0, 40, 100}, 1, {}}, {Box{900, 0, 40, 100}, 1, {}}};
  CostMatrix m;
  sim.score(ts, ds, m);
  ASSERT_EQ(m.rows, 2u);
  ASSERT_EQ(m.cols, 3u);
  for (std::size_t i = 0; i < 2; ++i)
    for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(m.at(i, j), sim.pair_cost(*ts[i], ds[j]));
  EXPECT_TRUE(std::isinf(m.at(0, 0)));
  EXPECT_LT(m.at(0, 1), 0.1);
  EXPECT_LT(m.at(1, 0), 0.1);
  EXPECT_TRUE(std::isinf(m.at(1, 2)));
}

}  // namespace
}  // namespace cuetrack

namespace cuetrack {
namespace {

// score() prunes pairs spatially; it must agree with pair_cost everywhere.
TEST(Handcrafted, PrunedScoreEqualsPairCostOnRandomScenes) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> pos(0, 600), size(5, 150), u01(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    HandcraftedParams p;
    p.gate_max_center_dist = u01(rng);
    p.gate_min_iou = u01(rng) < 0.2 ? 0.0 : u01(rng) * 0.6;
    p.gate_center_growth = u01(rng);
    HandcraftedSimilarity sim(p);
    std::vector<Target> ts(20, Target(2));
    std::vector<const Target*> ptr;
    for (auto& t : ts) {
      const double h = size(rng);
      t.predicted = Box{pos(rng), pos(rng), h * (0.2 + u01(rng)), h};
      t.time_since_update = int(u01(rng) * 10);
      ptr.push_back(&t);
    }
    std::vector<Detection> ds(30);
    for (auto& d : ds) {
      // Some near a target, some anywhere, a few unusable.
      const Box& near = ts[std::size_t(u01(rng) * 19.99)].predicted;
      d.box = u01(rng) < 0.6 ? Box{near.x + (u01(rng) - 0.5) * 40, near.y + (u01(rng) - 0.5) * 40,
                                   near.w * (0.8 + 0.4 * u01(rng)), near.h * (0.8 + 0.4 * u01(rng))}
                             : Box{pos(rng), pos(rng), size(rng) * 0.5, size(rng)};
      if (u01(rng) < 0.05) d.box.w = 0;
    }
    CostMatrix m;
    sim.score(ptr, ds, m);
    int finite = 0;
    for (std::size_t i = 0; i < ts.size(); ++i)
      for (std::size_t j = 0; j < ds.size(); ++j) {
        const double want = sim.pair_cost(ts[i], ds[j]);
        finite += std::isfinite(want);
        ASSERT_EQ(m.at(i, j), want) << "trial " << trial << " pair " << i << "," << j;
      }
    EXPECT_GT(finite, 0);
  }
}

}  // namespace
}  // namespace cuetrack
