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
  // Checks `cfg` (errors name detector.darknet.*), then loads cfg.cfg and
  // cfg.weights; throws InputError naming the key when they cannot be read
  // ("detector.darknet.cfg: cannot open 'a.cfg' (no such file)", as config
  // validation says) or parsed. Boxes scoring below min_score are dropped.
  DarknetDetector(const DarknetDetectorConfig& cfg, double min_score);
  ~DarknetDetector() override;
  // Score: objectness x class probability, in [0, 1]. Needs pixels.
  std::vector<Detection> detect(const cv::Mat& bgr, int frame) override;
  std::string name() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cuetrack
