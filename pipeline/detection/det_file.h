// DetFileDetector: public detections from a MOTChallenge det.txt.
#pragma once

#include <string>
#include <vector>

#include "pipeline/detection/detector.h"

namespace cuetrack {

class DetFileDetector final : public Detector {
 public:
  // Loads and indexes `path` once. Throws InputError naming file:line for a
  // malformed line or a line without a score in a file whose lines have
  // scores (one cut off mid-line), or the file when it cannot be read. Rows scoring below
  // `min_score` are dropped at load time.
  explicit DetFileDetector(const std::string& path,
                           double min_score = -std::numeric_limits<double>::infinity());

  // That frame's boxes in file order; empty for frames without lines (or
  // beyond the file). Pixels are ignored. O(boxes of that frame).
  std::vector<Detection> detect(const cv::Mat& bgr, int frame) override;
  std::string name() const override { return "file:" + path_; }

  // Highest frame number present (0 for an empty file).
  int last_frame() const { return int(offsets_.size()) - 1; }
  std::size_t total() const { return boxes_.size(); }

 private:
  std::string path_;
  // Boxes sorted by frame; boxes of frame f are [offsets_[f-1], offsets_[f]).
  std::vector<Detection> boxes_;
  std::vector<std::size_t> offsets_;  // size last_frame + 1
};

}  // namespace cuetrack
