#include "pipeline/features/cnn_appearance.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>
#include <random>

#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "core/error.h"
#include "core/tsan.h"
#include "pipeline/nn/native_cnn.h"
#include "pipeline/nn/xnnpack_cnn.h"

namespace cuetrack {

struct CnnAppearanceExtractor::Impl {
  FeaturesConfig cfg;
  std::size_t dim = 0;
  // The net also runs batches smaller than cfg.batch (cv::dnn re-infers the
  // shapes; true of the project's CNN and of most re-ID exports): the last
  // batch then runs unpadded instead of computing up to batch - 1 zero crops.
  bool any_batch = false;
  struct Slot {
    std::mutex m;
    cv::dnn::Net net;
  };
  std::vector<std::unique_ptr<Slot>> pool;
  // features.engine: the native engine (native_cnn.h) or XNNPACK (xnnpack_cnn.h) when one runs the
  // graph (at most one is set), else cv::dnn (the pool).
  std::unique_ptr<NativeCnn> native;
  std::unique_ptr<XnnpackCnn> xnn;

  // One crop through the native engine: chw -> out (dim floats). The scratch is the
  // calling thread's (grown to the largest net it has run, then reused).
  void run_native(const float* chw, float* out) const {
    thread_local std::vector<float> buf;
    if (buf.size() < native->scratch_size()) buf.resize(native->scratch_size());
    native->forward(chw, out, buf.data());
  }

  [[noreturn]] void fail(const std::string& what) const { throw InputError(cfg.model + ": " + what); }

  // Runs one batch (n x 3 x H x W, n = cfg.batch unless any_batch) on some
  // free net; returns the output as n x dim.
  void run(const float* nchw, std::vector<float>& out, std::size_t hint, int n = 0) const {
    if (n <= 0) n = cfg.batch;
    if (native) {
      const std::size_t per = std::size_t(3) * cfg.input_height * cfg.input_width, d = native->output_size();
      out.resize(std::size_t(n) * d);
      for (int i = 0; i < n; ++i) run_native(nchw + std::size_t(i) * per, out.data() + std::size_t(i) * d);
      return;
    }
    if (xnn) {
      out.resize(std::size_t(n) * xnn->output_size());
      try {
        xnn->forward(nchw, std::size_t(n), out.data());
      } catch (const std::runtime_error& e) {
        fail(e.what());
      }
      return;
    }
    const int sz[4] = {n, 3, cfg.input_height, cfg.input_width};
    const cv::Mat blob(4, sz, CV_32F, const_cast<float*>(nchw));
    Slot* s = nullptr;
    std::unique_lock<std::mutex> lock;
    for (std::size_t k = 0; k < pool.size() && !s; ++k) {
      Slot* c = pool[(hint + k) % pool.size()].get();
      std::unique_lock<std::mutex> l(c->m, std::try_to_lock);
      if (l.owns_lock()) s = c, lock = std::move(l);
    }
    if (!s) {
      s = pool[hint % pool.size()].get();
      lock = std::unique_lock<std::mutex>(s->m);
    }
    cv::Mat y;
    try {
      s->net.setInput(blob);
      y = s->net.forward();
    } catch (const cv::Exception& e) {
      fail("forward failed for an input of " + std::to_string(n) + " x 3 x " + std::to_string(cfg.input_height) +
           " x " + std::to_string(cfg.input_width) +
           " (check features.batch, features.input_width/height): " + e.what());
    }
    if (y.depth() != CV_32F || y.total() % std::size_t(n) != 0 || y.total() == 0)
      fail("unexpected output of " + std::to_string(y.total()) + " values for a batch of " + std::to_string(n));
    const float* p = y.isContinuous() ? y.ptr<float>() : nullptr;
    cv::Mat cont;
    if (!p) {
      cont = y.clone();
      p = cont.ptr<float>();
    }
    out.assign(p, p + y.total());
  }
};

std::vector<std::string> cnn_engines() { return {"auto", "native", "xnnpack", "opencv"}; }

CnnAppearanceExtractor::CnnAppearanceExtractor(const FeaturesConfig& cfg) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.cfg = cfg;
  validate(cfg);
  if (cfg.model.empty()) throw InputError("features.model: an ONNX file is needed for kind: cnn");
  std::ifstream f(cfg.model, std::ios::binary);
  if (!f) throw InputError(cfg.model + ": cannot open (features.model)");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::string why;
  if (cfg.engine == "auto" || cfg.engine == "native") {
    s.native = NativeCnn::load(bytes, 3, cfg.input_height, cfg.input_width, &why);
    if (!s.native && cfg.engine == "native")
      throw InputError(cfg.model + ": features.engine: native cannot run this graph (" + why + ")");
  }
  // auto: XNNPACK for the graphs the native engine does not run (depthwise and grouped
  // convolutions, pooling, gates), or when the native engine disagrees with cv::dnn below.
  auto load_xnnpack = [&] {
    s.xnn = XnnpackCnn::load(bytes, 3, cfg.input_height, cfg.input_width, &why);
    if (!s.xnn && cfg.engine == "xnnpack")
      throw InputError(cfg.model + ": features.engine: xnnpack cannot run this graph (" + why + ")");
  };
  if (cfg.engine == "xnnpack" || (cfg.engine == "auto" && !s.native)) load_xnnpack();
  // cv::dnn nets: the engine of kind opencv, and in auto the reference the fast engine is checked against.
  const bool fast = s.native || s.xnn;
  const int nets = cfg.engine == "native" || cfg.engine == "xnnpack" ? 0 : cfg.engine == "auto" && fast ? 1 : cfg.nets;
  for (int k = 0; k < nets; ++k) {
    auto slot = std::make_unique<Impl::Slot>();
    try {
      slot->net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
    } catch (const cv::Exception& e) {
      throw InputError(cfg.model + ": not a model cv::dnn can read (features.model): " + e.what());
    }
    if (slot->net.empty()) throw InputError(cfg.model + ": empty network (features.model)");
    slot->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    slot->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    s.pool.push_back(std::move(slot));
  }
  if (fast && !s.pool.empty()) {
    // auto: the fast engine must agree with cv::dnn on a fixed pseudo-random batch of
    // pixels (through the configured normalisation), else the next one (native, XNNPACK,
    // cv::dnn) runs the model.
    const std::size_t plane = std::size_t(cfg.input_height) * cfg.input_width;
    std::vector<float> in(std::size_t(cfg.batch) * 3 * plane), ref, got;
    std::mt19937 rng(12345);
    std::uniform_real_distribution<double> pix(0.0, 255.0);
    for (std::size_t i = 0; i < in.size(); ++i) {
      const std::size_t ch = (i / plane) % 3;
      in[i] = float((pix(rng) * cfg.scale - cfg.mean[ch]) / cfg.stddev[ch]);
    }
    std::unique_ptr<NativeCnn> native = std::move(s.native);
    std::unique_ptr<XnnpackCnn> xnn = std::move(s.xnn);
    s.run(in.data(), ref, 0);  // cv::dnn
    s.native = std::move(native), s.xnn = std::move(xnn);
    auto agrees = [&] {
      s.run(in.data(), got, 0);
      if (got.size() != ref.size()) return false;
      double scale = 0;
      for (float v : ref) scale = std::max(scale, double(std::abs(v)));
      for (std::size_t i = 0; i < ref.size(); ++i)
        if (!(std::abs(double(got[i]) - ref[i]) <= 1e-4 * (1.0 + scale))) return false;
      return true;
    };
    bool same = agrees();
    if (!same && s.native) {  // then XNNPACK
      s.native.reset();
      load_xnnpack();
      same = s.xnn && agrees();
    }
    if (!same) {  // fall back: the full cv::dnn pool
      s.xnn.reset();
      for (int k = 1; k < cfg.nets; ++k) {
        auto slot = std::make_unique<Impl::Slot>();
        slot->net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
        slot->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
        slot->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
        s.pool.push_back(std::move(slot));
      }
    } else {
      s.pool.clear();  // not needed any more
    }
  }
  // One zero batch: checks the input size and learns the output size.
  std::vector<float> zeros(std::size_t(cfg.batch) * 3 * cfg.input_height * cfg.input_width, 0.f), out;
  s.run(zeros.data(), out, 0);
  s.dim = out.size() / std::size_t(cfg.batch);
  // Does it take one crop as well? Same zero input: the row must match.
  if (cfg.batch > 1) {
    std::vector<float> one;
    try {
      s.run(zeros.data(), one, 0, 1);
      s.any_batch = one.size() == s.dim && std::equal(one.begin(), one.end(), out.begin(), [](float a, float b) {
                      return std::abs(a - b) <= 1e-4f * (1.f + std::abs(b));
                    });
    } catch (const InputError&) {
      s.any_batch = false;  // a fixed-batch graph: pad
    }
  }
}

CnnAppearanceExtractor::~CnnAppearanceExtractor() = default;

std::size_t CnnAppearanceExtractor::dimension() const { return impl_->dim; }

bool CnnAppearanceExtractor::runs_any_batch() const { return impl_->any_batch; }

std::string CnnAppearanceExtractor::engine() const {
  return impl_->native ? "native" : impl_->xnn ? "xnnpack" : "opencv";
}

void CnnAppearanceExtractor::preprocess(const cv::Mat& bgr, const Box& box, float* chw) const {
  const FeaturesConfig& c = impl_->cfg;
  const int W = c.input_width, H = c.input_height;
  const std::size_t plane = std::size_t(W) * H;
  // As training/data.py: the box rounded to pixels, zero outside the image.
  const int l = int(std::lround(box.x)), t = int(std::lround(box.y));
  const int r = int(std::lround(box.x + box.w)), b = int(std::lround(box.y + box.h));
  cv::Mat resized;
  if (r - l >= 1 && b - t >= 1 && !bgr.empty()) {
    cv::Mat crop(b - t, r - l, CV_8UC3, cv::Scalar::all(0));
    const cv::Rect src = cv::Rect(l, t, r - l, b - t) & cv::Rect(0, 0, bgr.cols, bgr.rows);
    if (src.area() > 0) bgr(src).copyTo(crop(cv::Rect(src.x - l, src.y - t, src.width, src.height)));
    const bool shrink = crop.cols > W || crop.rows > H;
    cv::resize(crop, resized, cv::Size(W, H), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  } else {
    resized = cv::Mat(H, W, CV_8UC3, cv::Scalar::all(0));
  }
  float a[3], o[3];
  for (int ch = 0; ch < 3; ++ch) {
    a[ch] = float(c.scale / c.stddev[std::size_t(ch)]);
    o[ch] = float(-c.mean[std::size_t(ch)] / c.stddev[std::size_t(ch)]);
  }
  for (int y = 0; y < H; ++y) {
    const cv::Vec3b* row = resized.ptr<cv::Vec3b>(y);
    for (int x = 0; x < W; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        const int src = c.rgb ? 2 - ch : ch;  // the image is BGR
        chw[std::size_t(ch) * plane + std::size_t(y) * W + x] = float(row[x][src]) * a[ch] + o[ch];
      }
  }
}

void CnnAppearanceExtractor::forward_raw(const float* nchw, std::vector<float>& out) const { impl_->run(nchw, out, 0); }

void CnnAppearanceExtractor::embed(const float* nchw, std::size_t n, std::vector<std::vector<float>>& out) const {
  const Impl& s = *impl_;
  const std::size_t B = std::size_t(s.cfg.batch);
  const std::size_t per = std::size_t(3) * s.cfg.input_height * s.cfg.input_width;
  out.resize(n);
  auto normalise = [&](const float* row, std::vector<float>& f) {
    double ss = 0;
    for (std::size_t d = 0; d < s.dim; ++d) ss += double(row[d]) * row[d];
    const float inv = float(1.0 / std::sqrt(ss + 1e-12));
    f.resize(s.dim);
    for (std::size_t d = 0; d < s.dim; ++d) f[d] = row[d] * inv;
  };
  if (s.native) {  // one crop per task: the result does not depend on the batch or the thread count
    tsan_release(&out);
    tbb::parallel_for(std::size_t(0), n, tsan_task(&out, [&](std::size_t i) {
      std::vector<float> y(s.dim);
      s.run_native(nchw + i * per, y.data());
      normalise(y.data(), out[i]);
    }));
    tsan_acquire(&out);
    return;
  }
  const std::size_t nb = (n + B - 1) / B;
  if (s.xnn) {  // batches of up to B crops, any size: never padded
    tsan_release(&out);
    tbb::parallel_for(std::size_t(0), nb, tsan_task(&out, [&](std::size_t k) {
      const std::size_t first = k * B, count = std::min(B, n - first);
      std::vector<float> y;
      s.run(nchw + first * per, y, k, int(count));
      for (std::size_t i = 0; i < count; ++i) normalise(y.data() + i * s.dim, out[first + i]);
    }));
    tsan_acquire(&out);
    return;
  }
  tsan_release(&out);  // oneTBB's handoffs are invisible to TSan (core/tsan.h)
  tbb::parallel_for(std::size_t(0), nb, tsan_task(&out, [&](std::size_t k) {
    const std::size_t first = k * B, count = std::min(B, n - first);
    std::vector<float> in, y;
    const float* src = nchw + first * per;
    if (count < B && s.any_batch) {
      s.run(src, y, k, int(count));
    } else if (count < B) {  // pad the last batch
      in.assign(B * per, 0.f);
      std::memcpy(in.data(), src, count * per * sizeof(float));
      src = in.data();
      s.run(src, y, k);
    } else {
      s.run(src, y, k);
    }
    for (std::size_t i = 0; i < count; ++i) normalise(y.data() + i * s.dim, out[first + i]);
  }));
  tsan_acquire(&out);
}

void CnnAppearanceExtractor::extract(const cv::Mat& bgr, std::vector<Detection>& dets) const {
  if (bgr.empty() || dets.empty()) return;
  const Impl& s = *impl_;
  const std::size_t per = std::size_t(3) * s.cfg.input_height * s.cfg.input_width;
  std::vector<float> blob(dets.size() * per);
  tsan_release(&blob);
  tbb::parallel_for(std::size_t(0), dets.size(),
                    tsan_task(&blob, [&](std::size_t i) { preprocess(bgr, dets[i].box, blob.data() + i * per); }));
  tsan_acquire(&blob);
  std::vector<std::vector<float>> f;
  embed(blob.data(), dets.size(), f);
  for (std::size_t i = 0; i < dets.size(); ++i) dets[i].feature = std::move(f[i]);
}

}  // namespace cuetrack
