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
#include "core/options.h"

namespace cuetrack {

struct FlowParams {
  int grid = 10;
  int window = 15;
  int levels = 3;
  double max_fb_error = 2.0;
  double min_reliable = 0.25;
  double max_scale_change = 1.3;

  template <class V>
  void visit(V& v) {
    v.field("grid", grid, closed(2, 50), "points per side of the optical-flow grid in a box");
    v.field("window", window, closed(3, 101), "Lucas-Kanade window side, pixels (odd not required)");
    v.field("levels", levels, closed(0, 8), "pyramid levels above the base");
    v.field("max_fb_error", max_fb_error, greater_than(0),
            "forward-backward error above which a point is dropped, pixels");
    v.field("min_reliable", min_reliable, left_open(0, 1), "least fraction of reliable points for the flow to hold");
    v.field("max_scale_change", max_scale_change, at_least(1),
            "largest per-frame scale change (or its inverse) the flow may report");
  }
  bool operator==(const FlowParams&) const = default;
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
