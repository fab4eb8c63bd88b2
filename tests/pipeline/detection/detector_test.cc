// pipeline/detection/detector: make_detector builds each kind, and bad
// values name their key.
#include "pipeline/detection/detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <unistd.h>

#include "tests/support/input_error.h"

using namespace cuetrack;
namespace fs = std::filesystem;

TEST(MakeDetector, BuildsEachKind) {
  const fs::path f = fs::temp_directory_path() / ("cuetrack_detector_" + std::to_string(::getpid()) + ".txt");
  std::ofstream(f) << "1,-1,0,0,10,10,1\n";
  DetectorConfig c;
  c.kind = "file";
  c.det_file = f.string();
  auto d = make_detector(c);
  fs::remove(f);
  EXPECT_EQ(d->detect(cv::Mat(), 1).size(), 1u);
  EXPECT_NE(d->name().find("file"), std::string::npos);
  EXPECT_EQ(make_detector(DetectorConfig{})->name(), "builtin");  // the default
  EXPECT_TRUE(std::isinf(DetectorConfig{}.min_score) && DetectorConfig{}.min_score < 0);  // no assumed threshold
}

TEST(MakeDetector, BadValuesNameTheKey) {
  auto msg_for = [](auto edit) {
    DetectorConfig c;
    edit(c);
    return cuetrack::testing::message_of([&] { make_detector(c); });
  };
  std::string m = msg_for([](DetectorConfig& c) { c.kind = "x"; });
  EXPECT_NE(m.find("detector.kind: unknown 'x' (known: file, builtin, darknet)"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.kind = "file"; });
  EXPECT_NE(m.find("detector.det_file"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.min_score = std::nan(""); });
  EXPECT_NE(m.find("detector.min_score"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.scale = 0; });
  EXPECT_NE(m.find("detector.builtin.scale"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.scale = 1.5; });
  EXPECT_NE(m.find("detector.builtin.scale"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.history = 0; });
  EXPECT_NE(m.find("detector.builtin.history"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.aspect = 0.5; });
  EXPECT_NE(m.find("detector.builtin.aspect"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.min_fill = 2; });
  EXPECT_NE(m.find("detector.builtin.min_fill"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.max_height = 10; });  // below min_height
  EXPECT_NE(m.find("detector.builtin.max_height"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.background_ratio = 0; });
  EXPECT_NE(m.find("detector.builtin.background_ratio"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.var_threshold = std::numeric_limits<double>::infinity(); });
  EXPECT_NE(m.find("detector.builtin.var_threshold"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) {
    c.builtin.learn_perspective = false;
    c.builtin.persp_a = 5;  // heights growing 5x faster than feet move: no camera does that
    c.builtin.persp_b = 10;
  });
  EXPECT_NE(m.find("detector.builtin.persp_a"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.pad_x = -0.1; });
  EXPECT_NE(m.find("detector.builtin.pad_x"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.builtin.max_learning_rate = 0; });
  EXPECT_NE(m.find("detector.builtin.max_learning_rate"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) { c.kind = "darknet"; });
  EXPECT_NE(m.find("detector.darknet.cfg: required when detector.kind is 'darknet'"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) {
    c.kind = "darknet";
    c.darknet.cfg = "a.cfg";
    c.darknet.weights = "a.weights";
    c.darknet.input = 100;
  });
  EXPECT_NE(m.find("detector.darknet.input: must be a positive multiple of 32, got 100"), std::string::npos) << m;
  m = msg_for([](DetectorConfig& c) {
    c.kind = "darknet";
    c.darknet.cfg = "/nonexistent/a.cfg";
    c.darknet.weights = "/nonexistent/a.weights";
  });
  // The words of config validation's file check (docs/detector.md quotes them).
  EXPECT_NE(m.find("detector.darknet.cfg: cannot open '/nonexistent/a.cfg' (no such file)"), std::string::npos) << m;
  // The darknet section is checked when the kind is darknet (DarknetDetector checks it whatever the kind).
  m = msg_for([](DetectorConfig& c) { c.darknet.nms = 0; });
  EXPECT_EQ(m, cuetrack::testing::kNoInputError) << m;
}
