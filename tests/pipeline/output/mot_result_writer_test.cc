#include "pipeline/output/mot_result_writer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/mot_format.h"

using namespace cuetrack;
namespace fs = std::filesystem;

TEST(MotResultWriter, WritesOnlyTrackedTargetsAndFlushesEachFrame) {
  const fs::path path = fs::temp_directory_path() / "cuetrack_sink_test" / "res.txt";
  fs::remove_all(path.parent_path());
  MotResultWriter w(path.string());  // creates the folder
  FramePacket p;
  p.frame = 4;
  p.tracks = {{1, {10, 20, 30, 60}, 0.9, TrackState::Tracked},
              {2, {50, 20, 30, 60}, 0.5, TrackState::Tentative},
              {3, {90, 20, 30, 60}, 0.4, TrackState::Lost}};
  w.consume(p);
  EXPECT_EQ(w.rows_written(), 1u);
  // Readable before the writer is closed: each frame is flushed.
  auto rows = read_mot_file(path.string());
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].frame, 4);
  EXPECT_EQ(rows[0].id, 1);
  EXPECT_DOUBLE_EQ(rows[0].box.h, 60);
  fs::remove_all(path.parent_path());
}

TEST(MotResultWriter, UnwritablePathIsAnInputError) {
  EXPECT_THROW(MotResultWriter("/proc/cuetrack/res.txt"), InputError);
}

TEST(MotResultWriter, FullDiskIsReported) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "/dev/full not available";
  MotResultWriter w("/dev/full");
  FramePacket p;
  p.frame = 1;
  p.tracks.assign(2000, TrackOutput{1, {1, 2, 3, 4}, 1.0, TrackState::Tracked});
  EXPECT_THROW(w.consume(p), std::runtime_error);
}
