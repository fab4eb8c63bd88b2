#include "core/seqinfo.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;
namespace fs = std::filesystem;

TEST(SeqInfo, ReadsSharedSequence) {
  const std::string dir = std::string(CUETRACK_SHARED_DIR) + "/data/mot/TUD-Campus";
  if (!is_mot_sequence(dir)) GTEST_SKIP() << "shared data not found at " << dir;
  SeqInfo s = read_seqinfo(dir + "/seqinfo.ini");
  EXPECT_EQ(s.name, "TUD-Campus");
  EXPECT_EQ(s.length, 71);
  EXPECT_EQ(s.width, 640);
  EXPECT_EQ(s.height, 480);
  EXPECT_DOUBLE_EQ(s.frame_rate, 25);
}

TEST(SeqInfo, BadValueNamesKeyAndLine) {
  const fs::path p = fs::temp_directory_path() / "cuetrack_seqinfo_test.ini";
  std::ofstream(p) << "[Sequence]\nname=x\nseqLength=abc\n";
  const std::string m = message_of([&] { read_seqinfo(p.string()); });
  EXPECT_NE(m.find(":3: key 'seqLength'"), std::string::npos) << m;
  fs::remove(p);
}

TEST(SeqInfo, ParsesTextWithCrlfSectionsAndComments) {
  SeqInfo s = parse_seqinfo("[Sequence]\r\nname = TUD\r\n; c\n# c\nframeRate=12.5\nseqLength=71\nimWidth=640\n"
                            "imHeight=480\nimExt=.png\nimDir=frames\nother=1",
                            "seqinfo.ini");
  EXPECT_EQ(s.name, "TUD");
  EXPECT_DOUBLE_EQ(s.frame_rate, 12.5);
  EXPECT_EQ(s.length, 71);
  EXPECT_EQ(s.width, 640);
  EXPECT_EQ(s.height, 480);
  EXPECT_EQ(s.im_ext, ".png");
  EXPECT_EQ(s.im_dir, "frames");
}

// Found while writing tests/fuzz/seqinfo_fuzz (its seed
// corpus/seqinfo_fuzz/out_of_range.ini): int(std::stod(...)) of "1e20",
// "nan" or "inf" is undefined behaviour (UBSan: float-cast-overflow), and a
// negative size or length was accepted. Each is now an InputError naming the
// line and key.
TEST(SeqInfo, OutOfRangeNumbersAreInputErrors) {
  auto message = [](const std::string& text) { return message_of([&] { parse_seqinfo(text, "s.ini"); }); };
  EXPECT_EQ(message("imWidth=1e20\n"), "s.ini:1: key 'imWidth' must be an integer in 0..2147483647, got '1e20'");
  EXPECT_EQ(message("name=x\nseqLength=nan\n"), "s.ini:2: key 'seqLength' is not a number: 'nan'");
  EXPECT_EQ(message("imHeight=inf\n"), "s.ini:1: key 'imHeight' is not a number: 'inf'");
  EXPECT_EQ(message("imHeight=-1\n"), "s.ini:1: key 'imHeight' must be an integer in 0..2147483647, got '-1'");
  EXPECT_EQ(message("seqLength=2.5\n"), "s.ini:1: key 'seqLength' must be an integer in 0..2147483647, got '2.5'");
  EXPECT_EQ(message("frameRate=-25\n"), "s.ini:1: key 'frameRate' must be >= 0, got '-25'");
  EXPECT_EQ(message("frameRate=1e999\n"), "s.ini:1: key 'frameRate' is not a number: '1e999'");
  EXPECT_EQ(message("frameRate=\n"), "s.ini:1: key 'frameRate' is not a number: ''");
  EXPECT_EQ(message("novalue\n"), "s.ini:1: expected key=value");
}

TEST(SeqInfo, MissingNameDefaultsToTheFolder) {
  const fs::path dir = fs::temp_directory_path() / "cuetrack_seqinfo_name" / "SEQ-7";
  fs::create_directories(dir);
  std::ofstream(dir / "seqinfo.ini") << "[Sequence]\nseqLength=3\n";
  SeqInfo s = read_seqinfo((dir / "seqinfo.ini").string());
  EXPECT_EQ(s.name, "SEQ-7");
  EXPECT_EQ(s.length, 3);
  fs::remove_all(dir.parent_path());
}
