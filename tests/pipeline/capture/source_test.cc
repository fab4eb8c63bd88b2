#include "pipeline/capture/source.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "tests/support/fake_clock.h"
#include "tests/support/input_error.h"
#include "tests/support/mot_sequence.h"

using namespace cuetrack;
using cuetrack::testing::message_of;
namespace fs = std::filesystem;

namespace {
const std::string kMot = std::string(CUETRACK_SHARED_DIR) + "/data/mot";

// What a paced source did, read to its end on a FakeClock.
struct Paced {
  std::vector<Clock::duration> waits;      // each time it waited for, from the first read
  std::vector<int> frames_before;          // the frames read when it began each wait
  std::vector<std::pair<int, int>> seen;   // (segment, frame) of each frame read
};

// Reads `src` on a thread as the pipeline does, advancing `clock` to each
// time the source waits for (never sleeping).
Paced read_paced(FrameSource& src, testing_util::FakeClock& clock) {
  Paced out;
  std::atomic<int> n{0};
  std::atomic<bool> done{false};
  std::vector<std::pair<int, int>> seen;
  std::thread reader([&] {
    FramePacket p;
    while (src.read(p)) {
      seen.emplace_back(p.segment, p.frame);
      ++n;
    }
    done = true;
  });
  const auto t0 = clock.now();
  while (!done) {
    const auto wake = clock.next_wakeup(std::chrono::milliseconds(50));  // empty while it reads a frame
    if (!wake) continue;
    out.waits.push_back(*wake - t0);
    out.frames_before.push_back(n.load());
    clock.advance_to(*wake);
  }
  reader.join();
  out.seen = std::move(seen);
  return out;
}

// The period of `fps` as the source computes it, and k of them.
std::vector<Clock::duration> periods(double fps, int k) {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps));
  std::vector<Clock::duration> out;
  for (int i = 1; i <= k; ++i) out.push_back(i * period);
  return out;
}

// A fresh folder `name` under the temp dir holding f0.png .. f<n-1>.png, 8 x 8, image i of blue i * 50.
fs::path image_folder(const std::string& name, int n) {
  const fs::path dir = fs::temp_directory_path() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int i = 0; i < n; ++i)
    cv::imwrite((dir / ("f" + std::to_string(i) + ".png")).string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(i * 50, 0, 0)));
  return dir;
}

std::vector<int> one_to(int k) {
  std::vector<int> out;
  for (int i = 1; i <= k; ++i) out.push_back(i);
  return out;
}
}  // namespace

TEST(Source, ResolvesKinds) {
  EXPECT_EQ(resolve_source_kind("rtsp://127.0.0.1:8554/x"), "stream");
  EXPECT_EQ(resolve_source_kind("/dev/video0"), "v4l2");
  EXPECT_EQ(resolve_source_kind("clip.mp4"), "video");
  // A config's kind: its own, or what "auto" resolves to for its URI.
  SourceConfig c;
  c.uri = "/dev/video0";
  EXPECT_EQ(resolve_source_kind(c), "v4l2");
  c.kind = "video";
  EXPECT_EQ(resolve_source_kind(c), "video");
}

TEST(Source, HasPixelsUnlessItIsAMotFolderWithoutImages) {
  const fs::path with = testing_util::scratch_dir("source_test", "mot-images");
  testing_util::write_mot_sequence(with, 3, 10, true);
  const fs::path without = testing_util::scratch_dir("source_test", "mot-det-only");
  testing_util::write_mot_sequence(without, 3, 10, false);
  SourceConfig c;
  c.uri = without.string();
  EXPECT_FALSE(source_has_pixels(c));
  FramePacket p;
  ASSERT_TRUE(open_source(c)->read(p));
  EXPECT_FALSE(p.has_pixels());  // what the source then yields
  c.uri = with.string();
  EXPECT_TRUE(source_has_pixels(c));
  ASSERT_TRUE(open_source(c)->read(p));
  EXPECT_TRUE(p.has_pixels());
  // Every other kind has pixels; so has a folder whose seqinfo.ini is unreadable (opening it says why).
  c.uri = "clip.mp4";
  EXPECT_TRUE(source_has_pixels(c));
  c.uri = "/dev/video0";
  EXPECT_TRUE(source_has_pixels(c));
  c.uri = without.string();
  c.kind = "images";
  EXPECT_TRUE(source_has_pixels(c));
}

TEST(Source, MissingInputNamesThePath) {
  SourceConfig c;
  c.uri = "/nonexistent/clip.avi";
  const std::string m = message_of([&] { open_source(c); });
  EXPECT_NE(m.find("/nonexistent/clip.avi"), std::string::npos) << m;
  c.uri = "";
  EXPECT_THROW(open_source(c), InputError);
  c.uri = "/tmp";
  c.kind = "bogus";
  EXPECT_THROW(open_source(c), InputError);
}

TEST(Source, MotSequenceWithoutImagesYieldsPixellessFrames) {
  const std::string dir = kMot + "/MOT17-04-DPM";
  if (!fs::exists(dir)) GTEST_SKIP() << "shared data not found: " << dir;
  SourceConfig c;
  c.uri = dir;
  auto src = open_source(c);
  EXPECT_FALSE(src->live());
  EXPECT_EQ(src->length(), 1050);
  FramePacket p;
  ASSERT_TRUE(src->read(p));
  EXPECT_EQ(p.frame, 1);
  EXPECT_FALSE(p.has_pixels());
  EXPECT_EQ(p.width, 1920);
  EXPECT_EQ(p.height, 1080);
  int n = 1;
  while (src->read(p)) ++n;
  EXPECT_EQ(n, 1050);
  EXPECT_EQ(p.frame, 1050);
}

TEST(Source, MotSequenceWithImages) {
  const std::string dir = kMot + "/TUD-Campus";
  if (!fs::exists(dir)) GTEST_SKIP() << "shared data not found: " << dir;
  SourceConfig c;
  c.uri = dir;
  auto src = open_source(c);
  FramePacket p;
  ASSERT_TRUE(src->read(p));
  EXPECT_TRUE(p.has_pixels());
  EXPECT_EQ(p.image.cols, 640);
  EXPECT_EQ(p.image.rows, 480);
  EXPECT_EQ(src->sequence_dir(), dir);
}

TEST(Source, VideoFileNumbersFramesFromOne) {
  if (!fs::exists(CUETRACK_VTEST)) GTEST_SKIP() << "default feed not found: " << CUETRACK_VTEST;
  SourceConfig c;
  c.uri = CUETRACK_VTEST;
  auto src = open_source(c);
  EXPECT_FALSE(src->live());
  FramePacket p;
  ASSERT_TRUE(src->read(p));
  EXPECT_EQ(p.frame, 1);
  EXPECT_EQ(p.image.cols, 768);
  EXPECT_EQ(p.image.rows, 576);
  ASSERT_TRUE(src->read(p));
  EXPECT_EQ(p.frame, 2);
  EXPECT_GT(p.capture_unix_ns, 0);
}

TEST(Source, ImageFolderInNameOrderAndCorruptImageIsAnError) {
  const fs::path dir = image_folder("cuetrack_source_test_images", 3);
  SourceConfig c;
  c.uri = dir.string();
  auto src = open_source(c);
  FramePacket p;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(src->read(p));
    EXPECT_EQ(p.frame, i + 1);
    EXPECT_EQ(p.image.at<cv::Vec3b>(0, 0)[0], i * 50);
  }
  EXPECT_FALSE(src->read(p));

  std::FILE* f = std::fopen((dir / "f3.png").string().c_str(), "wb");
  std::fputs("not a png", f);
  std::fclose(f);
  auto again = open_source(c);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(again->read(p));
  EXPECT_THROW(again->read(p), InputError);
  fs::remove_all(dir);
}

TEST(Source, MaxFramesStopsEarly) {
  const std::string dir = kMot + "/TUD-Stadtmitte";
  if (!fs::exists(dir)) GTEST_SKIP() << "shared data not found: " << dir;
  SourceConfig c;
  c.uri = dir;
  c.max_frames = 5;
  auto src = open_source(c);
  EXPECT_EQ(src->length(), 5);
  FramePacket p;
  int n = 0;
  while (src->read(p)) ++n;
  EXPECT_EQ(n, 5);
  c.max_frames = -1;
  EXPECT_THROW(open_source(c), InputError);
}

TEST(Source, RealtimePacesAtTheFrameRate) {
  const std::string dir = kMot + "/TUD-Stadtmitte";  // 25 fps
  if (!fs::exists(dir)) GTEST_SKIP() << "shared data not found: " << dir;
  SourceConfig c;
  c.uri = dir;
  c.max_frames = 6;
  c.realtime = true;
  testing_util::FakeClock clock;
  auto src = open_source(c, clock);
  const Paced r = read_paced(*src, clock);
  // Frame 1 at once; frame k + 1 when k periods (40 ms) have passed, not before: 6 frames span 5 periods.
  EXPECT_EQ(r.seen.size(), 6u);
  EXPECT_EQ(r.waits, periods(25, 5));
  EXPECT_EQ(r.waits.back(), std::chrono::milliseconds(200));
  EXPECT_EQ(r.frames_before, one_to(5));
}

// loop: true replays a finite source indefinitely; each pass is a new
// segment whose frame numbers start at 1 again.
TEST(Source, LoopingImageFolderStartsANewSegmentEachPass) {
  const fs::path dir = image_folder("cuetrack_source_test_loop", 3);
  SourceConfig c;
  c.uri = dir.string();
  c.loop = true;
  auto src = open_source(c);
  EXPECT_EQ(src->length(), -1);  // endless
  FramePacket p;
  for (int pass = 0; pass < 4; ++pass)
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(src->read(p));
      EXPECT_EQ(p.frame, i + 1);
      EXPECT_EQ(p.segment, pass);
      EXPECT_EQ(p.image.at<cv::Vec3b>(0, 0)[0], i * 50);
    }
  fs::remove_all(dir);
}

TEST(Source, LoopingMotSequenceWithRealtimeKeepsPacingAcrossTheWrap) {
  const std::string dir = kMot + "/MOT17-05-FRCNN-mini";  // 6 frames at 14 fps
  if (!fs::exists(dir)) GTEST_SKIP() << "shared data not found: " << dir;
  SourceConfig c;
  c.uri = dir;
  c.loop = true;
  c.realtime = true;
  c.max_frames = 18;  // three passes
  testing_util::FakeClock clock;
  auto src = open_source(c, clock);
  const Paced r = read_paced(*src, clock);
  ASSERT_EQ(r.seen.size(), 18u);
  for (std::size_t k = 0; k < r.seen.size(); ++k) {
    EXPECT_EQ(r.seen[k].first, int(k / 6)) << k;
    EXPECT_EQ(r.seen[k].second, int(k % 6) + 1) << k;
  }
  // 18 frames span 17 periods, the wraps included: the pace goes on across them.
  EXPECT_EQ(r.waits, periods(14, 17));
  EXPECT_EQ(r.frames_before, one_to(17));
}

TEST(Source, LoopingVideoFileStartsANewSegmentAtTheWrap) {
  const fs::path file = fs::temp_directory_path() / "cuetrack_source_test_loop.avi";
  {
    cv::VideoWriter w(file.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, cv::Size(32, 24));
    if (!w.isOpened()) GTEST_SKIP() << "no MJPG writer in this OpenCV build";
    for (int i = 0; i < 4; ++i) w.write(cv::Mat(24, 32, CV_8UC3, cv::Scalar(0, i * 60, 0)));
  }
  SourceConfig c;
  c.uri = file.string();
  c.loop = true;
  auto src = open_source(c);
  FramePacket p;
  for (int pass = 0; pass < 3; ++pass)
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(src->read(p)) << "pass " << pass << " frame " << i + 1;
      EXPECT_EQ(p.frame, i + 1);
      EXPECT_EQ(p.segment, pass);
    }
  fs::remove(file);
}
