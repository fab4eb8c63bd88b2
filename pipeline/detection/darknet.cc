#include "pipeline/detection/darknet.h"

#include <algorithm>
#include <cmath>

#include <opencv2/dnn.hpp>

#include "core/error.h"
#include "core/file_check.h"

namespace cuetrack {

struct DarknetDetector::Impl {
  DarknetDetectorConfig cfg;
  double min_score;
  cv::dnn::Net net;
  std::vector<std::string> outputs;
  cv::Mat blob;
};

DarknetDetector::DarknetDetector(const DarknetDetectorConfig& cfg, double min_score) : impl_(std::make_unique<Impl>()) {
  validate_options("detector.darknet", cfg);  // make_detector checks it only when detector.kind is darknet
  impl_->cfg = cfg;
  impl_->min_score = min_score;
  for (const auto& [key, path] : {std::pair{"cfg", cfg.cfg}, {"weights", cfg.weights}})
    if (const std::string problem = file_problem(path, FileKind::bytes); !problem.empty())
      throw InputError(std::string("detector.darknet.") + key + ": " + problem);
  try {
    impl_->net = cv::dnn::readNetFromDarknet(cfg.cfg, cfg.weights);
  } catch (const cv::Exception& e) {
    throw InputError("detector.darknet.cfg: cannot load '" + cfg.cfg + "' with '" + cfg.weights + "': " + e.what());
  }
  if (impl_->net.empty()) throw InputError("detector.darknet.cfg: '" + cfg.cfg + "' gives an empty network");
  impl_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl_->outputs = impl_->net.getUnconnectedOutLayersNames();
}

DarknetDetector::~DarknetDetector() = default;

std::string DarknetDetector::name() const { return "darknet:" + impl_->cfg.weights; }

std::vector<Detection> DarknetDetector::detect(const cv::Mat& bgr, int) {
  if (bgr.empty()) throw InputError("detector.kind: 'darknet' needs pixels, but the source has none (use kind=file)");
  Impl& m = *impl_;
  const int side = m.cfg.input;
  cv::dnn::blobFromImage(bgr, m.blob, 1.0 / 255, cv::Size(side, side), cv::Scalar(), true, false);
  m.net.setInput(m.blob);
  std::vector<cv::Mat> outs;
  m.net.forward(outs, m.outputs);
  // YOLO region rows: cx, cy, w, h (relative to the input), objectness, classes.
  std::vector<cv::Rect2d> boxes;
  std::vector<float> scores;
  const int col = 5 + m.cfg.person_class;
  for (const cv::Mat& o : outs) {
    if (o.dims != 2 || o.cols <= col) continue;
    for (int r = 0; r < o.rows; ++r) {
      const float* p = o.ptr<float>(r);
      float s = p[col] > 0 && p[4] > 0 ? p[col] : 0.f;  // OpenCV already folds objectness into class columns
      if (s < 0.01f || !(s >= m.min_score)) continue;
      double w = p[2] * bgr.cols, h = p[3] * bgr.rows;
      boxes.emplace_back(p[0] * bgr.cols - w / 2, p[1] * bgr.rows - h / 2, w, h);
      scores.push_back(s);
    }
  }
  std::vector<int> keep;
  cv::dnn::NMSBoxes(boxes, scores, 0.01f, float(m.cfg.nms), keep);
  std::sort(keep.begin(), keep.end());  // deterministic order: network row order
  std::vector<Detection> out;
  for (int i : keep) {
    Detection d;
    d.box = Box{boxes[std::size_t(i)].x, boxes[std::size_t(i)].y, boxes[std::size_t(i)].width, boxes[std::size_t(i)].height};
    d.score = scores[std::size_t(i)];
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace cuetrack
