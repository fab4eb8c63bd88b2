#include "pipeline/features/appearance.h"

#include <cmath>

#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/error.h"
#include "core/registry.h"
#include "core/tsan.h"
#include "pipeline/features/cnn_appearance.h"

namespace cuetrack {

void validate(const FeaturesConfig& cfg) { validate_options("features", cfg); }

ColorHistogramExtractor::ColorHistogramExtractor(const FeaturesConfig& cfg) : cfg_(cfg) {
  validate(cfg);
  validate_options("features.histogram", cfg.histogram);  // checked by validate() only under kind histogram
}

std::size_t ColorHistogramExtractor::dimension() const {
  return std::size_t(2 * cfg_.histogram.hue_bins * cfg_.histogram.sat_bins * cfg_.histogram.val_bins);
}

void ColorHistogramExtractor::compute(const cv::Mat& bgr, const Box& box, std::vector<float>& out) const {
  const std::size_t half = dimension() / 2;
  out.assign(dimension(), 0.f);
  const cv::Rect r = cv::Rect(int(std::floor(box.x)), int(std::floor(box.y)), int(std::ceil(box.w)), int(std::ceil(box.h))) &
                     cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (r.width < 2 || r.height < 2) return;  // off-image: an all-zero feature matches nothing
  cv::Mat hsv;
  cv::cvtColor(bgr(r), hsv, cv::COLOR_BGR2HSV);
  const int hb = cfg_.histogram.hue_bins, sb = cfg_.histogram.sat_bins, vb = cfg_.histogram.val_bins;
  // Direct binning is cheaper than cv::calcHist for two small histograms.
  const int split = hsv.rows / 2;
  for (int y = 0; y < hsv.rows; ++y) {
    float* hist = out.data() + (y < split ? 0 : half);
    const cv::Vec3b* row = hsv.ptr<cv::Vec3b>(y);
    for (int x = 0; x < hsv.cols; ++x) {
      const int h = row[x][0] * hb / 180, s = row[x][1] * sb / 256, v = row[x][2] * vb / 256;
      hist[(std::min(h, hb - 1) * sb + s) * vb + v] += 1.f;
    }
  }
  // L1-normalise each half, take square roots, then L2-normalise the whole.
  for (int part = 0; part < 2; ++part) {
    float* hist = out.data() + part * half;
    double sum = 0;
    for (std::size_t i = 0; i < half; ++i) sum += hist[i];
    if (sum <= 0) continue;
    for (std::size_t i = 0; i < half; ++i) hist[i] = float(std::sqrt(hist[i] / sum));
  }
  double norm = 0;
  for (float f : out) norm += double(f) * f;
  if (norm > 0) {
    const float inv = float(1.0 / std::sqrt(norm));
    for (float& f : out) f *= inv;
  }
}

void ColorHistogramExtractor::extract(const cv::Mat& bgr, std::vector<Detection>& dets) const {
  if (bgr.empty() || dets.empty()) return;
  tsan_release(&dets);  // oneTBB's handoffs are invisible to TSan (core/tsan.h)
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, dets.size(), std::size_t(cfg_.histogram.grain)),
                    tsan_task(&dets, [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i != range.end(); ++i) compute(bgr, dets[i].box, dets[i].feature);
                    }));
  tsan_acquire(&dets);
}

namespace {

// The registry of feature kinds: appearance_kinds() lists it, make_appearance_extractor() builds from it.
struct AppearanceKind {
  const char* name;
  std::unique_ptr<AppearanceExtractor> (*make)(const FeaturesConfig&);
};
const AppearanceKind kAppearanceKinds[] = {
    {"histogram",
     [](const FeaturesConfig& c) -> std::unique_ptr<AppearanceExtractor> {
       return std::make_unique<ColorHistogramExtractor>(c);
     }},
    {"cnn",
     [](const FeaturesConfig& c) -> std::unique_ptr<AppearanceExtractor> {
       return std::make_unique<CnnAppearanceExtractor>(c);
     }},
    {"none", [](const FeaturesConfig&) -> std::unique_ptr<AppearanceExtractor> { return nullptr; }},
};

}  // namespace

std::vector<std::string> appearance_kinds() { return registry_names(kAppearanceKinds); }

std::unique_ptr<AppearanceExtractor> make_appearance_extractor(const FeaturesConfig& cfg) {
  validate(cfg);
  return find_entry(kAppearanceKinds, cfg.kind, "features.kind").make(cfg);
}

}  // namespace cuetrack
