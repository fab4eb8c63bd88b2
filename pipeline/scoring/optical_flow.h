// Single-object tracking by optical flow: the "median flow" tracker that the
// MDP framework (Xiang et al. 2015) uses to follow a Tracked target.
//
// A regular grid of points inside the box is tracked with pyramidal
// Lucas-Kanade from the previous frame to the current one (forward) and back
// (backward). Points whose forward-backward error exceeds a threshold are
// dropped; the box moves by the median displacement of the rest and scales
// by the median ratio of their pairwise distances. Tracking fails when too
// few points survive.
//
// Frames are given as image pyramids built once per frame (FlowFrame), so
// every target of a frame shares them. All buffers are kept between calls.
#pragma once

#include <utility>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "core/box.h"

namespace cuetrack {

struct FlowParams {
  int grid = 10;                // points per box side (grid x grid points), >= 2
  int window = 15;              // Lucas-Kanade window side in pixels, >= 3 (odd not required)
  int levels = 3;               // pyramid levels above the base, [0, 8]
  double max_fb_error = 2.0;    // a point with forward-backward error above this (pixels) is dropped, > 0
  double min_reliable = 0.25;   // tracking fails below this fraction of reliable grid points, (0, 1]
  double max_scale_change = 1.3;  // tracking fails when the box scales by more (or less than 1/this) in one frame, >= 1
};

// One frame, as LK wants it: grayscale and its pyramid (with derivatives).
// The pyramid can be built lazily (set_image, then ensure_pyramid when a
// target actually needs the flow), so frames where every target is explained
// by a detection cost only the grey conversion.
class FlowFrame {
 public:
  // Converts a BGR (or already gray) image; the pyramid becomes stale.
  // Buffers are reused when the frame size stays the same.
  void set_image(const cv::Mat& image);
  // Builds the pyramid of the current image once (no-op when built).
  void ensure_pyramid(const FlowParams& p);
  // set_image + ensure_pyramid.
  void build(const cv::Mat& image, const FlowParams& p) {
    set_image(image);
    ensure_pyramid(p);
  }
  bool empty() const { return gray_.empty(); }
  bool has_pyramid() const { return built_; }
  int width() const { return gray_.cols; }
  int height() const { return gray_.rows; }
  const std::vector<cv::Mat>& pyramid() const { return pyramid_; }
  void clear() {
    gray_.release();
    built_ = false;
  }
  void swap(FlowFrame& o) {
    cv::swap(gray_, o.gray_);
    pyramid_.swap(o.pyramid_);
    std::swap(built_, o.built_);
  }

 private:
  cv::Mat gray_;
  std::vector<cv::Mat> pyramid_;
  bool built_ = false;
};

struct FlowResult {
  bool ok = false;
  Box box;                  // the tracked box (valid when ok)
  int points = 0;           // grid points tracked
  int reliable = 0;         // points that passed the status and forward-backward checks
  double median_fb = 0;     // median forward-backward error of the reliable points (pixels)
  double scale = 1;         // box scale change
};

class MedianFlowTracker {
 public:
  explicit MedianFlowTracker(const FlowParams& p = {}) : p_(p) {}
  const FlowParams& params() const { return p_; }
  // Tracks `box` from prev to cur (both with pyramids built with these
  // params, same size; fails otherwise).
  // Never throws for a bad box: a box that does not overlap the image, or is
  // degenerate, fails (ok = false).
  FlowResult track(const FlowFrame& prev, const FlowFrame& cur, const Box& box);

 private:
  FlowParams p_;
  std::vector<cv::Point2f> pts0_, pts1_, pts_back_;
  std::vector<unsigned char> status_fw_, status_bw_;
  std::vector<float> err_;
  std::vector<int> good_;
  std::vector<double> dx_, dy_, ratios_, fb_;
};

}  // namespace cuetrack
