// pipeline/detection/builtin: the built-in detector: synthetic scenes (movers found, static scenes
// silent, deterministic) and a quality floor on PETS09-S3MF1.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/mot_format.h"
#include "pipeline/detection/builtin.h"
#include "pipeline/detection/detection_eval.h"
#include "pipeline/detection/detector.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;
namespace fs = std::filesystem;

namespace {

// A static textured background with fresh sensor noise every frame, and
// solid "people" (upright rectangles) that move by a few pixels a frame.
struct Scene {
  cv::Mat background;
  cv::RNG rng{12345};
  Scene(int w, int h) : background(h, w, CV_8UC3) {
    cv::RNG tex(7);
    tex.fill(background, cv::RNG::UNIFORM, cv::Scalar(60, 60, 60), cv::Scalar(140, 140, 140));
    cv::GaussianBlur(background, background, cv::Size(7, 7), 0);  // smooth texture, like a road
  }
  cv::Mat render(const std::vector<cv::Rect>& people) {
    cv::Mat img = background.clone();
    const cv::Scalar colours[] = {{200, 40, 40}, {30, 180, 220}, {20, 20, 20}, {230, 230, 230}};
    for (std::size_t i = 0; i < people.size(); ++i) cv::rectangle(img, people[i], colours[i % 4], cv::FILLED);
    cv::Mat noise(img.size(), CV_16SC3);
    rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(4));
    cv::Mat out;
    img.convertTo(out, CV_16SC3);
    out += noise;
    out.convertTo(out, CV_8UC3);  // saturates
    return out;
  }
};

std::vector<cv::Rect> movers(int t) {
  // Two people walking into the scene from both sides, at different depths,
  // once the background model has seen the empty scene for ten frames.
  // (MOG2 learns at rate 1/n in its first frames: a uniformly coloured
  // object that arrives then is partly learnt as background, and people
  // present in the first frame leave "ghosts" until the ground behind them
  // has been seen.)
  return {cv::Rect(-80 + 5 * t, 140, 30, 80), cv::Rect(370 - 4 * t, 20, 28, 76)};
}

// The people fully in view; false when someone is only partly in view (a
// person entering may or may not be reported yet: neither is an error).
bool in_view(const std::vector<cv::Rect>& people, cv::Size size, std::vector<Box>& out) {
  out.clear();
  for (const cv::Rect& r : people) {
    cv::Rect v = r & cv::Rect(cv::Point(), size);
    if (v.area() == 0) continue;
    if (v != r) return false;
    out.push_back(Box{double(r.x), double(r.y), double(r.width), double(r.height)});
  }
  return true;
}

std::vector<Box> boxes_of(const std::vector<Detection>& d) {
  std::vector<Box> b;
  for (const Detection& x : d) b.push_back(x.box);
  return b;
}

}  // namespace

TEST(BuiltinDetector, FindsMovingPeopleOnNoisyStaticBackground) {
  Scene s(320, 240);
  BuiltinDetector det;
  DetCounts total;
  int frames = 0;
  for (int t = 0; t < 70; ++t) {
    std::vector<cv::Rect> p = movers(t);
    std::vector<Detection> d = det.detect(s.render(p), t + 1);
    for (const Detection& x : d) {
      EXPECT_GE(x.score, 0.0);
      EXPECT_LE(x.score, 1.0);
    }
    std::vector<Box> gt;
    if (!in_view(p, cv::Size(320, 240), gt)) continue;
    frames += gt.size() == 2;
    DetCounts c = match_boxes(gt, boxes_of(d), 0.5);
    if (c.fp || c.fn) {
      std::string s;
      for (const Detection& x : d)
        s += " [" + std::to_string(int(x.box.x)) + "," + std::to_string(int(x.box.y)) + " " +
             std::to_string(int(x.box.w)) + "x" + std::to_string(int(x.box.h)) + "]";
      ADD_FAILURE() << "frame " << t + 1 << ": fp " << c.fp << " fn " << c.fn << ":" << s;
    }
    total += c;
  }
  EXPECT_GE(total.recall(), 0.95) << "tp " << total.tp << " fn " << total.fn;
  EXPECT_GE(total.precision(), 0.95) << "tp " << total.tp << " fp " << total.fp;
  EXPECT_GE(total.mean_iou(), 0.7);
  EXPECT_GE(frames, 40);  // frames with both people fully in view
}

TEST(BuiltinDetector, SplitsPeopleWalkingSideBySide) {
  // Two people shoulder to shoulder form one blob; once the detector has
  // learnt the size of one person from the earlier frames it must split it.
  Scene s(320, 240);
  BuiltinDetector det;
  DetCounts late;
  for (int t = 0; t < 80; ++t) {
    std::vector<cv::Rect> p;
    if (t < 40) {
      p = {cv::Rect(20 + 4 * t, 140, 30, 80), cv::Rect(280 - 4 * t, 135, 30, 80)};  // apart (they cross)
    } else {
      int x = 20 + 3 * (t - 40);
      p = {cv::Rect(x, 140, 30, 80), cv::Rect(x + 31, 141, 30, 80)};  // touching
    }
    std::vector<Detection> d = det.detect(s.render(p), t + 1);
    if (t < 45) continue;
    std::vector<Box> gt;
    for (const cv::Rect& r : p) gt.push_back(Box{double(r.x), double(r.y), double(r.width), double(r.height)});
    late += match_boxes(gt, boxes_of(d), 0.5);
  }
  double a = 0, b = 0;
  ASSERT_TRUE(det.perspective(&a, &b));
  EXPECT_NEAR(a * 220 + b, 80, 12);  // one person's height at their feet
  EXPECT_GE(late.recall(), 0.9) << "tp " << late.tp << " fn " << late.fn;
  EXPECT_GE(late.precision(), 0.9) << "tp " << late.tp << " fp " << late.fp;
}

TEST(BuiltinDetector, FixedPerspectiveSplitsGroupsSideBySideAndInDepth) {
  // With a calibrated (fixed) perspective, groups are split from the first
  // frames: two people shoulder to shoulder entering from the left, and one
  // person walking in front of (and hiding the legs of) another on the right.
  BuiltinDetectorConfig cfg;
  cfg.learn_perspective = false;
  cfg.persp_a = 0;   // every person 80 px tall wherever they stand
  cfg.persp_b = 80;
  Scene s(320, 240);
  BuiltinDetector det(cfg);
  double a = 0, b = 0;
  ASSERT_TRUE(det.perspective(&a, &b));
  EXPECT_EQ(b, 80);
  DetCounts total;
  int frames = 0;
  for (int t = 0; t < 60; ++t) {
    int xl = -90 + 4 * t, xr = 400 - 4 * t;
    std::vector<cv::Rect> p{cv::Rect(xl, 150, 30, 80), cv::Rect(xl + 31, 151, 30, 80),
                            cv::Rect(xr, 20, 28, 76),    // behind, drawn first
                            cv::Rect(xr + 4, 60, 30, 80)};  // in front, feet 44 px lower
    std::vector<Detection> d = det.detect(s.render(p), t + 1);
    std::vector<Box> gt;
    if (!in_view(p, cv::Size(320, 240), gt) || gt.size() != 4) continue;
    ++frames;
    total += match_boxes(gt, boxes_of(d), 0.5);
  }
  EXPECT_GE(frames, 20);
  EXPECT_GE(total.recall(), 0.9) << "tp " << total.tp << " fn " << total.fn;
  EXPECT_GE(total.precision(), 0.9) << "tp " << total.tp << " fp " << total.fp;
}

TEST(BuiltinDetector, StaticSceneGivesNothing) {
  Scene s(320, 240);
  BuiltinDetector det;
  // A person-shaped object present from the first frame that never moves
  // is background, like the noise.
  std::vector<cv::Rect> still{cv::Rect(100, 100, 30, 80)};
  std::size_t n = 0;
  for (int t = 0; t < 60; ++t) n += det.detect(s.render(still), t + 1).size();
  EXPECT_EQ(n, 0u);
}

TEST(BuiltinDetector, IsDeterministic) {
  auto run = [] {
    Scene s(320, 240);
    BuiltinDetector det;
    std::vector<std::vector<Detection>> all;
    for (int t = 0; t < 30; ++t) all.push_back(det.detect(s.render(movers(t)), t + 1));
    return all;
  };
  auto a = run(), b = run();
  ASSERT_EQ(a.size(), b.size());
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), b[i].size()) << "frame " << i + 1;
    for (std::size_t j = 0; j < a[i].size(); ++j) {
      EXPECT_EQ(a[i][j].box, b[i][j].box);
      EXPECT_EQ(a[i][j].score, b[i][j].score);
    }
    n += a[i].size();
  }
  EXPECT_GT(n, 0u);  // the comparison compared something
}

TEST(BuiltinDetector, NeedsPixels) {
  BuiltinDetector det;
  const std::string msg = message_of([&] { det.detect(cv::Mat(), 1); });
  EXPECT_NE(msg.find("builtin"), std::string::npos) << msg;
  EXPECT_THROW(det.detect(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), 1), InputError);
}

TEST(BuiltinDetector, NewFrameSizeResetsTheModel) {
  Scene big(320, 240);
  BuiltinDetector det;
  for (int t = 0; t < 10; ++t) det.detect(big.render(movers(t)), t + 1);
  Scene small(160, 120);
  // A different size restarts the background: the first frame is background.
  EXPECT_TRUE(det.detect(small.render({}), 11).empty());
}

// Quality floor on real footage. Measured (docs/detector.md): recall 0.884,
// precision 0.924; OpenCV's HOG people detector on the same frames reaches
// recall 0.003 / precision 0.005 at native resolution (its 64x128 window is
// larger than most people here). The floor leaves room for tuning.
TEST(BuiltinDetector, QualityFloorOnPets09S3MF1) {
  std::string seq = std::string(CUETRACK_SHARED_DIR) + "/data/mot/PETS09-S3MF1";
  if (!fs::exists(seq + "/gt/gt.txt") || !fs::exists(seq + "/img1/000001.jpg"))
    GTEST_SKIP() << "shared data absent: " << seq;
  std::vector<MotRow> rows = read_mot_file(seq + "/gt/gt.txt");
  BuiltinDetector det;
  DetCounts total;
  for (int f = 1; f <= 107; ++f) {
    char name[32];
    std::snprintf(name, sizeof name, "/img1/%06d.jpg", f);
    cv::Mat img = cv::imread(seq + name, cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << seq + name;
    std::vector<Box> gt;
    for (const MotRow& r : rows)
      if (r.frame == f) gt.push_back(r.box);
    total += match_boxes(gt, boxes_of(det.detect(img, f)), 0.5);
  }
  EXPECT_GE(total.recall(), 0.80) << "tp " << total.tp << " fn " << total.fn;
  EXPECT_GE(total.precision(), 0.85) << "tp " << total.tp << " fp " << total.fp;
}
