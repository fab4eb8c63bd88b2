// pipeline/scoring/learned_model: the networks of every cue set and variant
// against an independent double reference (tests/pipeline/nn/ holds the CTW1
// and LSTM/FC layer tests), and bad weight files naming the file and tensor.
#include "pipeline/scoring/learned_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>

#include "pipeline/nn/ctw.h"
#include "tests/pipeline/scoring/learned_fixture.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

using testing::message_of;
using testing::rand_vec;
using testing::RandomModelSpec;
using testing::unit_vec;
using testing::Vec;

class ModelVariants : public ::testing::TestWithParam<std::pair<std::string, std::string>> {};

TEST_P(ModelVariants, ForwardMatchesTheDoubleReference) {
  RandomModelSpec s;
  s.cues = GetParam().first;
  s.variant = GetParam().second;
  const auto tensors = testing::random_model_tensors(s);
  const std::string p = testing::temp_path("m_" + s.cues + s.variant + ".ctw");
  CtwFile::save(p, tensors);
  const LearnedModel m = LearnedModel::load(p);
  EXPECT_EQ(m.cues(), s.cues);
  EXPECT_EQ(m.variant(), s.variant);
  const auto w = testing::index(tensors);
  std::mt19937 rng(11);
  for (int L : {1, 3, 6}) {
    PairInputs in;
    in.L = L;
    testing::RefPair ref;
    for (int t = 0; t < L; ++t) {
      auto a = unit_vec(rng, std::size_t(s.dA)), v = rand_vec(rng, 2), g = rand_vec(rng, 49, 0, 1);
      for (auto& x : g) x = x < 0.15f ? 1.f : 0.f;
      in.app.insert(in.app.end(), a.begin(), a.end());
      in.vel.insert(in.vel.end(), v.begin(), v.end());
      in.grid.insert(in.grid.end(), g.begin(), g.end());
      ref.xs['A'].push_back(Vec(a.begin(), a.end()));
      ref.xs['M'].push_back(Vec(v.begin(), v.end()));
      ref.xs['I'].push_back(Vec(g.begin(), g.end()));
    }
    in.capp = unit_vec(rng, std::size_t(s.dA));
    in.cvel = rand_vec(rng, 2);
    in.cgrid = rand_vec(rng, 49, 0, 1);
    ref.cand['A'] = Vec(in.capp.begin(), in.capp.end());
    ref.cand['M'] = Vec(in.cvel.begin(), in.cvel.end());
    ref.cand['I'] = Vec(in.cgrid.begin(), in.cgrid.end());
    const PairOutputs out = m.forward(in);
    Vec phi;
    const double pr = testing::ref_target_prob(w, s.cues, ref, &phi);
    EXPECT_NEAR(out.prob, pr, 1e-5) << L;
    ASSERT_EQ(out.phi.size(), phi.size());
    for (std::size_t i = 0; i < phi.size(); ++i) EXPECT_NEAR(out.phi[i], phi[i], 1e-5);
    for (char c : s.cues) {
      const int ci = c == 'A' ? kCueA : c == 'M' ? kCueM : kCueI;
      const auto rp = testing::ref_cue_phi(w, std::string(1, c), ref.xs[c], ref.cand[c]);
      ASSERT_EQ(out.cue_phi[std::size_t(ci)].size(), rp.size() * std::size_t(s.k));
      for (std::size_t t = 0; t < rp.size(); ++t)
        for (int e = 0; e < s.k; ++e) EXPECT_NEAR(out.cue_phi[std::size_t(ci)][t * std::size_t(s.k) + std::size_t(e)], rp[t][std::size_t(e)], 1e-5);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(All, ModelVariants,
                         ::testing::Values(std::make_pair("AMI", "lstm"), std::make_pair("MI", "lstm"),
                                           std::make_pair("A", "lstm"), std::make_pair("AI", "lstm"),
                                           std::make_pair("AMI", "fcO"), std::make_pair("AMI", "fcall")));

TEST(LearnedModel, BadFilesNameTheFileAndTensor) {
  RandomModelSpec s;
  auto t = testing::random_model_tensors(s);
  // Wrong shape of the motion candidate layer.
  for (auto& x : t)
    if (x.name == "M.cand.weight") x.shape = {std::uint32_t(s.H), 3}, x.data.resize(std::size_t(s.H) * 3);
  std::string p = testing::temp_path("badshape.ctw");
  CtwFile::save(p, t);
  std::string msg = message_of([&] { LearnedModel::load(p); });
  EXPECT_NE(msg.find("badshape.ctw: tensor 'M.cand.weight'"), std::string::npos) << msg;
  // A missing tensor.
  t = testing::random_model_tensors(s);
  t.erase(std::remove_if(t.begin(), t.end(), [](const CtwTensor& x) { return x.name == "O.lstm.weight_hh"; }), t.end());
  p = testing::temp_path("missing.ctw");
  CtwFile::save(p, t);
  msg = message_of([&] { LearnedModel::load(p); });
  EXPECT_NE(msg.find("missing.ctw: tensor 'O.lstm.weight_hh' is missing"), std::string::npos) << msg;
  t = testing::random_model_tensors(s);
  for (auto& x : t)
    if (x.name == "O.fc.weight") x.shape = {std::uint32_t(s.k), 7}, x.data.resize(std::size_t(s.k) * 7);
  p = testing::temp_path("badO.ctw");
  CtwFile::save(p, t);
  msg = message_of([&] { LearnedModel::load(p); });
  EXPECT_NE(msg.find("badO.ctw: tensor 'O.fc.weight'"), std::string::npos) << msg;
  p = testing::temp_path("empty.ctw");
  CtwFile::save(p, {});
  EXPECT_NE(message_of([&] { LearnedModel::load(p); }).find("no cue network"), std::string::npos);
}

}  // namespace
}  // namespace cuetrack
