// The learned Active policy: parity with the trainer (training/active_policy.py)
// on its fixture, the shipped policies, and bad files. Regenerate the fixture with
//   /usr/bin/python3 training/active_policy.py --parity-fixture tests/pipeline/association/golden/active_policy_parity.json
#include "pipeline/association/active_policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "pipeline/association/mdp_tracker.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

const std::string kSrc = CUETRACK_SOURCE_DIR;

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  return nlohmann::json::parse(in);
}

std::string write_tmp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "cuetrack-active-policy-test";
  std::filesystem::create_directories(dir);
  const std::string p = (dir / name).string();
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

TEST(ActivePolicyParity, FeaturesAndProbabilitiesMatchTheTrainer) {
  const std::string fx = kSrc + "/tests/pipeline/association/golden/active_policy_parity.json";
  const nlohmann::json j = read_json(fx);
  const std::string pol = write_tmp("parity.json", j["policy"].dump());
  ActivePolicy p = ActivePolicy::load(pol);
  const int height = j["height"].get<int>();
  int checked = 0;
  for (const auto& fr : j["frames"]) {
    std::vector<Detection> dets;
    for (const auto& d : fr["detections"])
      dets.push_back(Detection{Box{d[0].get<double>(), d[1].get<double>(), d[2].get<double>(), d[3].get<double>()},
                               d[4].get<double>(), {}});
    p.begin_frame(dets, height, fr["frame"].get<int>());
    for (std::size_t i = 0; i < dets.size(); ++i) {
      for (std::size_t k = 0; k < ActivePolicy::kFeatureCount; ++k)
        EXPECT_NEAR(p.features(i)[k], fr["features"][i][k].get<double>(), 1e-12)
            << "frame " << fr["frame"] << " detection " << i << " feature " << ActivePolicy::kFeatureNames[k];
      EXPECT_NEAR(p.probability(i), fr["probability"][i].get<double>(), 1e-12) << "frame " << fr["frame"];
      EXPECT_NEAR(p.probability(p.features(i)), p.probability(i), 1e-15);
      ++checked;
    }
  }
  EXPECT_GE(checked, 15);
}

TEST(ActivePolicyParity, QuantileWindowForgetsTheOldestScores) {
  const nlohmann::json j = read_json(kSrc + "/tests/pipeline/association/golden/active_policy_parity.json");
  nlohmann::json pol = j["policy"];
  pol["quantile_window"] = 2;
  ActivePolicy p = ActivePolicy::load(write_tmp("window.json", pol.dump()));
  const auto one = [](double s, double x) { return std::vector<Detection>{Detection{Box{x, 0, 10, 20}, s, {}}}; };
  p.begin_frame(one(1.0, 0), 100, 1);
  EXPECT_DOUBLE_EQ(p.features(0)[0], 0.5);  // alone in the window
  p.begin_frame(one(3.0, 50), 100, 2);
  EXPECT_DOUBLE_EQ(p.features(0)[0], 0.75);  // {1, 3}: one lower, itself
  p.begin_frame(one(2.0, 100), 100, 3);
  EXPECT_DOUBLE_EQ(p.features(0)[0], 0.25);  // {3, 2}: 1 was forgotten
  EXPECT_DOUBLE_EQ(p.features(0)[7], 0.0);   // no overlap with frame 2's box
  p.begin_frame(one(2.0, 100), 100, 5);
  EXPECT_DOUBLE_EQ(p.features(0)[7], 0.0);  // frame 4 missing: the previous frame had nothing
  p.begin_frame(one(2.0, 100), 100, 6);
  EXPECT_DOUBLE_EQ(p.features(0)[7], 1.0);
}

TEST(ActivePolicyParity, UnusableDetectionsTakeNoPart) {
  const nlohmann::json j = read_json(kSrc + "/tests/pipeline/association/golden/active_policy_parity.json");
  ActivePolicy p = ActivePolicy::load(write_tmp("unusable.json", j["policy"].dump()));
  std::vector<Detection> dets = {Detection{Box{0, 0, 10, 20}, 1.0, {}}, Detection{Box{0, 0, 0, 20}, 5.0, {}},
                                 Detection{Box{0, 0, 10, 20}, NAN, {}}};
  p.begin_frame(dets, 100, 1);
  EXPECT_DOUBLE_EQ(p.features(0)[0], 0.5);
  EXPECT_DOUBLE_EQ(p.features(0)[5], 0.0);
  EXPECT_EQ(p.probability(1), 0.0);
  EXPECT_EQ(p.probability(2), 0.0);
}

TEST(ActivePolicyParity, WarmFramesAllocateNothing) {
  ActivePolicy p = ActivePolicy::load(kSrc + "/models/active/generic.json");
  std::vector<std::vector<Detection>> frames(200);
  for (std::size_t f = 0; f < frames.size(); ++f)
    for (int k = 0; k < 50; ++k)
      frames[f].push_back(Detection{Box{20.0 * k + double(f % 7), 100, 40, 100}, double((k * 37 + f * 11) % 101), {}});
  for (int f = 0; f < 20; ++f) p.begin_frame(frames[std::size_t(f)], 480, f + 1);
  EXPECT_EQ(allocations_in([&] {
              for (int f = 20; f < 200; ++f) p.begin_frame(frames[std::size_t(f)], 480, f + 1);  // the window fills at 82
            }),
            0);
}

TEST(ActivePolicyShipped, EveryFamilyLoadsAndRanksScoresUp) {
  for (const char* fam : {"acf", "dpm", "frcnn", "generic"}) {
    const std::string path = kSrc + "/models/active/" + std::string(fam) + ".json";
    ActivePolicy p = ActivePolicy::load(path);
    EXPECT_EQ(p.family(), fam);
    EXPECT_GT(p.threshold(), 0.0);
    EXPECT_LT(p.threshold(), 1.0);
    ActivePolicy::Features lo{}, hi{};
    lo[0] = 0.05;
    hi[0] = 0.95;
    EXPECT_LT(p.probability(lo), p.probability(hi)) << fam << ": a higher score quantile must not lower p";
    ActivePolicy::Features dup = hi;
    dup[5] = dup[6] = 0.8;  // a box lying on a stronger one
    if (std::string(fam) != "frcnn") {
      EXPECT_LT(p.probability(dup), p.probability(hi)) << fam;
    }
  }
}

void expect_bad(const std::string& name, const std::function<void(nlohmann::json&)>& edit, const std::string& key) {
  nlohmann::json j = read_json(kSrc + "/models/active/generic.json");
  edit(j);
  const std::string path = write_tmp(name, j.dump());
  const std::string m = testing::message_of([&] { ActivePolicy::load(path); });
  EXPECT_NE(m.find(path), std::string::npos) << name << ": " << m;
  EXPECT_NE(m.find(key), std::string::npos) << name << ": " << m;
}

TEST(ActivePolicyFile, BadFilesNameTheFileAndKey) {
  expect_bad("no-weights.json", [](nlohmann::json& j) { j.erase("weights"); }, "'weights': missing");
  expect_bad("short-weights.json", [](nlohmann::json& j) { j["weights"].erase(0); }, "'weights'");
  expect_bad("nan-mean.json", [](nlohmann::json& j) { j["mean"][1] = "x"; }, "'mean[1]'");
  expect_bad("zero-scale.json", [](nlohmann::json& j) { j["scale"][0] = 0; }, "'scale[0]'");
  expect_bad("feature.json", [](nlohmann::json& j) { j["features"][0] = "colour"; }, "unknown feature 'colour'");
  expect_bad("twice.json", [](nlohmann::json& j) { j["features"][1] = j["features"][0]; }, "given twice");
  expect_bad("thr.json", [](nlohmann::json& j) { j["threshold"] = 1.5; }, "'threshold'");
  expect_bad("fmt.json", [](nlohmann::json& j) { j["format"] = "other"; }, "'format'");
  expect_bad("win.json", [](nlohmann::json& j) { j["quantile_window"] = 0.5; }, "'quantile_window'");
  expect_bad("bias.json", [](nlohmann::json& j) { j.erase("bias"); }, "'bias'");

  const std::string junk = write_tmp("junk.json", "{\"format\": ");
  std::string m = testing::message_of([&] { ActivePolicy::load(junk); });
  EXPECT_NE(m.find("not valid JSON"), std::string::npos) << m;
  m = testing::message_of([] { ActivePolicy::load("/nonexistent/policy.json"); });
  EXPECT_NE(m.find("/nonexistent/policy.json"), std::string::npos) << m;
  EXPECT_THROW(ActivePolicy::load(write_tmp("list.json", "[1, 2]")), InputError);
}

// A policy on the score quantile alone: p > 0.5 exactly when the quantile is above 0.5.
std::string quantile_policy() {
  return write_tmp("quantile.json", R"({"format": "cuetrack active policy 1", "family": "q", "features": ["quantile"],
    "mean": [0.5], "scale": [0.1], "weights": [3.0], "bias": 0.0, "threshold": 0.5, "quantile_window": 1000})");
}

// Two still clutter boxes scoring 0.1 and a walker scoring 0.9, 20 frames: how many frames each is Tracked.
std::pair<int, int> tracked_frames(const std::string& policy) {
  TrackerConfig c;
  c.lifecycle = "mdp";
  c.mdp.active_policy = policy;
  validate(c);
  MdpTracker tr(c, make_similarity(c));
  int clutter = 0, walker = 0;
  for (int f = 1; f <= 20; ++f) {
    FramePacket p;
    p.frame = f;
    p.width = 640;
    p.height = 480;
    p.detections = {Detection{Box{50, 300, 40, 100}, 0.1, {}}, Detection{Box{500, 300, 40, 100}, 0.1, {}},
                    Detection{Box{200.0 + 2 * f, 100, 40, 100}, 0.9, {}}};
    tr.update(p);
    for (const TrackOutput& t : p.tracks)
      if (t.state == TrackState::Tracked) ++(t.box.y > 200 ? clutter : walker);
  }
  return {clutter, walker};
}

TEST(ActivePolicyInTheMdp, DecidesActiveToTracked) {
  const auto [clutter0, walker0] = tracked_frames("");
  EXPECT_GE(clutter0, 30);  // without a policy consistency alone accepts the clutter
  EXPECT_GE(walker0, 15);
  const auto [clutter, walker] = tracked_frames(quantile_policy());
  EXPECT_EQ(clutter, 0);  // the policy rejects the low-ranked boxes however consistent
  EXPECT_EQ(walker, walker0);
}

TEST(ActivePolicyInTheMdp, ABadPolicyFileFailsAtConstruction) {
  TrackerConfig c;
  c.lifecycle = "mdp";
  c.mdp.active_policy = write_tmp("bad.json", "{}");
  EXPECT_THROW(MdpTracker(c, make_similarity(c)), InputError);
}

// A MOTChallenge-like folder NAME with seqinfo.ini and det/det.txt; returns the det file.
std::string mot_folder(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / "cuetrack-active-policy-test" / "mot" / name;
  std::filesystem::create_directories(d / "det");
  std::ofstream(d / "seqinfo.ini") << "[Sequence]\nname=" << name << "\n";
  std::ofstream(d / "det" / "det.txt") << "1,-1,1,1,10,20,0.5\n";
  return (d / "det" / "det.txt").string();
}

TEST(ChooseActivePolicy, AutoPicksTheFamilyFromTheDetector) {
  const std::string dir = kSrc + "/models/active";
  const auto pick = [&](const std::string& kind, const std::string& det) {
    return choose_active_policy("auto", kind, det, dir);
  };
  EXPECT_EQ(pick("file", mot_folder("MOT17-09-DPM")).family, "dpm");
  EXPECT_EQ(pick("file", mot_folder("MOT17-09-DPM")).path, dir + "/dpm.json");
  EXPECT_EQ(pick("file", mot_folder("MOT17-09-FRCNN")).family, "frcnn");
  EXPECT_EQ(pick("file", mot_folder("TUD-Crossing")).family, "acf");  // MOT15
  EXPECT_EQ(pick("file", mot_folder("MOT17-09-SDP")).family, "generic");  // no SDP policy: the fallback
  EXPECT_NE(pick("file", mot_folder("MOT17-09-SDP")).why.find("no sdp policy"), std::string::npos);
  EXPECT_EQ(pick("file", mot_folder("MOT20-01")).family, "generic");
  EXPECT_EQ(pick("file", write_tmp("det.txt", "1,-1,1,1,10,20,0.5\n")).family, "generic");  // not in a folder
  const ActivePolicyChoice b = pick("builtin", "");
  EXPECT_EQ(b.family, "generic");
  EXPECT_NE(b.why.find("built-in detector"), std::string::npos) << b.why;
  EXPECT_EQ(pick("darknet", "").family, "generic");
  // Every choice names a file that loads.
  EXPECT_NO_THROW(ActivePolicy::load(pick("file", mot_folder("MOT17-09-DPM")).path));
}

TEST(ChooseActivePolicy, ExplicitFamiliesFilesAndNone) {
  const std::string dir = kSrc + "/models/active";
  EXPECT_EQ(choose_active_policy("acf", "file", mot_folder("MOT17-09-DPM"), dir).path, dir + "/acf.json");
  EXPECT_EQ(choose_active_policy("none", "builtin", "", dir).path, "");
  const std::string own = dir + "/frcnn.json";
  EXPECT_EQ(choose_active_policy(own, "builtin", "", dir).path, own);
  for (const std::string& bad : {std::string("mydetector"), dir + "/nope.json", std::string("")}) {
    const std::string m = testing::message_of([&] { choose_active_policy(bad, "builtin", "", dir); });
    EXPECT_NE(m.find("detector.family"), std::string::npos) << bad << ": " << m;
  }
  const std::string m = testing::message_of([&] { choose_active_policy("mydetector", "builtin", "", dir); });
  EXPECT_NE(m.find("training/active_policy.py --family mydetector"), std::string::npos) << m;
  EXPECT_THROW(choose_active_policy("auto", "builtin", "", "/nonexistent"), InputError);
}

}  // namespace
}  // namespace cuetrack
