#include "core/seqinfo.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.h"

using namespace cuetrack;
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
  try {
    read_seqinfo(p.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(":3: key 'seqLength'"), std::string::npos) << e.what();
  }
  fs::remove(p);
}
