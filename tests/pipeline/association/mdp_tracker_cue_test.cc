// The learned cue decides (docs/mdp.md, "Tests"): rendered scenes of drawn
// people with distinct clothes, run through the product's CNN features and
// the committed models (models/appearance_cnn_b1.onnx, models/target_AMI.ctw;
// skipped without them):
//   * a person hidden 25 frames reappears beyond its motion prediction,
//     outside every hand-crafted gate, while a differently dressed
//     distractor steps out near where it vanished: MDP + learned keeps the
//     id; MDP + hand-crafted does not (the learned M+I, trained with
//     run-time samples, keeps it too, so it is not asserted here);
//   * two people cross while both are hidden: each one's detection is the
//     farther from its last box, which the learned motion cue reads as the
//     less likely; appearance breaks the tie (M+I alone swaps them);
//   * a golden replay of MDP + learned on the occlusion scene (every reported
//     track, bit for bit; CUETRACK_UPDATE_GOLDEN=1 rewrites it).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "pipeline/association/mdp_tracker.h"
#include "pipeline/features/appearance.h"
#include "pipeline/features/cnn_appearance.h"

namespace cuetrack {
namespace {

constexpr int kW = 640, kH = 480;
constexpr double kPw = 50, kPh = 120;  // a person's box

struct Look {
  cv::Scalar shirt, pants;
  bool stripes = false;
};

// A walker: its centre x per frame (piecewise), its y, its look; hidden (not drawn, not detected) in [hide_from, hide_to].
struct Walker {
  Look look;
  double cy = 240;
  std::map<int, double> cx;  // frame -> centre x (frames where it exists)
  int hide_from = 0, hide_to = -1;
  bool present(int f) const { return cx.count(f) && !(f >= hide_from && f <= hide_to); }
  Box box(int f) const { return Box{cx.at(f) - kPw / 2, cy - kPh / 2, kPw, kPh}; }
};

void draw_person(cv::Mat& img, const Box& b, const Look& l) {
  const int x = int(std::lround(b.x)), y = int(std::lround(b.y)), w = int(b.w), h = int(b.h);
  cv::circle(img, {x + w / 2, y + h / 10}, h / 11, cv::Scalar(120, 160, 210), cv::FILLED);  // head
  const cv::Rect torso(x + w / 8, y + h / 5, w - w / 4, int(h * 0.38));
  cv::rectangle(img, torso, l.shirt, cv::FILLED);
  if (l.stripes)
    for (int yy = torso.y + 4; yy < torso.y + torso.height; yy += 8)
      cv::line(img, {torso.x, yy}, {torso.x + torso.width - 1, yy}, l.shirt * 0.4, 3);
  const int leg_y = y + int(h * 0.58), leg_h = h - int(h * 0.58);
  cv::rectangle(img, cv::Rect(x + w / 5, leg_y, w / 4, leg_h), l.pants, cv::FILLED);
  cv::rectangle(img, cv::Rect(x + w - w / 5 - w / 4, leg_y, w / 4, leg_h), l.pants, cv::FILLED);
}

cv::Mat background() {
  cv::Mat bg(kH, kW, CV_8UC3);
  std::mt19937 rng(7);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const int v = 100 + int(rng() % 40);
      bg.at<cv::Vec3b>(y, x) = cv::Vec3b(uchar(v), uchar(v + 5), uchar(v));
    }
  cv::GaussianBlur(bg, bg, cv::Size(7, 7), 2.0);
  return bg;
}

struct Models {
  std::string dir;
  bool ok = false;
};

Models models() {
  const char* e = std::getenv("CUETRACK_MODELS_DIR");
  Models m;
  m.dir = e ? e : std::string(CUETRACK_SOURCE_DIR) + "/models";
  m.ok = std::filesystem::exists(m.dir + "/target_AMI.ctw") && std::filesystem::exists(m.dir + "/appearance_cnn_b1.onnx");
  return m;
}

// Every test: the committed models (skipped without them) and the product's CNN on them.
class MdpCue : public ::testing::Test {
 protected:
  void SetUp() override {
    m = models();
    if (!m.ok) GTEST_SKIP() << "no trained model in " << m.dir;
    FeaturesConfig fc;
    fc.kind = "cnn";
    fc.model = m.dir + "/appearance_cnn_b1.onnx";
    cnn = std::make_unique<CnnAppearanceExtractor>(fc);
  }
  Models m;
  std::unique_ptr<CnnAppearanceExtractor> cnn;
};

// Both trackers search MDP's reference region (3 target widths; the default, 1, was chosen on
// pixel-free training sequences), so that the scenes test what decides inside it.
TrackerConfig learned_cfg(const std::string& dir) {
  TrackerConfig c;
  c.lifecycle = "mdp";
  c.mdp.search_widths = 3;
  c.similarity = "learned";
  c.learned.model_dir = dir;
  c.learned.model_no_appearance = "none";  // every frame has pixels
  c.learned.fps = 25;
  return c;
}

TrackerConfig handcrafted_cfg() {
  TrackerConfig c;
  c.lifecycle = "mdp";
  c.similarity = "handcrafted";
  c.mdp.search_widths = 3;
  c.learned.fps = 25;
  return c;
}

// Per frame, the id reported Tracked on each walker (0: none), and every output line.
struct SceneRun {
  std::vector<std::vector<int>> id_of;  // [frame][walker]
  std::string dump;
};

SceneRun run_scene(const std::vector<Walker>& ws, int frames, const TrackerConfig& cfg,
                   const AppearanceExtractor& features) {
  auto tr = make_tracker(cfg);
  const cv::Mat bg = background();
  SceneRun r;
  r.id_of.assign(std::size_t(frames) + 1, std::vector<int>(ws.size(), 0));
  std::ostringstream out;
  for (int f = 1; f <= frames; ++f) {
    FramePacket p;
    p.source = "scene";
    p.frame = f;
    p.width = kW;
    p.height = kH;
    p.image = bg.clone();
    for (const Walker& w : ws)
      if (w.present(f)) {
        draw_person(p.image, w.box(f), w.look);
        p.detections.push_back(Detection{w.box(f), 1.0, {}});
      }
    features.extract(p.image, p.detections);
    tr->update(p);
    for (const TrackOutput& t : p.tracks) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%d,%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g\n", f, t.id, int(t.state), t.box.x,
                    t.box.y, t.box.w, t.box.h, t.score);
      out << buf;
      if (t.state != TrackState::Tracked) continue;
      for (std::size_t k = 0; k < ws.size(); ++k)
        if (ws[k].present(f) && iou(t.box, ws[k].box(f)) > 0.5) r.id_of[std::size_t(f)][k] = t.id;
    }
  }
  r.dump = out.str();
  return r;
}

const Look kRed{cv::Scalar(30, 30, 200), cv::Scalar(90, 40, 20), false};
const Look kGreen{cv::Scalar(40, 190, 40), cv::Scalar(160, 160, 160), true};

// P walks right at 4 px a frame (frames 1-20, last seen at x 136), is hidden for 25 frames, and
// reappears at frame 46 at x 370, 130 px beyond where its Kalman motion predicts it (x 240): outside
// the hand-crafted gates (IoU 0 with the prediction; centre gate 0.2 heights widened to 0.7 = 84 px
// after 25 missed frames), inside MDP's search region (3 widths = 150 px). At the same frame the
// distractor D, dressed differently, steps out near where P vanished (x 150, 90 px from the
// prediction): the smaller move from P's last box, which the learned motion cue favours.
std::vector<Walker> occlusion_scene() {
  Walker p{kRed, 240, {}, 21, 45};
  for (int f = 1; f <= 45; ++f) p.cx[f] = 60 + 4 * (std::min(f, 20) - 1);  // 136 from frame 20
  for (int f = 46; f <= 70; ++f) p.cx[f] = 370 + 4 * (f - 46);
  Walker d{kGreen, 240, {}, 0, -1};
  for (int f = 46; f <= 70; ++f) d.cx[f] = 150 + (f - 46);
  return {p, d};
}

TEST_F(MdpCue, AfterALongOcclusionTheLearnedModelKeepsTheIdAndTheHandcraftedDoesNot) {
  ColorHistogramExtractor hist(FeaturesConfig{});
  const auto ws = occlusion_scene();

  const SceneRun learned = run_scene(ws, 70, learned_cfg(m.dir), *cnn);
  const int p_id = learned.id_of[10][0];
  ASSERT_GT(p_id, 0);
  for (int f = 48; f <= 70; ++f) {
    EXPECT_EQ(learned.id_of[std::size_t(f)][0], p_id) << "learned: P at frame " << f;
    EXPECT_NE(learned.id_of[std::size_t(f)][1], p_id) << "learned: D took P's id at frame " << f;
  }

  const SceneRun hand = run_scene(ws, 70, handcrafted_cfg(), hist);
  const int hp = hand.id_of[10][0];
  ASSERT_GT(hp, 0);
  int kept = 0;
  for (int f = 48; f <= 70; ++f) kept += hand.id_of[std::size_t(f)][0] == hp;
  EXPECT_EQ(kept, 0) << "the hand-crafted gates cannot reach P's return";
}

// A and B walk towards each other at 4 px a frame, are both hidden for 16 frames where they meet
// and come back having crossed, 80 px apart: each one's detection is now the farther from its last
// box (68 px against 12), which the learned motion cue reads as the less likely; appearance must
// break the tie.
TEST_F(MdpCue, APairThatCrossesBehindAnOccluderKeepsItsIdsByAppearance) {
  Walker a{kRed, 250, {}, 25, 40}, b{kGreen, 250, {}, 25, 40};
  for (int f = 1; f <= 60; ++f) a.cx[f] = 200 + 4 * (f - 1), b.cx[f] = 440 - 4 * (f - 1);  // 292 / 348 at 24
  const std::vector<Walker> ws = {a, b};
  // Motion alone (M+I) swaps them, or loses them.
  TrackerConfig mi = learned_cfg(m.dir);
  mi.learned.cues = "MI";
  const SceneRun r_mi = run_scene(ws, 60, mi, *cnn);
  int kept_mi = 0;
  for (int f = 43; f <= 60; ++f) kept_mi += r_mi.id_of[std::size_t(f)][0] == r_mi.id_of[20][0];
  EXPECT_LT(kept_mi, 18) << "M+I alone kept A's id: the scene does not need appearance";

  const SceneRun r = run_scene(ws, 60, learned_cfg(m.dir), *cnn);
  const int ia = r.id_of[20][0], ib = r.id_of[20][1];
  ASSERT_GT(ia, 0);
  ASSERT_GT(ib, 0);
  ASSERT_NE(ia, ib);
  for (int f = 43; f <= 60; ++f) {
    EXPECT_EQ(r.id_of[std::size_t(f)][0], ia) << "A at frame " << f;
    EXPECT_EQ(r.id_of[std::size_t(f)][1], ib) << "B at frame " << f;
  }
}

TEST_F(MdpCue, GoldenReplayOfMdpAndLearned) {
  const auto ws = occlusion_scene();
  const std::string a = run_scene(ws, 70, learned_cfg(m.dir), *cnn).dump;
  const std::string b = run_scene(ws, 70, learned_cfg(m.dir), *cnn).dump;
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b) << "two runs differ";
  const std::string golden = std::string(CUETRACK_SOURCE_DIR) + "/tests/pipeline/association/golden/mdp_learned_scene.txt";
  if (const char* up = std::getenv("CUETRACK_UPDATE_GOLDEN"); up && std::string(up) == "1") {
    std::ofstream(golden, std::ios::binary) << a;
    GTEST_SKIP() << "golden rewritten: " << golden;
  }
  if (std::getenv("CUETRACK_MODELS_DIR")) GTEST_SKIP() << "the golden file is for the default models/";
  std::ifstream in(golden, std::ios::binary);
  ASSERT_TRUE(in) << "missing " << golden << " (CUETRACK_UPDATE_GOLDEN=1 build/tests/mdp_cue_test)";
  std::stringstream g;
  g << in.rdbuf();
  EXPECT_EQ(a, g.str()) << "MDP + learned replay differs from " << golden
                        << " (regenerate after an intended change of the tracker or the models)";
}

}  // namespace
}  // namespace cuetrack
