// pipeline/targets/optical_flow: the median-flow single-object tracker (forward-backward check).
#include "pipeline/targets/optical_flow.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

namespace cuetrack {
namespace {

// A fixed random texture (seeded), smoothed so LK has gradients at every scale.
cv::Mat texture(int w, int h, unsigned seed) {
  cv::Mat t(h, w, CV_8UC1);
  std::mt19937 rng(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) t.at<unsigned char>(y, x) = (unsigned char)(rng() % 256);
  cv::GaussianBlur(t, t, cv::Size(5, 5), 1.2);
  return t;
}

// A flat grey frame with the patch scaled by `s` and centred at (cx, cy).
cv::Mat frame_with(const cv::Mat& patch, double cx, double cy, double s, bool draw = true) {
  cv::Mat f(240, 320, CV_8UC3, cv::Scalar(128, 128, 128));
  if (!draw) return f;
  cv::Mat scaled;
  cv::resize(patch, scaled, cv::Size(), s, s, cv::INTER_LINEAR);
  cv::Mat bgr;
  cv::cvtColor(scaled, bgr, cv::COLOR_GRAY2BGR);
  const int x = int(std::lround(cx - bgr.cols / 2.0)), y = int(std::lround(cy - bgr.rows / 2.0));
  bgr.copyTo(f(cv::Rect(x, y, bgr.cols, bgr.rows)));
  return f;
}

Box box_at(double cx, double cy, double w, double h) { return Box{cx - w / 2, cy - h / 2, w, h}; }

TEST(MedianFlow, FollowsATranslatingTexturedPatch) {
  const cv::Mat patch = texture(40, 60, 7);
  FlowParams fp;
  MedianFlowTracker tr(fp);
  FlowFrame prev, cur;
  Box b = box_at(80, 100, 40, 60);
  prev.build(frame_with(patch, 80, 100, 1.0), fp);
  for (int k = 1; k <= 12; ++k) {
    const double cx = 80 + 4 * k, cy = 100 + 2 * k;
    cur.build(frame_with(patch, cx, cy, 1.0), fp);
    const FlowResult r = tr.track(prev, cur, b);
    ASSERT_TRUE(r.ok) << "frame " << k << " reliable " << r.reliable;
    EXPECT_NEAR(r.box.cx(), cx, 1.0);
    EXPECT_NEAR(r.box.cy(), cy, 1.0);
    EXPECT_NEAR(r.scale, 1.0, 0.03);
    EXPECT_GT(r.reliable, r.points / 2);
    b = r.box;
    prev.swap(cur);
  }
}

TEST(MedianFlow, FollowsAScalingPatch) {
  const cv::Mat patch = texture(40, 60, 11);
  FlowParams fp;
  MedianFlowTracker tr(fp);
  FlowFrame prev, cur;
  double s = 1.0;
  Box b = box_at(160, 120, 40, 60);
  prev.build(frame_with(patch, 160, 120, s), fp);
  for (int k = 1; k <= 6; ++k) {
    s *= 1.06;
    cur.build(frame_with(patch, 160, 120, s), fp);
    const FlowResult r = tr.track(prev, cur, b);
    ASSERT_TRUE(r.ok) << "frame " << k;
    EXPECT_NEAR(r.scale, 1.06, 0.025) << "frame " << k;
    b = r.box;
    prev.swap(cur);
  }
  EXPECT_NEAR(b.h, 60 * s, 0.08 * 60 * s);
  EXPECT_NEAR(b.cx(), 160, 1.5);
  EXPECT_NEAR(b.cy(), 120, 1.5);
}

TEST(MedianFlow, ReportsFailureWhenThePatchDisappears) {
  const cv::Mat patch = texture(40, 60, 3);
  FlowParams fp;
  MedianFlowTracker tr(fp);
  FlowFrame prev, cur;
  prev.build(frame_with(patch, 100, 100, 1.0), fp);
  cur.build(frame_with(patch, 100, 100, 1.0, /*draw=*/false), fp);
  const FlowResult r = tr.track(prev, cur, box_at(100, 100, 40, 60));
  EXPECT_FALSE(r.ok) << "reliable " << r.reliable << " of " << r.points;
  // Replaced by a different texture: the forward-backward check rejects it too.
  cur.build(frame_with(texture(40, 60, 99), 100, 100, 1.0), fp);
  EXPECT_FALSE(tr.track(prev, cur, box_at(100, 100, 40, 60)).ok);
  // Control: the same pair with the patch still there succeeds.
  cur.build(frame_with(patch, 101, 100, 1.0), fp);
  EXPECT_TRUE(tr.track(prev, cur, box_at(100, 100, 40, 60)).ok);
}

TEST(MedianFlow, BadBoxesAndMismatchedFramesFailWithoutThrowing) {
  const cv::Mat patch = texture(40, 60, 5);
  FlowParams fp;
  MedianFlowTracker tr(fp);
  FlowFrame a, b, empty;
  a.build(frame_with(patch, 100, 100, 1.0), fp);
  b.build(frame_with(patch, 102, 100, 1.0), fp);
  EXPECT_FALSE(tr.track(a, b, Box{-100, -100, 20, 20}).ok);        // outside the image
  EXPECT_FALSE(tr.track(a, b, Box{50, 50, 0, 0}).ok);              // degenerate
  EXPECT_FALSE(tr.track(a, b, Box{NAN, 50, 10, 10}).ok);           // not finite
  EXPECT_FALSE(tr.track(a, empty, box_at(100, 100, 40, 60)).ok);   // no frame
  FlowFrame small;
  small.build(cv::Mat(100, 100, CV_8UC3, cv::Scalar(0, 0, 0)), fp);
  EXPECT_FALSE(tr.track(a, small, box_at(100, 100, 40, 60)).ok);   // size differs
}

}  // namespace
}  // namespace cuetrack
