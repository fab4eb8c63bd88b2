// pipeline/detection/darknet: the opt-in plug-in path, a user-supplied
// Darknet person detector (skipped without the shared model and data).
#include "pipeline/detection/darknet.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/mot_format.h"
#include "pipeline/detection/detection_eval.h"
#include "pipeline/detection/detector.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
namespace fs = std::filesystem;

namespace {

std::vector<Box> boxes_of(const std::vector<Detection>& d) {
  std::vector<Box> b;
  for (const Detection& x : d) b.push_back(x.box);
  return b;
}

}  // namespace

// The detector checks its own section (make_detector only when the kind is darknet), then its files, in the
// words of config validation; without the shared model.
TEST(DarknetDetector, BadParamsAndFilesNameTheKey) {
  using cuetrack::testing::message_of;
  DarknetDetectorConfig d;
  d.cfg = "a.cfg";
  d.weights = "a.weights";
  d.nms = 0;
  EXPECT_EQ(message_of([&] { DarknetDetector x(d, 0.0); }), "detector.darknet.nms: must be in (0, 1], got 0");
  d.nms = 0.45;
  d.weights.clear();
  EXPECT_EQ(message_of([&] { DarknetDetector x(d, 0.0); }),
            "detector.darknet.weights: required when detector.kind is 'darknet'");
  d.weights = "/nonexistent/a.weights";
  EXPECT_EQ(message_of([&] { DarknetDetector x(d, 0.0); }), "detector.darknet.cfg: cannot open 'a.cfg' (no such file)");
  d.cfg = fs::temp_directory_path().string();
  EXPECT_EQ(message_of([&] { DarknetDetector x(d, 0.0); }), "detector.darknet.cfg: '" + d.cfg + "' is not a regular file");
}

TEST(DarknetDetector, UserSuppliedModelFindsPeople) {
  std::string models = std::string(CUETRACK_SHARED_DIR) + "/models";
  std::string img_path = std::string(CUETRACK_SHARED_DIR) + "/data/mot/PETS09-S3MF1/img1/000080.jpg";
  DetectorConfig c;
  c.kind = "darknet";
  c.darknet.cfg = models + "/yolo-fastest-1.1_body.cfg";
  c.darknet.weights = models + "/yolo-fastest-1.1_body.weights";
  c.min_score = 0.3;
  if (!fs::exists(c.darknet.weights) || !fs::exists(img_path)) GTEST_SKIP() << "shared model or data absent";
  cv::setNumThreads(1);
  auto det = make_detector(c);
  cv::Mat img = cv::imread(img_path, cv::IMREAD_COLOR);
  std::vector<Detection> d = det->detect(img, 80);
  std::vector<Box> gt;
  for (const MotRow& r : read_mot_file(std::string(CUETRACK_SHARED_DIR) + "/data/mot/PETS09-S3MF1/gt/gt.txt"))
    if (r.frame == 80) gt.push_back(r.box);
  DetCounts m = match_boxes(gt, boxes_of(d), 0.5);
  EXPECT_GE(m.tp, 3u) << "of " << gt.size() << " people, " << d.size() << " boxes";
  for (const Detection& x : d) EXPECT_GE(x.score, 0.3);
}
