// Features stage: an appearance vector for every detection of a frame,
// computed in parallel across detections (oneTBB).
//
//   FramePacket{image, detections} --extract--> detections[i].feature (L2-normalised)
//
// Frames without pixels are left untouched (features stay empty, and the
// cue scoring drops the appearance term).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "pipeline/frame.h"

namespace cuetrack {

struct FeaturesConfig {
  std::string kind = "histogram";  // histogram | cnn | none
  int hue_bins = 8;                // histogram: bins per channel, per body half
  int sat_bins = 4;
  int val_bins = 4;
  int grain = 4;                   // detections per parallel task

  // kind: cnn (cnn_appearance.h, docs/learned-model.md): an ONNX re-ID model through cv::dnn.
  // Input value of channel c = (pixel * scale - mean[c]) / std[c], NCHW float32.
  // The defaults are the project's CNN (models/appearance_cnn_b1.onnx, the one kept in git: RGB
  // 0..255, normalisation inside the graph; appearance_cnn_b16.onnx with batch 16 when generated);
  // e.g. OSNet: input 128 x 256, scale 1/255, ImageNet mean/std, batch 1.
  std::string model = "models/appearance_cnn_b1.onnx";
  int input_width = 64;
  int input_height = 128;
  int batch = 1;                   // the ONNX file's batch size (fixed batch: the last batch is padded)
  bool rgb = true;                 // feed channels as RGB (true) or BGR
  double scale = 1.0;
  std::vector<double> mean = {0.0, 0.0, 0.0};
  std::vector<double> stddev = {1.0, 1.0, 1.0};  // config key "std"
  int nets = 2;                    // cv::dnn::Net instances (batches run in parallel, one net per worker)
  std::string engine = "auto";     // auto | native | xnnpack | opencv (cnn_appearance.h)

  bool operator==(const FeaturesConfig&) const = default;
};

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
