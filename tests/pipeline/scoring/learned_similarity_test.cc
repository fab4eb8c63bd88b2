// pipeline/scoring/learned_similarity: the batched and cached
// LearnedSimilarity against the one-pair reference, its inputs (velocities,
// occupancy grids), gating, fallback model, state lifecycle, and parity with
// PyTorch's golden files (models/golden, skipped until they exist).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include <tbb/global_control.h>
#include <random>

#include "core/error.h"
#include "pipeline/association/tracker.h"
#include "pipeline/nn/ctw.h"
#include "pipeline/nn/lstm.h"
#include "pipeline/scoring/learned_model.h"
#include "pipeline/scoring/learned_similarity.h"
#include "tests/pipeline/scoring/learned_fixture.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

using testing::message_of;
using testing::RandomModelSpec;
using testing::Vec;
using testing::rand_vec;
using testing::unit_vec;

// ---------------------------------------------------------------- similarity

// What run_walkers leaves: its targets, and the last frame's detections with the similarity's scores.
struct Scene {
  std::vector<std::unique_ptr<Target>> targets;
  std::vector<const Target*> view;
  std::vector<Detection> dets;
  CostMatrix cost;
};

Detection det_at(double cx, double cy, double h, std::vector<float> f = {}) {
  Detection d;
  d.box = {cx - 0.2 * h, cy - 0.5 * h, 0.4 * h, h};
  d.score = 1;
  d.feature = std::move(f);
  return d;
}

// Runs `frames` frames of people walking right; every target is matched to its own detection,
// except target 2 which is missed at frame 4. Returns the scene after a final score() of frame
// frames + 1.
Scene run_walkers(LearnedSimilarity& sim, int npeople, int frames, int dA, bool features, unsigned seed = 7) {
  Scene sc;
  CostMatrix& cost = sc.cost;
  std::mt19937 rng(seed);
  std::vector<std::vector<float>> looks;
  for (int i = 0; i < npeople; ++i) looks.push_back(unit_vec(rng, std::size_t(dA)));
  std::normal_distribution<double> noise(0, 1.5);
  auto make_dets = [&](int f) {
    std::vector<Detection> d;
    for (int i = 0; i < npeople; ++i) {
      auto look = looks[std::size_t(i)];
      for (auto& x : look) x += 0.05f * float(noise(rng));
      double s = 0;
      for (float x : look) s += double(x) * x;
      for (auto& x : look) x = float(x / std::sqrt(s));
      d.push_back(det_at(100 + 90 * i + 4 * f + noise(rng), 300 + 10 * (i % 3) + noise(rng), 120 + 5 * i,
                         features ? look : std::vector<float>{}));
    }
    return d;
  };
  for (int f = 1; f <= frames; ++f) {
    FramePacket p;
    p.frame = f;
    p.width = 1920;
    p.height = 1080;
    p.detections = make_dets(f);
    sim.begin_frame(p);
    for (auto& t : sc.targets) t->predicted = p.detections[std::size_t(t->id - 1)].box;
    if (!sc.view.empty()) sim.score(sc.view, p.detections, cost);
    if (f == 1) {
      for (int i = 0; i < npeople; ++i) {
        sc.targets.push_back(std::make_unique<Target>(8));
        sc.targets.back()->id = i + 1;
        sc.targets.back()->predicted = p.detections[std::size_t(i)].box;
        sc.view.push_back(sc.targets.back().get());
        sim.on_target_created(*sc.targets.back(), p.detections[std::size_t(i)]);
      }
    } else {
      for (auto& t : sc.targets) sim.on_target_updated(*t, (t->id == 2 && f == 4) ? nullptr : &p.detections[std::size_t(t->id - 1)]);
    }
  }
  FramePacket p;
  p.frame = frames + 1;
  p.width = 1920;
  p.height = 1080;
  p.detections = make_dets(frames + 1);
  sim.begin_frame(p);
  sc.dets = p.detections;
  for (auto& t : sc.targets) t->predicted = sc.dets[std::size_t(t->id - 1)].box;
  sim.score(sc.view, sc.dets, cost);
  return sc;
}

// The parameters of a random model written to `file`, without the pre-filter.
LearnedParams random_model_params(const RandomModelSpec& s, const std::string& file) {
  LearnedParams lp;
  lp.model = testing::write_random_model(s, file);
  lp.prefilter = false;
  return lp;
}

class SimilarityVariants : public ::testing::TestWithParam<std::pair<std::string, std::string>> {};

TEST_P(SimilarityVariants, BatchedCachedScoresEqualTheOnePairReference) {
  RandomModelSpec s;
  s.cues = GetParam().first;
  s.variant = GetParam().second;
  LearnedParams lp = random_model_params(s, "sim_" + s.cues + s.variant + ".ctw");
  lp.min_prob = 0;
  LearnedSimilarity sim(lp);
  const Scene sc = run_walkers(sim, 7, 9, s.dA, s.cues.find('A') != std::string::npos);
  ASSERT_EQ(sc.cost.rows, 7u);
  ASSERT_EQ(sc.cost.cols, 7u);
  const auto& pr = sim.last_probabilities();
  for (std::size_t i = 0; i < 7; ++i)
    for (std::size_t j = 0; j < 7; ++j) {
      const PairInputs in = sim.pair_inputs(sc.view[i]->id, j, sc.dets, s.cues.find('A') != std::string::npos);
      EXPECT_EQ(in.L, 6);
      const float ref = sim.model().forward(in).prob;
      EXPECT_NEAR(pr[i * 7 + j], ref, 2e-6) << i << "," << j;
      EXPECT_NEAR(sc.cost.at(i, j), 1.0 - ref, 2e-6);
    }
}

INSTANTIATE_TEST_SUITE_P(All, SimilarityVariants,
                         ::testing::Values(std::make_pair("AMI", "lstm"), std::make_pair("MI", "lstm"),
                                           std::make_pair("M", "lstm"), std::make_pair("AMI", "fcO"),
                                           std::make_pair("AMI", "fcall")));

TEST(LearnedSimilarity, InputsFollowTheTrainingDefinitions) {
  RandomModelSpec s;
  s.cues = "MI";
  LearnedParams lp;
  lp.model = testing::write_random_model(s, "inputs.ctw");
  lp.fps = 10;
  lp.prefilter = false;
  LearnedSimilarity sim(lp);
  Target t;
  t.id = 5;
  // Frame 1: the target at (100, 200) h 100, a neighbour at (+70, -40) px in a 1500 x 750 image
  // (cells 100 x 50 px: m = floor(0.7 + 3.5) = 4, n = floor(-0.8 + 3.5) = 2 -> index 2*7+4 = 18).
  FramePacket p;
  p.frame = 1;
  p.width = 1500;
  p.height = 750;
  p.detections = {det_at(100, 200, 100), det_at(170, 160, 100), det_at(1000, 600, 100)};
  sim.begin_frame(p);
  sim.on_target_created(t, p.detections[0]);
  // Frame 3 (frame 2 missed): moved by (+20, -10) px, height 80.
  p.frame = 3;
  p.detections = {det_at(120, 190, 80)};
  sim.begin_frame(p);
  sim.on_target_updated(t, &p.detections[0]);
  // Frame 4: candidate at (128, 190).
  p.frame = 4;
  p.detections = {det_at(128, 190, 80), det_at(128 - 2 * 100, 190, 80)};
  sim.begin_frame(p);
  const PairInputs in = sim.pair_inputs(5, 0, p.detections, false);
  ASSERT_EQ(in.L, 2);
  // h_ref = 80 (last history box); step 1 has no earlier observation: 0.
  EXPECT_EQ(in.vel[0], 0.f);
  EXPECT_EQ(in.vel[1], 0.f);
  // step 2: (20, -10) px over 2 frames at 10 fps = 0.2 s -> (20 / (80 * 0.2), -10 / 16) box heights / s.
  EXPECT_NEAR(in.vel[2], std::log1p(1.25), 1e-6);
  EXPECT_NEAR(in.vel[3], -std::log1p(0.625), 1e-6);
  // candidate: (8, 0) px over 0.1 s.
  EXPECT_NEAR(in.cvel[0], std::log1p(1.0), 1e-6);
  EXPECT_EQ(in.cvel[1], 0.f);
  for (int c = 0; c < 49; ++c) EXPECT_EQ(in.grid[std::size_t(c)], c == 18 ? 1.f : 0.f) << c;
  for (int c = 0; c < 49; ++c) EXPECT_EQ(in.grid[std::size_t(49 + c)], 0.f);  // alone at frame 3
  // The other candidate is 2 cells to the left: m = floor(-2 + 3.5) = 1, n = 3.
  for (int c = 0; c < 49; ++c) EXPECT_EQ(in.cgrid[std::size_t(c)], c == 3 * 7 + 1 ? 1.f : 0.f) << c;
}

// The camera's image motion (the MDP's estimate) shifts what the similarity keeps of a target's positions: the
// history velocities stay, the candidate's velocity is measured from the shifted last observation, and a
// target it does not know is ignored.
TEST(LearnedSimilarity, AShiftMovesTheObservationsNotTheirVelocities) {
  RandomModelSpec s;
  s.cues = "MI";
  LearnedParams lp;
  lp.model = testing::write_random_model(s, "shift.ctw");
  lp.fps = 10;
  lp.prefilter = false;
  LearnedSimilarity sim(lp);
  Target t;
  t.id = 5;
  FramePacket p;
  p.width = 1500;
  p.height = 750;
  for (int f = 1; f <= 3; ++f) {
    p.frame = f;
    p.detections = {det_at(100 + 10 * f, 200, 100)};
    sim.begin_frame(p);
    if (f == 1) sim.on_target_created(t, p.detections[0]);
    else sim.on_target_updated(t, &p.detections[0]);
  }
  p.frame = 4;
  p.detections = {det_at(140, 200, 100), det_at(100, 230, 100)};
  sim.begin_frame(p);
  const PairInputs before = sim.pair_inputs(5, 0, p.detections, false);
  sim.on_target_shifted(5, -40, 30);
  sim.on_target_shifted(99, 1000, 1000);  // no such target: nothing
  const PairInputs after = sim.pair_inputs(5, 1, p.detections, false);
  ASSERT_EQ(before.L, after.L);
  for (std::size_t k = 0; k < before.vel.size(); ++k) EXPECT_FLOAT_EQ(after.vel[k], before.vel[k]) << k;
  // (100, 230) from the shifted (130 - 40, 200 + 30) is what (140, 200) was from (130, 200).
  EXPECT_FLOAT_EQ(after.cvel[0], before.cvel[0]);
  EXPECT_FLOAT_EQ(after.cvel[1], before.cvel[1]);
  EXPECT_GT(before.cvel[0], 0.f);
}

TEST(LearnedSimilarity, PrefilterGatesFarPairsAndMinProbForbids) {
  RandomModelSpec s;
  s.cues = "MI";
  LearnedParams lp;
  lp.model = testing::write_random_model(s, "gate.ctw");
  lp.gate_min_iou = 0.3;
  lp.gate_max_center_dist = 0.5;
  lp.min_prob = 0;
  LearnedSimilarity sim(lp);
  const Scene sc = run_walkers(sim, 5, 4, s.dA, false);  // people 90 px apart, heights >= 120
  const auto& pr = sim.last_probabilities();
  for (std::size_t i = 0; i < 5; ++i)
    for (std::size_t j = 0; j < 5; ++j) {
      const bool near = i == j;  // neighbours are 90 px = 0.75 h away: outside the 0.5 h gate, IoU 0
      EXPECT_EQ(std::isfinite(sc.cost.at(i, j)), near) << i << "," << j;
      EXPECT_EQ(std::isnan(pr[i * 5 + j]), !near);
    }
  // min_prob: forbids exactly the pairs below it.
  lp.min_prob = 0.5;
  LearnedSimilarity sim2(lp);
  const Scene sc2 = run_walkers(sim2, 5, 4, s.dA, false);
  for (std::size_t i = 0; i < 5; ++i) {
    const float p = sim2.last_probabilities()[i * 5 + i];
    EXPECT_EQ(std::isfinite(sc2.cost.at(i, i)), p >= 0.5f);
  }
}

TEST(LearnedSimilarity, PairsWithoutFeaturesUseTheModelWithoutAppearance) {
  RandomModelSpec s;
  LearnedParams lp = random_model_params(s, "ami.ctw");
  lp.min_prob = 0;
  {
    LearnedSimilarity sim(lp);
    const std::string msg = message_of([&] { run_walkers(sim, 3, 3, s.dA, false); });
    EXPECT_NE(msg.find("tracker.learned.model_no_appearance"), std::string::npos) << msg;
  }
  RandomModelSpec mi = s;
  mi.cues = "MI";
  mi.seed = 9;
  lp.model_no_appearance = testing::write_random_model(mi, "mi.ctw");
  LearnedSimilarity sim(lp);
  ASSERT_NE(sim.model_no_appearance(), nullptr);
  const Scene sc = run_walkers(sim, 3, 3, s.dA, false);
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) {
      const float ref = sim.model_no_appearance()->forward(sim.pair_inputs(sc.view[i]->id, j, sc.dets, false)).prob;
      EXPECT_NEAR(sim.last_probabilities()[i * 3 + j], ref, 2e-6);
    }
  // A fallback that has A is refused.
  lp.model_no_appearance = lp.model;
  EXPECT_NE(message_of([&] { LearnedSimilarity x(lp); }).find("must be a model without the A cue"), std::string::npos);
}

TEST(LearnedSimilarity, WrongFeatureSizeAndConfigErrors) {
  RandomModelSpec s;
  LearnedParams lp = random_model_params(s, "ami2.ctw");
  LearnedSimilarity sim(lp);
  const std::string msg = message_of([&] { run_walkers(sim, 3, 3, s.dA + 1, true); });
  EXPECT_NE(msg.find("tensor 'A.cand.weight' expects 10-d appearance features, the detections have 11"), std::string::npos)
      << msg;
  // A model found by its cues must hold them (an explicit file is taken as it is).
  const std::string dir = testing::temp_path("cues_dir");
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(lp.model, dir + "/target_MI.ctw", std::filesystem::copy_options::overwrite_existing);
  LearnedParams by_cues;
  by_cues.model_dir = dir;
  by_cues.cues = "MI";
  EXPECT_NE(message_of([&] { LearnedSimilarity x(by_cues); }).find("tracker.learned.cues: 'MI' but"), std::string::npos);
  lp.model = "/nonexistent/target_AMI.ctw";
  EXPECT_NE(message_of([&] { LearnedSimilarity x(lp); }).find("/nonexistent/target_AMI.ctw: cannot open"), std::string::npos);
}

TEST(LearnedSimilarity, StatesFollowTheLifecycleAndMissesKeepTheCache) {
  RandomModelSpec s;
  s.cues = "MI";
  LearnedParams lp = random_model_params(s, "life.ctw");
  lp.min_prob = 0;
  LearnedSimilarity sim(lp);
  Scene sc = run_walkers(sim, 4, 3, s.dA, false);
  EXPECT_EQ(sim.live_states(), 4u);
  // Target 2 was missed at frame 4 (history: frames 1, 2, 3... of 3 frames total it was matched at 2, 3).
  const PairInputs in = sim.pair_inputs(2, 1, sc.dets, false);
  EXPECT_EQ(in.L, 3);
  sim.on_target_removed(2);
  sim.on_target_removed(2);  // twice: harmless
  EXPECT_EQ(sim.live_states(), 3u);
  EXPECT_THROW(sim.pair_inputs(2, 1, sc.dets, false), InputError);
  EXPECT_THROW(sim.score(sc.view, sc.dets, sc.cost), InputError);  // target 2 has no state any more
}

TEST(LearnedSimilarity, ParallelEqualsSerial) {
  RandomModelSpec s;
  LearnedParams lp = random_model_params(s, "par.ctw");
  lp.min_prob = 0;
  std::vector<float> a, b;
  for (int threads : {1, 2}) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    LearnedSimilarity sim(lp);
    run_walkers(sim, 12, 8, s.dA, true);
    (threads == 1 ? a : b) = sim.last_probabilities();
  }
  EXPECT_EQ(a, b);
}

// ---------------------------------------------------------------- tracker

TEST(LearnedTracker, ConfigSelectsTheModelFiles) {
  TrackerConfig c;
  c.similarity = "learned";
  c.learned.model_dir = "/m";
  EXPECT_EQ(learned_model_path(c), "/m/target_AMI.ctw");
  c.learned.cues = "MI";
  c.learned.variant = "fcO";
  EXPECT_EQ(learned_model_path(c), "/m/target_MI_fcO.ctw");
  c.learned.model = "/x.ctw";
  EXPECT_EQ(learned_model_path(c), "/x.ctw");
  c = TrackerConfig{};
  c.similarity = "learned";
  c.learned.cues = "AX";
  EXPECT_NE(message_of([&] { validate(c); }).find("tracker.learned.cues"), std::string::npos);
  c.learned.cues = "AMI";
  c.learned.variant = "gru";
  EXPECT_NE(message_of([&] { validate(c); }).find("tracker.learned.variant"), std::string::npos);
  c.learned.variant = "lstm";
  c.learned.fps = -1;
  EXPECT_NE(message_of([&] { validate(c); }).find("tracker.learned.fps"), std::string::npos);
  c.learned.fps = 0;  // the source's rate
  EXPECT_NO_THROW(validate(c));
  c.learned.fps = 25;
  c.learned.min_prob = 2;
  EXPECT_NE(message_of([&] { validate(c); }).find("tracker.learned.min_prob"), std::string::npos);
  c.learned.min_prob = 0.3;
  c.learned.model_dir = "/nonexistent";
  EXPECT_NE(message_of([&] { make_tracker(c); }).find("/nonexistent/target_AMI.ctw: cannot open"), std::string::npos);
}

TEST(LearnedTracker, TracksWalkersWithoutPixelsThroughTheFallbackModel) {
  const std::string dir = testing::temp_path("models");
  std::filesystem::create_directories(dir);
  RandomModelSpec s;
  s.dA = 8;
  CtwFile::save(dir + "/target_AMI.ctw", testing::random_model_tensors(s));
  s.cues = "MI";
  CtwFile::save(dir + "/target_MI.ctw", testing::random_model_tensors(s));
  TrackerConfig c;
  c.similarity = "learned";
  c.learned.model_dir = dir;
  c.learned.min_prob = 0;  // random weights: accept any pair inside the gate
  EXPECT_EQ(learned_model_no_appearance_path(c), dir + "/target_MI.ctw");
  auto tr = make_tracker(c);
  std::set<int> ids;
  for (int f = 1; f <= 20; ++f) {
    FramePacket p;
    p.frame = f;
    p.width = 1920;
    p.height = 1080;
    for (int i = 0; i < 4; ++i) p.detections.push_back(det_at(200 + 300 * i + 5 * f, 400, 150));
    tr->update(p);
    for (const auto& t : p.tracks)
      if (t.state == TrackState::Tracked) ids.insert(t.id);
  }
  EXPECT_EQ(ids.size(), 4u);  // well separated walkers keep their ids
}

// ---------------------------------------------------------------- golden parity

// The trained models: $CUETRACK_MODELS_DIR, else the repository's models/.
std::string models_dir() {
  const char* e = std::getenv("CUETRACK_MODELS_DIR");
  return e ? std::string(e) : std::string(CUETRACK_SOURCE_DIR) + "/models";
}

std::vector<std::string> golden_files() {
  std::vector<std::string> out;
  const auto g = std::filesystem::path(models_dir()) / "golden";
  std::error_code ec;
  if (!std::filesystem::is_directory(g, ec)) return out;
  for (const auto& e : std::filesystem::directory_iterator(g))
    if (e.path().extension() == ".ctw" && e.path().filename() != "appearance_cnn.ctw" &&
        std::filesystem::exists(std::filesystem::path(models_dir()) / e.path().filename()))
      out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Golden, CueAndTargetModelsMatchPyTorch) {
  const auto files = golden_files();
  if (files.empty()) GTEST_SKIP() << "no models/golden/*.ctw with its model in " << models_dir();
  for (const auto& name : files) {
    SCOPED_TRACE(name);
    const CtwFile g = CtwFile::load(models_dir() + "/golden/" + name);
    const std::string model_path = models_dir() + "/" + name;
    for (int j = 0; g.has("case" + std::to_string(j) + ".L"); ++j) {
      const std::string c = "case" + std::to_string(j) + ".";
      PairInputs in;
      in.L = int(g.get(c + "L", {1}).data[0]);
      in.vel = g.get(c + "vel", {std::uint32_t(in.L), 2}).data;
      in.grid = g.get(c + "grid", {std::uint32_t(in.L), 49}).data;
      in.app = g.get(c + "app", {std::uint32_t(in.L), 0}).data;
      in.cvel = g.get(c + "cvel", {2}).data;
      in.cgrid = g.get(c + "cgrid", {49}).data;
      in.capp = g.get(c + "capp", {0}).data;
      const float want_p = g.get(c + "prob", {1}).data[0];
      if (name.rfind("cue_", 0) == 0) {
        const int cue = name[4] == 'A' ? kCueA : name[4] == 'M' ? kCueM : kCueI;
        const CtwFile mf = CtwFile::load(model_path);
        const CueNetwork net = CueNetwork::load(mf, cue, 0);
        const auto& xs = cue == kCueA ? in.app : cue == kCueM ? in.vel : in.grid;
        const auto& cd = cue == kCueA ? in.capp : cue == kCueM ? in.cvel : in.cgrid;
        std::vector<float> phi;
        net.phi(xs.data(), in.L, cd.data(), phi);
        const auto& want = g.get(c + std::string(1, name[4]) + ".phi", {0, 0}).data;
        ASSERT_EQ(phi.size(), want.size());
        for (std::size_t i = 0; i < phi.size(); ++i) EXPECT_NEAR(phi[i], want[i], 1e-4);
        EXPECT_NEAR(net.prob(phi.data() + phi.size() - std::size_t(net.k)), want_p, 1e-4);
      } else {
        const LearnedModel m = LearnedModel::load(model_path);
        const PairOutputs out = m.forward(in);
        for (char cc : m.cues()) {
          const int cue = cc == 'A' ? kCueA : cc == 'M' ? kCueM : kCueI;
          const auto& want = g.get(c + std::string(1, cc) + ".phi", {0, 0}).data;
          ASSERT_EQ(out.cue_phi[std::size_t(cue)].size(), want.size()) << cc;
          for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(out.cue_phi[std::size_t(cue)][i], want[i], 1e-4) << cc;
        }
        const auto& want_phi = g.get(c + "O.phi", {0}).data;
        ASSERT_EQ(out.phi.size(), want_phi.size());
        for (std::size_t i = 0; i < want_phi.size(); ++i) EXPECT_NEAR(out.phi[i], want_phi[i], 1e-4);
        EXPECT_NEAR(out.prob, want_p, 1e-4);
      }
    }
  }
}

}  // namespace
}  // namespace cuetrack
