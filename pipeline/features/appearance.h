// Features stage: an appearance vector for every detection of a frame,
// computed in parallel across detections (oneTBB).
//
//   FramePacket{image, detections} --extract--> detections[i].feature (L2-normalised)
//
// Frames without pixels are left untouched (features stay empty, and the
// cue scoring drops the appearance term).
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "core/options.h"
#include "pipeline/frame.h"

namespace cuetrack {

// The kinds make_appearance_extractor() builds, from its one registry: histogram, cnn, none.
std::vector<std::string> appearance_kinds();
// The engines a CNN runs on (cnn_appearance.h): auto, native, xnnpack, opencv.
std::vector<std::string> cnn_engines();

// kind: histogram (ColorHistogramExtractor below).
struct HistogramParams {
  int hue_bins = 8;  // bins per channel, per body half
  int sat_bins = 4;
  int val_bins = 4;
  int grain = 4;

  template <class V>
  void visit(V& v) {
    v.field("hue_bins", hue_bins, closed(1, 64), "histogram bins of hue, per body half");
    v.field("sat_bins", sat_bins, closed(1, 64), "bins of saturation");
    v.field("val_bins", val_bins, closed(1, 64), "bins of value");
    v.field("grain", grain, at_least(1), "detections per parallel task");
  }
  bool operator==(const HistogramParams&) const = default;
};

struct FeaturesConfig {
  std::string kind = "histogram";
  HistogramParams histogram;

  // kind: cnn (cnn_appearance.h, docs/learned-model.md): an ONNX re-ID model.
  // Input value of channel c = (pixel * scale - mean[c]) / std[c], NCHW float32.
  // The defaults are the project's CNN (models/appearance_cnn_b1.onnx, the one kept in git: RGB
  // 0..255, normalisation inside the graph; appearance_cnn_b16.onnx with batch 16 when generated);
  // e.g. OSNet: input 128 x 256, scale 1/255, ImageNet mean/std, batch 1.
  std::string model = "models/appearance_cnn_b1.onnx";
  int input_width = 64;
  int input_height = 128;
  int batch = 1;
  bool rgb = true;
  double scale = 1.0;
  std::vector<double> mean = {0.0, 0.0, 0.0};
  std::vector<double> stddev = {1.0, 1.0, 1.0};  // config key "std"
  int nets = 2;
  std::string engine = "auto";

  template <class V>
  void visit(V& v) {
    v.field("kind", kind, Choices{appearance_kinds()},
            "`histogram` (HSV colour histogram of the upper and lower body), `cnn` (an ONNX re-ID network, see "
            "`features.engine`) or `none`");
    // The last argument: the old flat spelling's prefix ("": features.hue_bins was the key of histogram.hue_bins).
    v.section("histogram", histogram, kind == "histogram", "");
    v.field("model", model,
            "`kind: cnn`: the ONNX file (the project's CNN, or a user's own re-ID model; `appearance_cnn_b16.onnx` "
            "is the batch-16 one)");
    v.field("input_width", input_width, closed(4, 4096), "network input width");
    v.field("input_height", input_height, closed(4, 4096), "network input height");
    v.field("batch", batch, closed(1, 1024),
            "the ONNX file's batch size (16 with `appearance_cnn_b16.onnx`); the last batch runs unpadded when the "
            "network takes smaller batches, else it is padded with zeros");
    v.field("rgb", rgb, "feed RGB (true) or BGR");
    v.field("scale", scale, any_number(), "pixel values are multiplied by this before mean/std (not 0)");
    v.check("scale", scale == 0 ? "must be a finite non-zero number" : "");
    v.field("mean", mean, ListOf{3}, "per-channel mean subtracted, in the network's channel order");
    v.check("mean", finite_values(mean, false) ? "" : "values must be finite");
    v.field("std", stddev, ListOf{3}, "per-channel std divided by (C++ field `stddev`)");
    v.check("std", finite_values(stddev, true) ? "" : "values must be finite and non-zero");
    v.field("nets", nets, closed(1, 64),
            "cv::dnn network instances, one per worker (parallel batches; the native engine runs one crop per task)");
    v.field("engine", engine, Choices{cnn_engines()},
            "what runs the CNN: `native` (the project's own engine for plain convolutional graphs: Conv, "
            "BatchNormalization, Relu, Add, GlobalAveragePool, Flatten, Gemm; about 2x faster than cv::dnn on the "
            "project's CNNs), `xnnpack` (Debian's XNNPACK: also depthwise / grouped convolutions, pooling, gates, "
            "e.g. OSNet), `opencv` (cv::dnn, any model), or `auto`: the first of native, xnnpack that supports the "
            "graph and agrees with cv::dnn on a test batch at load, else cv::dnn (docs/learned-model.md, \"CNN "
            "engines\")");
  }
  bool operator==(const FeaturesConfig&) const = default;

 private:
  static bool finite_values(const std::vector<double>& vs, bool non_zero) {
    for (double x : vs)
      if (!std::isfinite(x) || (non_zero && x == 0)) return false;
    return true;
  }
};

// Throws InputError naming the first bad key ("features.histogram.hue_bins: must be in [1, 64], got 0").
void validate(const FeaturesConfig& cfg);

class AppearanceExtractor {
 public:
  virtual ~AppearanceExtractor() = default;
  // Fills `feature` of every detection; must be safe to call concurrently
  // for different frames.
  virtual void extract(const cv::Mat& bgr, std::vector<Detection>& dets) const = 0;
  virtual std::size_t dimension() const = 0;
  virtual std::string name() const = 0;
};

// Colour histogram: HSV histograms of the upper and lower half of the box,
// L1-normalised then square-rooted, so that the dot product of two features
// is their Bhattacharyya coefficient (1 = identical distributions).
class ColorHistogramExtractor final : public AppearanceExtractor {
 public:
  explicit ColorHistogramExtractor(const FeaturesConfig& cfg);
  void extract(const cv::Mat& bgr, std::vector<Detection>& dets) const override;
  std::size_t dimension() const override;
  std::string name() const override { return "histogram"; }
  // One box's feature, written into `out` (resized to dimension()).
  void compute(const cv::Mat& bgr, const Box& box, std::vector<float>& out) const;

 private:
  FeaturesConfig cfg_;
};

// Returns nullptr for kind "none". Throws InputError naming the key.
std::unique_ptr<AppearanceExtractor> make_appearance_extractor(const FeaturesConfig& cfg);

}  // namespace cuetrack
