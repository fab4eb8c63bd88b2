// Appearance features from a CNN (the paper's section 3.2 feature extractor):
// an ONNX re-identification model run through OpenCV's cv::dnn.
//
//   crop the box (clipped; zero outside the image) -> resize to
//   input_width x input_height (area when shrinking, bilinear when growing)
//   -> channels RGB or BGR, (pixel * scale - mean) / std, NCHW float32
//   -> forward in batches of `batch`; the last one runs with just its crops
//      when the net takes smaller batches (checked once), else zero-padded
//   -> feature = output row / ||output row||_2
//
// Engines (features.engine): "native" runs plain convolutional graphs (the
// project's CNNs) with native_cnn.h, one crop per task; "xnnpack" runs
// convolutional graphs with depthwise / grouped convolutions, pooling and
// gates too (XNNPACK, xnnpack_cnn.h), batches of up to `batch` crops per
// task; "opencv" runs any model through cv::dnn; "auto" (default) takes the
// first of native, xnnpack that supports the graph and agrees with cv::dnn
// on a fixed test batch at load, else cv::dnn.
// cv::dnn batches run in parallel (oneTBB), each on its own cv::dnn::Net from
// a pool of `nets` instances: a Net is never used by two threads at once.
#pragma once

#include <memory>
#include <string>

#include "pipeline/features/appearance.h"

namespace cuetrack {

class CnnAppearanceExtractor final : public AppearanceExtractor {
 public:
  // Loads the model and runs one batch to learn the output size. Throws
  // InputError naming the file and the key (features.model, features.input_width, ...).
  explicit CnnAppearanceExtractor(const FeaturesConfig& cfg);
  ~CnnAppearanceExtractor() override;

  void extract(const cv::Mat& bgr, std::vector<Detection>& dets) const override;
  std::size_t dimension() const override;
  std::string name() const override { return "cnn"; }

  // The network input of one crop (3 x input_height x input_width floats, CHW), as extract() builds it.
  void preprocess(const cv::Mat& bgr, const Box& box, float* chw) const;
  // Features of already preprocessed inputs (n x 3 x H x W): out[i] = L2-normalised feature.
  void embed(const float* nchw, std::size_t n, std::vector<std::vector<float>>& out) const;
  // True when the net also runs batches smaller than `batch` (checked at
  // construction): the last batch of a frame is then not padded.
  bool runs_any_batch() const;
  // The engine that runs the model: "native" (native_cnn.h), "xnnpack" (xnnpack_cnn.h) or "opencv" (cv::dnn).
  std::string engine() const;
  // The raw (not normalised) output rows of one batch of `batch` inputs (tests: parity with PyTorch).
  void forward_raw(const float* nchw, std::vector<float>& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cuetrack
