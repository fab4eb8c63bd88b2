// pipeline/detection/det_file: det.txt input (DetFileDetector).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <unistd.h>

#include "core/error.h"
#include "pipeline/detection/det_file.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
namespace fs = std::filesystem;

using cuetrack::testing::message_of;

namespace {

// A file in the test's temp folder, removed when the test ends.
struct TempFile {
  fs::path path;
  explicit TempFile(const std::string& name, const std::string& text) {
    path = fs::temp_directory_path() / ("cuetrack_det_" + std::to_string(::getpid()) + "_" + name);
    std::ofstream(path) << text;
  }
  ~TempFile() { fs::remove(path); }
  std::string str() const { return path.string(); }
};

}  // namespace

TEST(DetFileDetector, ReturnsEachFramesBoxesInFileOrder) {
  // Frames out of order and with gaps, as files merged from shards can be.
  TempFile f("order.txt",
             "3,-1,10,20,30,40,0.9,-1,-1,-1\n"
             "1,-1,1,2,3,4,5.5,-1,-1,-1\n"
             "# comment\n"
             "1,-1,5,6,7,8,-0.3,-1,-1,-1\n"
             "6,-1,0,0,10,10,1\n");
  DetFileDetector d(f.str());
  EXPECT_EQ(d.last_frame(), 6);
  EXPECT_EQ(d.total(), 4u);
  cv::Mat none;
  auto f1 = d.detect(none, 1);
  ASSERT_EQ(f1.size(), 2u);
  EXPECT_EQ(f1[0].box, (Box{1, 2, 3, 4}));
  EXPECT_DOUBLE_EQ(f1[0].score, 5.5);
  EXPECT_EQ(f1[1].box, (Box{5, 6, 7, 8}));
  EXPECT_DOUBLE_EQ(f1[1].score, -0.3);  // negative ACF/DPM scores are kept by default
  EXPECT_TRUE(d.detect(none, 2).empty());
  ASSERT_EQ(d.detect(none, 3).size(), 1u);
  EXPECT_EQ(d.detect(none, 3)[0].box, (Box{10, 20, 30, 40}));
  EXPECT_TRUE(d.detect(none, 4).empty());
  EXPECT_EQ(d.detect(none, 6).size(), 1u);
  EXPECT_TRUE(d.detect(none, 7).empty());   // beyond the file
  EXPECT_TRUE(d.detect(none, 0).empty());   // not a frame
  EXPECT_TRUE(d.detect(none, -5).empty());
}

TEST(DetFileDetector, MinScoreDropsOnlyLowerScores) {
  TempFile f("score.txt", "1,-1,0,0,10,10,-0.5\n1,-1,0,0,10,10,0.0\n1,-1,0,0,10,10,2\n");
  DetFileDetector d(f.str(), 0.0);
  auto v = d.detect(cv::Mat(), 1);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_DOUBLE_EQ(v[0].score, 0.0);
  EXPECT_DOUBLE_EQ(v[1].score, 2.0);
}

TEST(DetFileDetector, MalformedLineNamesFileAndLine) {
  TempFile f("bad.txt", "1,-1,0,0,10,10,1\n2,-1,0,0,10,10,1\n3,-1,zero,0,10,10,1\n");
  std::string msg = message_of([&] { DetFileDetector d(f.str()); });
  EXPECT_NE(msg.find(f.str() + ":3:"), std::string::npos) << msg;
}

TEST(DetFileDetector, TruncatedLastLineIsRefusedNamingFileAndLine) {
  // The last line cut mid-field, in the height: it would parse as a box 4
  // pixels high with a default score; the missing score gives it away.
  TempFile cut("cut.txt", "1,-1,10,10,20,40,0.9,-1,-1,-1\n2,-1,11,10,20,40,0.8,-1,-1,-1\n3,-1,12,10,20,4");
  std::string msg = message_of([&] { DetFileDetector d(cut.str()); });
  EXPECT_NE(msg.find(cut.str() + ":3: 6 columns, no score, where line 1 has one"), std::string::npos) << msg;
  // Cut in the middle of the last field ("-" is not a number) and after a comma.
  TempFile dash("dash.txt", "1,-1,10,10,20,40,0.9,-1,-1,-1\n2,-1,11,10,20,40,0.8,-1,-1,-");
  msg = message_of([&] { DetFileDetector d(dash.str()); });
  EXPECT_NE(msg.find(dash.str() + ":2:"), std::string::npos) << msg;
  TempFile comma("comma.txt", "1,-1,10,10,20,40,0.9,-1,-1,-1\n2,-1,11,10,20,40,0.8,");
  msg = message_of([&] { DetFileDetector d(comma.str()); });
  EXPECT_NE(msg.find(comma.str() + ":2:"), std::string::npos) << msg;
  // The same file whole (no final newline) loads; so does one whose lines
  // have no scores at all.
  TempFile whole("whole.txt", "1,-1,10,10,20,40,0.9,-1,-1,-1\n2,-1,11,10,20,40,0.8,-1,-1,-1");
  DetFileDetector d(whole.str());
  EXPECT_EQ(d.total(), 2u);
  TempFile unscored("unscored.txt", "1,-1,10,10,20,40\n2,-1,11,10,20,40\n");
  EXPECT_EQ(DetFileDetector(unscored.str()).total(), 2u);
}

TEST(DetFileDetector, MissingFileNamesThePath) {
  std::string msg = message_of([] { DetFileDetector d("/nonexistent/cuetrack/det.txt"); });
  EXPECT_NE(msg.find("/nonexistent/cuetrack/det.txt"), std::string::npos) << msg;
}

TEST(DetFileDetector, RealSequenceIndexesEveryLine) {
  std::string path = std::string(CUETRACK_SHARED_DIR) + "/data/mot/PETS09-S3MF1/det/det.txt";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  DetFileDetector d(path);
  std::size_t n = 0;
  for (int f = 1; f <= d.last_frame(); ++f) n += d.detect(cv::Mat(), f).size();
  EXPECT_EQ(n, 691u);  // the README's count for this det.txt
  EXPECT_EQ(n, d.total());
}
