#include "pipeline/targets/optical_flow.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace cuetrack {
namespace {

// Median of v (reordered in place); v must not be empty.
double median(std::vector<double>& v) {
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(m), v.end());
  double med = v[m];
  if (v.size() % 2 == 0) {
    const double lo = *std::max_element(v.begin(), v.begin() + std::ptrdiff_t(m));
    med = 0.5 * (med + lo);
  }
  return med;
}

}  // namespace

void FlowFrame::set_image(const cv::Mat& image) {
  if (image.channels() == 3) cv::cvtColor(image, gray_, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, gray_, cv::COLOR_BGRA2GRAY);
  else image.copyTo(gray_);
  built_ = false;
}

void FlowFrame::ensure_pyramid(const FlowParams& p) {
  if (built_ || gray_.empty()) return;
  cv::buildOpticalFlowPyramid(gray_, pyramid_, cv::Size(p.window, p.window), p.levels, true);
  built_ = true;
}

FlowResult MedianFlowTracker::track(const FlowFrame& prev, const FlowFrame& cur, const Box& box) {
  FlowResult r;
  if (!prev.has_pyramid() || !cur.has_pyramid() || prev.width() != cur.width() || prev.height() != cur.height()) return r;
  if (!(std::isfinite(box.x) && std::isfinite(box.y) && std::isfinite(box.w) && std::isfinite(box.h))) return r;
  // Grid over the part of the box inside the image.
  const double x0 = std::max(box.x, 0.0), y0 = std::max(box.y, 0.0);
  const double x1 = std::min(box.right(), double(prev.width() - 1)), y1 = std::min(box.bottom(), double(prev.height() - 1));
  if (!(x1 - x0 >= 2 && y1 - y0 >= 2)) return r;
  const int n = p_.grid;
  pts0_.clear();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      pts0_.emplace_back(float(x0 + (x1 - x0) * (j + 0.5) / n), float(y0 + (y1 - y0) * (i + 0.5) / n));
  r.points = int(pts0_.size());

  const cv::Size win(p_.window, p_.window);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.03);
  cv::calcOpticalFlowPyrLK(prev.pyramid(), cur.pyramid(), pts0_, pts1_, status_fw_, err_, win, p_.levels, crit);
  cv::calcOpticalFlowPyrLK(cur.pyramid(), prev.pyramid(), pts1_, pts_back_, status_bw_, err_, win, p_.levels, crit);

  good_.clear();
  fb_.clear();
  for (std::size_t k = 0; k < pts0_.size(); ++k) {
    if (!status_fw_[k] || !status_bw_[k]) continue;
    const double e = std::hypot(double(pts_back_[k].x - pts0_[k].x), double(pts_back_[k].y - pts0_[k].y));
    if (!(e <= p_.max_fb_error)) continue;
    good_.push_back(int(k));
    fb_.push_back(e);
  }
  r.reliable = int(good_.size());
  if (good_.size() < 2 || double(good_.size()) < p_.min_reliable * double(pts0_.size())) return r;
  r.median_fb = median(fb_);

  dx_.clear();
  dy_.clear();
  for (int k : good_) {
    dx_.push_back(double(pts1_[std::size_t(k)].x - pts0_[std::size_t(k)].x));
    dy_.push_back(double(pts1_[std::size_t(k)].y - pts0_[std::size_t(k)].y));
  }
  const double mdx = median(dx_), mdy = median(dy_);
  ratios_.clear();
  for (std::size_t a = 0; a < good_.size(); ++a)
    for (std::size_t b = a + 1; b < good_.size(); ++b) {
      const cv::Point2f& p0 = pts0_[std::size_t(good_[a])];
      const cv::Point2f& q0 = pts0_[std::size_t(good_[b])];
      const cv::Point2f& p1 = pts1_[std::size_t(good_[a])];
      const cv::Point2f& q1 = pts1_[std::size_t(good_[b])];
      const double d0 = std::hypot(double(p0.x - q0.x), double(p0.y - q0.y));
      if (d0 < 1e-6) continue;
      ratios_.push_back(std::hypot(double(p1.x - q1.x), double(p1.y - q1.y)) / d0);
    }
  const double s = ratios_.empty() ? 1.0 : median(ratios_);
  r.scale = s;
  if (!(std::isfinite(s) && s > 0 && s <= p_.max_scale_change && s * p_.max_scale_change >= 1.0)) return r;
  // Scale about the box centre, shifted by the median displacement.
  const double cx = box.cx() + mdx, cy = box.cy() + mdy, w = box.w * s, h = box.h * s;
  r.box = Box{cx - 0.5 * w, cy - 0.5 * h, w, h};
  r.ok = true;
  return r;
}

}  // namespace cuetrack
