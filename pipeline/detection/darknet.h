// DarknetDetector: a user-supplied Darknet (YOLO) person detector run with
// OpenCV's dnn module, for scenes the built-in detector cannot handle
// (moving cameras, people standing still). Opt-in only (detector.kind =
// darknet); cuetrack ships no weights. Tested with Yolo-Fastest 1.1 body.
#pragma once

#include <memory>
#include <string>

#include "pipeline/detection/detector.h"

namespace cuetrack {

class DarknetDetector final : public Detector {
 public:
  // Loads cfg.darknet_cfg / cfg.darknet_weights; throws InputError naming the
  // key when they cannot be read or parsed.
  explicit DarknetDetector(const DetectorConfig& cfg);
  ~DarknetDetector() override;
  // Score: objectness x class probability, in [0, 1]. Needs pixels.
  std::vector<Detection> detect(const cv::Mat& bgr, int frame) override;
  std::string name() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cuetrack
