#include "pipeline/detection/builtin.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <string>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include "core/error.h"

namespace cuetrack {
namespace {

// Box heights outside [kMinFit, kMaxFit] x expected are not one person (a
// bag, a limb, noise; or an unsplittable crowd) once perspective is known.
constexpr double kMinFit = 0.5;
constexpr double kMaxFit = 1.8;
// A blob is split when wider (taller) than this many expected persons.
constexpr double kSplitWidth = 1.3;
constexpr double kSplitHeight = 1.25;
// Perspective samples kept (ring buffer) and the inlier band of the refit.
constexpr std::size_t kMaxSamples = 600;
constexpr double kInlierBand = 0.25;
// Frames before blobs may teach the perspective model.
constexpr long kLearnAfter = 15;

struct Sample {
  double y, h;  // bottom row and height, full-frame pixels
};

}  // namespace

void validate(const BuiltinDetectorConfig& c) { validate_options("detector.builtin", c); }

struct BuiltinDetector::Impl {
  BuiltinDetectorConfig cfg;
  double min_score;
  cv::Ptr<cv::BackgroundSubtractorMOG2> mog;
  cv::Size full_size;  // size of the frames the model was built for
  long frames_seen = 0;
  cv::Mat small, fg, mask, tmp;
  cv::Mat labels, stats, centroids;
  cv::Mat open_kernel, close_kernel;
  // Perspective, in full-frame pixels.
  std::deque<Sample> samples;
  bool persp_ok = false;
  double pa = 0, pb = 0;
  double lo_y = 0;  // lowest (smallest) bottom row the model was fitted on

  Impl(const BuiltinDetectorConfig& c, double ms) : cfg(c), min_score(ms) {
    validate(cfg);
    if (!cfg.learn_perspective && (cfg.persp_a != 0 || cfg.persp_b != 0)) {
      persp_ok = true;
      pa = cfg.persp_a;
      pb = cfg.persp_b;
      lo_y = 0;
    }
    // Kernels scale with the work resolution so the same physical gaps close.
    int kx = std::max(1, int(std::lround(4 * cfg.scale))) | 1;
    int ky = std::max(3, int(std::lround(18 * cfg.scale))) | 1;
    open_kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
    close_kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(kx, ky));
  }

  void reset(cv::Size size) {
    full_size = size;
    frames_seen = 0;
    mog = cv::createBackgroundSubtractorMOG2(cfg.history, cfg.var_threshold, cfg.detect_shadows);
    mog->setBackgroundRatio(cfg.background_ratio);
    if (cfg.learn_perspective) {
      samples.clear();
      persp_ok = false;
    }
  }

  // Expected height (work pixels) of a person whose box ends at work row yb;
  // <= 0 where unknown.
  double expected_h(double yb) const {
    if (!persp_ok) return 0;
    double yf = yb / cfg.scale;
    if (cfg.learn_perspective && yf < lo_y - 0.1 * full_size.height) return 0;  // beyond the fitted range
    double h = pa * yf + pb;
    return h >= 0.5 * cfg.min_height ? h * cfg.scale : 0;
  }

  // Smallest rectangle holding the foreground pixels of `r` (empty if none).
  cv::Rect tighten(const cv::Rect& r) const {
    int x0 = r.x + r.width, x1 = r.x - 1, y0 = r.y + r.height, y1 = r.y - 1;
    for (int y = r.y; y < r.y + r.height; ++y) {
      const uchar* row = mask.ptr<uchar>(y);
      for (int x = r.x; x < r.x + r.width; ++x)
        if (row[x]) {
          x0 = std::min(x0, x); x1 = std::max(x1, x);
          y0 = std::min(y0, y); y1 = std::max(y1, y);
        }
    }
    if (x1 < x0) return {};
    return {x0, y0, x1 - x0 + 1, y1 - y0 + 1};
  }

  int count(const cv::Rect& r) const { return cv::countNonZero(mask(r)); }

  // Splits one blob into person-sized boxes (work pixels), see builtin.h.
  void split(const cv::Rect& r, int depth, std::vector<cv::Rect>& out) const {
    double he = expected_h(r.y + r.height);
    if (he <= 0 || depth > 3) {
      out.push_back(r);
      return;
    }
    double we = he / cfg.aspect;
    if (r.width > kSplitWidth * we) {
      // k people side by side: cut at the emptiest column near each even cut.
      int k = std::max(2, int(std::lround(r.width / we)));
      std::vector<int> col(std::size_t(r.width), 0);
      for (int y = r.y; y < r.y + r.height; ++y) {
        const uchar* row = mask.ptr<uchar>(y);
        for (int x = 0; x < r.width; ++x) col[std::size_t(x)] += row[r.x + x] != 0;
      }
      std::vector<int> cuts{0};
      int reach = std::max(1, int(0.3 * we));
      for (int i = 1; i < k; ++i) {
        int c = int(std::lround(double(i) * r.width / k));
        int best = c;
        for (int x = std::max(cuts.back() + 1, c - reach); x <= std::min(r.width - 1, c + reach); ++x)
          if (col[std::size_t(x)] < col[std::size_t(best)] ||
              (col[std::size_t(x)] == col[std::size_t(best)] && std::abs(x - c) < std::abs(best - c)))
            best = x;
        if (best > cuts.back()) cuts.push_back(best);
      }
      cuts.push_back(r.width);
      for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
        cv::Rect s = tighten({r.x + cuts[i], r.y, cuts[i + 1] - cuts[i], r.height});
        // A strip narrower than the split width cannot re-split sideways;
        // it may still hold two people one behind the other.
        if (!s.empty()) split(s, depth + 1, out);
      }
      return;
    }
    if (r.height > kSplitHeight * he) {
      // One person in front (feet at the blob's bottom), another behind
      // whose feet are hidden: the remainder above keeps its top and gets
      // the height the model predicts for a box starting there.
      int front_h = int(std::lround(he));
      cv::Rect front = tighten({r.x, r.y + r.height - front_h, r.width, front_h});
      if (!front.empty()) out.push_back(front);
      cv::Rect rest = tighten({r.x, r.y, r.width, r.height - front_h});
      if (!rest.empty()) {
        // Solve yb - top = a*yb + b*s (work pixels) for the hidden bottom.
        double a = pa, bs = pb * cfg.scale;
        double yb = a < 0.95 ? (rest.y + bs) / (1 - a) : rest.y + rest.height;
        int bottom = std::clamp(int(std::lround(yb)), rest.y + rest.height, mask.rows);
        out.emplace_back(rest.x, rest.y, rest.width, bottom - rest.y);
      }
      return;
    }
    out.push_back(r);
  }

  void learn(const cv::Rect& r, double fill) {
    // While MOG2 is young (learning at 1/n) people are partly absorbed and
    // leave ghosts: the blobs are pieces, not people.
    if (!cfg.learn_perspective || frames_seen < kLearnAfter) return;
    // Only blobs that look like one whole, upright person teach the model.
    double h = r.height / cfg.scale, w = r.width / cfg.scale;
    if (h < cfg.min_height || fill < 0.45) return;
    double ratio = h / std::max(w, 1.0);
    if (ratio < 0.7 * cfg.aspect || ratio > 1.6 * cfg.aspect) return;
    if (r.x <= 1 || r.y <= 1 || r.x + r.width >= mask.cols - 1 || r.y + r.height >= mask.rows - 1) return;
    // Samples are not gated by the current model: a model learnt from bad
    // early samples would otherwise reject every good one for ever. The
    // inlier refit and the ring buffer deal with outliers instead.
    samples.push_back({(r.y + r.height) / cfg.scale, h});
    if (samples.size() > kMaxSamples) samples.pop_front();
  }

  // Least squares h = a*y + b, then once more on the inliers of the first fit.
  void refit() {
    if (!cfg.learn_perspective || samples.size() < std::size_t(cfg.persp_min_samples)) return;
    double a = 0, b = 0;
    // Samples are weighted by their area: pieces of a person (legs, a head)
    // that pass the shape test are small, whole people are not, so a model
    // learnt from fragments cannot outvote the people it would shatter.
    auto fit = [&](bool inliers_only) {
      double n = 0, sy = 0, sh = 0, syy = 0, syh = 0, lo = 1e18;
      std::size_t count = 0;
      for (const Sample& s : samples) {
        if (inliers_only) {
          double e = a * s.y + b;
          if (e <= 0 || std::fabs(s.h / e - 1) > kInlierBand) continue;
        }
        double w = s.h * s.h;
        n += w; sy += w * s.y; sh += w * s.h; syy += w * s.y * s.y; syh += w * s.y * s.h;
        lo = std::min(lo, s.y);
        ++count;
      }
      if (count < std::size_t(cfg.persp_min_samples) / 2) return false;
      double var = syy / n - (sy / n) * (sy / n);
      // Rows barely spread (people all at one depth): a constant height.
      if (var < 100.0) {
        a = 0;
        b = sh / n;
      } else {
        a = (syh / n - (sy / n) * (sh / n)) / var;
        b = sh / n - a * sy / n;
      }
      lo_y = lo;
      return true;
    };
    if (!fit(false) || !fit(true)) return;
    // On a ground plane seen by a level pinhole camera at height c, people
    // of height H give h = (H / c) * (y_bottom - y_horizon): a >= 0, below 1
    // for cameras above head height (CCTV, PETS), above 1 for low cameras
    // (TUD-Campus). A negative or huge slope is noise.
    if (!(a > -0.2 && a < 4.0) || a * lo_y + b <= 0) return;
    pa = a;
    pb = b;
    persp_ok = true;
  }

  std::vector<Detection> detect(const cv::Mat& bgr) {
    if (bgr.empty()) throw InputError("detector.kind: 'builtin' needs pixels, but the source has none (use kind=file)");
    if (bgr.type() != CV_8UC3) throw InputError("detector.kind: 'builtin' needs 8-bit BGR frames");
    if (!mog || bgr.size() != full_size) reset(bgr.size());

    if (cfg.scale < 1)
      cv::resize(bgr, small, cv::Size(), cfg.scale, cfg.scale, cv::INTER_AREA);
    else
      small = bgr;
    ++frames_seen;
    // MOG2's own rate is 1/min(n, history); cap it so that a few frames of
    // people passing do not become background.
    double rate = std::min(cfg.max_learning_rate, 1.0 / double(std::min<long>(frames_seen, cfg.history)));
    mog->apply(small, fg, rate);
    // 255 = foreground, 127 = shadow (dropped), 0 = background.
    cv::threshold(fg, mask, 200, 255, cv::THRESH_BINARY);
    cv::morphologyEx(mask, tmp, cv::MORPH_OPEN, open_kernel);
    cv::morphologyEx(tmp, mask, cv::MORPH_CLOSE, close_kernel);
    if (frames_seen <= cfg.warmup_frames) return {};

    int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    double min_h = cfg.min_height * cfg.scale;
    std::vector<cv::Rect> blobs;
    for (int i = 1; i < n; ++i) {
      const int* s = stats.ptr<int>(i);
      cv::Rect r(s[cv::CC_STAT_LEFT], s[cv::CC_STAT_TOP], s[cv::CC_STAT_WIDTH], s[cv::CC_STAT_HEIGHT]);
      // Fragments smaller than a third of the smallest person are noise, but
      // pieces of a body may be merged below, so keep them until then.
      if (r.height < min_h / 3 && r.width < min_h / 3) continue;
      blobs.push_back(r);
    }
    merge_fragments(blobs);

    std::vector<cv::Rect> boxes;
    for (const cv::Rect& r : blobs) {
      std::size_t before = boxes.size();
      split(r, 0, boxes);
      if (boxes.size() == before + 1 && boxes.back() == r) learn(r, double(count(r)) / r.area());
    }
    refit();

    std::vector<Detection> out;
    double max_h = cfg.max_height > 0 ? cfg.max_height : bgr.rows;
    for (const cv::Rect& r : boxes) {
      cv::Rect c = r & cv::Rect(0, 0, mask.cols, mask.rows);
      if (c.empty()) continue;
      double fill = double(count(c)) / double(r.area());
      double h = r.height / cfg.scale;
      if (h < cfg.min_height || h > max_h || fill < cfg.min_fill) continue;
      double fit = 1.0;
      double he = expected_h(r.y + r.height);
      if (he > 0) {
        double q = r.height / he;
        if (q < kMinFit || q > kMaxFit) continue;
        double d = (q - 1) / 0.35;
        fit = std::exp(-0.5 * d * d);
      }
      Detection det;
      double w = r.width / cfg.scale;
      det.box = Box{r.x / cfg.scale - cfg.pad_x * w, r.y / cfg.scale - cfg.pad_y * h, w * (1 + 2 * cfg.pad_x),
                    h * (1 + 2 * cfg.pad_y)};
      det.score = std::min(1.0, fill) * fit;
      if (!(det.score >= min_score)) continue;
      out.push_back(std::move(det));
    }
    return out;
  }

  // Merges blobs stacked vertically (torso over legs, head over shoulders)
  // when the union is still one person tall.
  void merge_fragments(std::vector<cv::Rect>& blobs) const {
    bool changed = true;
    while (changed) {
      changed = false;
      for (std::size_t i = 0; i < blobs.size() && !changed; ++i)
        for (std::size_t j = i + 1; j < blobs.size() && !changed; ++j) {
          const cv::Rect& p = blobs[i];
          const cv::Rect& q = blobs[j];
          int ox = std::min(p.x + p.width, q.x + q.width) - std::max(p.x, q.x);
          if (ox < 0.5 * std::min(p.width, q.width)) continue;
          cv::Rect u = p | q;
          double he = expected_h(u.y + u.height);
          bool fits;
          if (he > 0) {
            fits = u.height <= 1.2 * he && u.width <= 1.3 * he / cfg.aspect;
          } else {
            int gap = std::max(p.y, q.y) - std::min(p.y + p.height, q.y + q.height);
            fits = gap <= 0.25 * u.height && double(u.height) / u.width <= 1.6 * cfg.aspect;
          }
          if (!fits) continue;
          blobs[i] = u;
          blobs.erase(blobs.begin() + std::ptrdiff_t(j));
          changed = true;
        }
    }
  }
};

BuiltinDetector::BuiltinDetector(const BuiltinDetectorConfig& cfg, double min_score)
    : impl_(std::make_unique<Impl>(cfg, min_score)) {}
BuiltinDetector::~BuiltinDetector() = default;

std::vector<Detection> BuiltinDetector::detect(const cv::Mat& bgr, int) { return impl_->detect(bgr); }

bool BuiltinDetector::perspective(double* a, double* b) const {
  if (a) *a = impl_->pa;
  if (b) *b = impl_->pb;
  return impl_->persp_ok;
}

const cv::Mat& BuiltinDetector::last_mask() const { return impl_->mask; }

}  // namespace cuetrack
