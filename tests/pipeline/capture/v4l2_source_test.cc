// The V4L2 capture code driven through the simulated driver: negotiation,
// decoding (pixel colours), faults, reconnects; plus the real syscalls on
// device nodes that are not cameras.
#include "pipeline/capture/v4l2_source.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "pipeline/capture/reconnect.h"
#include "pipeline/capture/v4l2_sim.h"
#include "tests/support/fake_clock.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;
using Steady = std::chrono::steady_clock;
using namespace std::chrono_literals;
using testing_util::FakeClock;

namespace {

SourceConfig opts(const std::string& pixfmt, int w = 0, int h = 0, double fps = 0) {
  SourceConfig o;
  o.uri = "/dev/video0";
  o.pixel_format = pixfmt;
  o.width = w;
  o.height = h;
  o.fps = fps;
  o.read_timeout_ms = 1000;
  o.open_timeout_ms = 1000;
  return o;
}

// The simulated /dev/video0 with reconnect on, its backoff from initial_ms doubling up to max_ms.
SourceConfig reconnecting(int initial_ms, int max_ms) {
  SourceConfig cfg;
  cfg.uri = "/dev/video0";
  cfg.reconnect_initial_ms = initial_ms;
  cfg.reconnect_max_ms = max_ms;
  return cfg;
}

// Checks the four bars of sim_colour_bars() at their centres.
void expect_bars(const cv::Mat& img, int tolerance) {
  ASSERT_FALSE(img.empty());
  ASSERT_EQ(img.type(), CV_8UC3);
  const cv::Vec3b want[4] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}, {255, 255, 255}};
  for (int i = 0; i < 4; ++i) {
    const int x = img.cols * (2 * i + 1) / 8, y = img.rows / 2;
    const cv::Vec3b got = img.at<cv::Vec3b>(y, x);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(int(got[c]), int(want[i][c]), tolerance) << "bar " << i << " channel " << c << " at " << x;
  }
}

SimScene solid_by_sequence() {
  // Frame k: red, green, blue, red, ...
  return [](std::uint64_t seq) {
    const cv::Scalar c[3] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
    return cv::Mat(120, 160, CV_8UC3, c[seq % 3]);
  };
}

double elapsed_ms(Steady::time_point t0) { return std::chrono::duration<double, std::milli>(Steady::now() - t0).count(); }

// One read() of a reconnecting source on its own thread, as the pipeline
// reads; the test drives its backoff on a FakeClock meanwhile.
struct ReadOnThread {
  explicit ReadOnThread(FrameSource& s) : src(s), thread([this] { ok = src.read(p); }) {}
  ~ReadOnThread() { join(); }
  // Waits for the read to return (interrupting it when the test failed to end it).
  void join() {
    if (!thread.joinable()) return;
    if (::testing::Test::HasFailure()) src.interrupt();
    thread.join();
  }
  FrameSource& src;
  FramePacket p;
  bool ok = false;
  std::thread thread;
};

// Waits until the reader waits on `clock` (so what it tried before is
// over) and returns how long it waits for; zero when it did not wait.
Clock::duration next_wait(FakeClock& clock) {
  const auto wake = clock.next_wakeup();
  return wake ? *wake - clock.now() : Clock::duration::zero();
}

// Ends that wait: the reader tries again.
void pass_wait(FakeClock& clock) {
  if (const auto wake = clock.next_wakeup()) clock.advance_to(*wake);
}

}  // namespace

TEST(V4l2, NegotiatesMjpegSizeAndRate) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  {
    V4l2Source src(opts("mjpeg", 320, 240, 15), dev);
    EXPECT_EQ(src.format().fourcc, V4L2_PIX_FMT_MJPEG);
    EXPECT_EQ(src.format().width, 320);
    EXPECT_EQ(src.format().height, 240);
    EXPECT_DOUBLE_EQ(src.fps(), 15);
    EXPECT_EQ(src.format().note, "");
    EXPECT_EQ(src.format().card, "cuetrack simulated camera");
    EXPECT_EQ(dev->format().pixelformat, V4L2_PIX_FMT_MJPEG);
    EXPECT_DOUBLE_EQ(dev->rate(), 15);
    EXPECT_EQ(src.describe(), "v4l2 /dev/video0 (cuetrack simulated camera) MJPG 320x240 @15 fps");
    FramePacket p;
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(src.read(p));
      EXPECT_EQ(p.width, 320);
      EXPECT_EQ(p.height, 240);
      expect_bars(p.image, 12);
    }
    EXPECT_EQ(dev->open_fds(), 1);
    EXPECT_GE(dev->mappings(), 2);
  }
  // Closed cleanly: descriptors closed and buffers unmapped.
  EXPECT_EQ(dev->open_fds(), 0);
  EXPECT_EQ(dev->mappings(), 0);
}

TEST(V4l2, NegotiatesYuyvAndHonoursTheStride) {
  SimCameraConfig c;
  c.stride_padding = 96;  // bytesperline = 2 * width + 96
  auto dev = std::make_shared<SimulatedV4l2Device>(c);
  V4l2Source src(opts("yuyv", 640, 480, 30), dev);
  EXPECT_EQ(src.format().fourcc, V4L2_PIX_FMT_YUYV);
  EXPECT_EQ(src.format().width, 640);
  EXPECT_EQ(src.format().bytesperline, 640 * 2 + 96);
  EXPECT_DOUBLE_EQ(src.fps(), 30);
  FramePacket p;
  ASSERT_TRUE(src.read(p));
  EXPECT_EQ(p.width, 640);
  EXPECT_EQ(p.height, 480);
  expect_bars(p.image, 4);  // uncompressed: only rounding error
}

TEST(V4l2, AutoPrefersMjpegAndExplicitRequestsFallBack) {
  {
    SimCameraConfig c;
    c.formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
    auto dev = std::make_shared<SimulatedV4l2Device>(c);
    V4l2Source src(opts("auto"), dev);
    EXPECT_EQ(src.format().fourcc, V4L2_PIX_FMT_MJPEG);
    EXPECT_EQ(src.format().note, "");
    // 0x0 keeps the driver's current size and rate.
    EXPECT_EQ(src.format().width, 640);
    EXPECT_DOUBLE_EQ(src.fps(), 30);
  }
  {
    SimCameraConfig c;
    c.formats = {V4L2_PIX_FMT_YUYV};
    auto dev = std::make_shared<SimulatedV4l2Device>(c);
    V4l2Source src(opts("mjpeg", 160, 120), dev);
    EXPECT_EQ(src.format().fourcc, V4L2_PIX_FMT_YUYV);
    EXPECT_EQ(src.format().note, "mjpeg not offered, using YUYV");
    FramePacket p;
    ASSERT_TRUE(src.read(p));
    expect_bars(p.image, 4);
  }
  {
    SimCameraConfig c;
    c.formats = {V4L2_PIX_FMT_MJPEG};
    auto dev = std::make_shared<SimulatedV4l2Device>(c);
    V4l2Source src(opts("yuyv"), dev);
    EXPECT_EQ(src.format().fourcc, V4L2_PIX_FMT_MJPEG);
    EXPECT_EQ(src.format().note, "yuyv not offered, using MJPG");
  }
}

TEST(V4l2, NearestSizeAndRateAreReported) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  V4l2Source src(opts("yuyv", 300, 200, 12), dev);
  EXPECT_EQ(src.format().width, 320);
  EXPECT_EQ(src.format().height, 240);
  EXPECT_DOUBLE_EQ(src.fps(), 15);
  EXPECT_NE(src.format().note.find("asked 300x200, got 320x240"), std::string::npos) << src.format().note;
  EXPECT_NE(src.format().note.find("asked 12 fps"), std::string::npos) << src.format().note;
}

TEST(V4l2, DriverWithoutRateControl) {
  SimCameraConfig c;
  c.timeperframe = false;
  c.rates = {25};
  auto dev = std::make_shared<SimulatedV4l2Device>(c);
  V4l2Source src(opts("auto", 0, 0, 60), dev);
  EXPECT_DOUBLE_EQ(src.fps(), 25);  // what G_PARM says
  EXPECT_NE(src.format().note.find("asked 60 fps"), std::string::npos);
}

TEST(V4l2, DriverRefusingTheRateKeepsItsOwn) {
  SimCameraConfig c;
  c.s_parm_errno = EINVAL;
  auto dev = std::make_shared<SimulatedV4l2Device>(c);
  V4l2Source src(opts("auto", 0, 0, 15), dev);
  EXPECT_DOUBLE_EQ(src.fps(), 30);
  EXPECT_NE(src.format().note.find("S_PARM refused (Invalid argument)"), std::string::npos) << src.format().note;
  EXPECT_NE(src.format().note.find("asked 15 fps, got 30"), std::string::npos) << src.format().note;
  FramePacket p;
  EXPECT_TRUE(src.read(p));
}

TEST(V4l2, DeviceWithNeitherFormatIsAClearError) {
  SimCameraConfig c;
  c.formats = {V4L2_PIX_FMT_NV12, V4L2_PIX_FMT_GREY};
  auto dev = std::make_shared<SimulatedV4l2Device>(c);
  const std::string m = message_of([&] { V4l2Source src(opts("auto"), dev); });
  EXPECT_NE(m.find("/dev/video0"), std::string::npos) << m;
  EXPECT_NE(m.find("NV12, GREY"), std::string::npos) << m;
  EXPECT_NE(m.find("MJPG and YUYV"), std::string::npos) << m;
  EXPECT_EQ(dev->open_fds(), 0);
  // A configuration fault: no retrying even with reconnect on.
  SourceConfig cfg;
  cfg.uri = "/dev/video0";
  EXPECT_THROW(open_v4l2_source(cfg, dev), InputError);
  EXPECT_EQ(dev->open_fds(), 0);
}

TEST(V4l2, NonCaptureOrNonStreamingDevicesAreRejected) {
  {
    SimCameraConfig c;
    c.capture = false;
    auto dev = std::make_shared<SimulatedV4l2Device>(c);
    EXPECT_THROW(V4l2Source(opts("auto"), dev), InputError);
  }
  {
    SimCameraConfig c;
    c.streaming = false;
    auto dev = std::make_shared<SimulatedV4l2Device>(c);
    const std::string m = message_of([&] { V4l2Source src(opts("auto"), dev); });
    EXPECT_NE(m.find("streaming"), std::string::npos) << m;
    EXPECT_EQ(dev->open_fds(), 0);
  }
}

TEST(V4l2, FramesFollowTheScene) {
  SimCameraConfig c;
  c.scene = solid_by_sequence();
  for (std::uint32_t f : {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV}) {
    c.formats = {f};
    auto dev = std::make_shared<SimulatedV4l2Device>(c);
    V4l2Source src(opts("auto", 160, 120), dev);
    FramePacket p;
    for (int i = 0; i < 6; ++i) {
      ASSERT_TRUE(src.read(p));
      EXPECT_EQ(p.frame, i + 1);
      const cv::Scalar mean = cv::mean(p.image);
      const int hot = i % 3 == 0 ? 2 : i % 3 == 1 ? 1 : 0;  // BGR channel that should be 255
      for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(mean[ch], ch == hot ? 255 : 0, 6) << fourcc_name(f) << " frame " << i;
    }
  }
}

TEST(V4l2, TimestampsComeFromTheDriverAndIncrease) {
  SimCameraConfig c;
  c.paced = true;  // frames at the negotiated rate
  auto dev = std::make_shared<SimulatedV4l2Device>(c);
  V4l2Source src(opts("auto", 160, 120, 30), dev);
  FramePacket p;
  const auto t0 = Steady::now();
  std::int64_t prev = 0;
  for (int i = 0; i < 10; ++i) {
    ASSERT_TRUE(src.read(p));
    const std::int64_t now =
        std::chrono::duration_cast<std::chrono::nanoseconds>(Steady::now().time_since_epoch()).count();
    EXPECT_LE(p.capture_steady_ns, now);
    EXPECT_GT(p.capture_steady_ns, prev);
    EXPECT_GT(p.capture_unix_ns, 1'600'000'000'000'000'000LL);
    prev = p.capture_steady_ns;
  }
  // 10 frames at 30 fps: the first comes at once, then one every 33 ms.
  EXPECT_GE(elapsed_ms(t0), 9 * 33.3 - 5);
}

TEST(V4l2, CorruptFramesAreSkipped) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  V4l2Source src(opts("mjpeg", 320, 240), dev);
  FramePacket p;
  ASSERT_TRUE(src.read(p));
  EXPECT_EQ(p.frame, 1);
  dev->corrupt_next(3);
  ASSERT_TRUE(src.read(p));
  EXPECT_EQ(p.frame, 5);  // the driver's sequence: 2..4 were garbage
  EXPECT_EQ(src.corrupt_frames(), 3u);
  expect_bars(p.image, 12);
}

TEST(V4l2, UnplugFailsTheRead) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  {
    V4l2Source src(opts("yuyv"), dev);
    FramePacket p;
    ASSERT_TRUE(src.read(p));
    dev->unplug();
    try {
      src.read(p);
      FAIL() << "read on an unplugged device";
    } catch (const SourceLost& e) {
      EXPECT_NE(std::string(e.what()).find("unplugged"), std::string::npos) << e.what();
    }
    // While unplugged the node is gone.
    EXPECT_THROW(V4l2Source(opts("yuyv"), dev), SourceLost);
  }
  EXPECT_EQ(dev->open_fds(), 0);
  EXPECT_EQ(dev->mappings(), 0);
  dev->replug();
  V4l2Source again(opts("yuyv"), dev);
  FramePacket p;
  EXPECT_TRUE(again.read(p));
}

TEST(V4l2, IoErrorUnplugReconnects) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  const SourceConfig cfg = reconnecting(5, 20);
  FakeClock clock;  // the backoff's
  auto src = open_v4l2_source(cfg, dev, clock);
  FramePacket p;
  ASSERT_TRUE(src->read(p));
  dev->unplug(EIO);  // the device stays but every call fails with EIO
  ReadOnThread r(*src);
  EXPECT_EQ(next_wait(clock), 5ms);
  pass_wait(clock);
  EXPECT_EQ(next_wait(clock), 10ms);  // the open after 5 ms failed with EIO
  pass_wait(clock);
  EXPECT_EQ(next_wait(clock), 20ms);  // so did the one after 10 ms
  EXPECT_NE(src->health().last_error.find("cannot open (Input/output error)"), std::string::npos)
      << src->health().last_error;
  dev->replug();
  pass_wait(clock);  // the next one finds the device back
  r.join();
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.p.frame, 2);
  const SourceHealth h = src->health();
  EXPECT_EQ(h.state, "streaming");
  EXPECT_EQ(h.reconnects, 1u);
  EXPECT_EQ(h.failures, 3u);  // the loss, then the two opens failing with EIO
}

TEST(V4l2, StalledDeviceTimesOut) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  SourceConfig o = opts("auto");
  o.read_timeout_ms = 120;
  o.open_timeout_ms = 120;
  V4l2Source src(o, dev);
  FramePacket p;
  ASSERT_TRUE(src.read(p));
  dev->stall(true);
  const auto t0 = Steady::now();
  try {
    src.read(p);
    FAIL();
  } catch (const SourceLost& e) {
    EXPECT_NE(std::string(e.what()).find("no frame within 120 ms"), std::string::npos) << e.what();
  }
  EXPECT_GE(elapsed_ms(t0), 115);
  EXPECT_LT(elapsed_ms(t0), 1000);
}

TEST(V4l2, InterruptEndsABlockedRead) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  SourceConfig o = opts("auto");
  o.read_timeout_ms = 10000;
  V4l2Source src(o, dev);
  dev->stall(true);
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    src.interrupt();
  });
  const auto t0 = Steady::now();
  FramePacket p;
  EXPECT_FALSE(src.read(p));
  EXPECT_LT(elapsed_ms(t0), 1000);
  t.join();
}

// The whole path as open_source builds it: reconnect after an unplug.
TEST(V4l2, UnplugReconnectsAndNumberingContinues) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  SourceConfig cfg = reconnecting(10, 40);
  cfg.kind = "v4l2";
  cfg.pixel_format = "yuyv";
  cfg.width = 320;
  cfg.height = 240;
  cfg.read_timeout_ms = 500;
  FakeClock clock;  // the backoff's
  auto src = open_v4l2_source(cfg, dev, clock);
  EXPECT_TRUE(src->live());
  FramePacket p;
  for (int i = 1; i <= 3; ++i) {
    ASSERT_TRUE(src->read(p));
    EXPECT_EQ(p.frame, i);
  }
  EXPECT_EQ(src->health().state, "streaming");
  dev->unplug();
  ReadOnThread r(*src);  // blocks through the loss and the reconnect
  EXPECT_EQ(next_wait(clock), 10ms);
  EXPECT_EQ(src->health().state, "reconnecting");  // it waits to re-open
  pass_wait(clock);
  EXPECT_EQ(next_wait(clock), 20ms);  // the re-open after 10 ms found no device
  pass_wait(clock);
  EXPECT_EQ(next_wait(clock), 40ms);  // nor the one after 20 ms
  dev->replug();
  pass_wait(clock);
  r.join();
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.p.frame, 4);
  expect_bars(r.p.image, 4);
  const SourceHealth h = src->health();
  EXPECT_EQ(h.state, "streaming");
  EXPECT_EQ(h.reconnects, 1u);
  EXPECT_EQ(h.failures, 3u);  // the loss and the two opens while unplugged
  EXPECT_NE(h.last_error.find("/dev/video0"), std::string::npos) << h.last_error;
  EXPECT_EQ(dev->streamons(), 2);
  EXPECT_EQ(dev->open_fds(), 1);  // the dead descriptor was closed
  ASSERT_TRUE(src->read(p));
  EXPECT_EQ(p.frame, 5);
}

TEST(V4l2, IoErrorAndStallReconnect) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  SourceConfig cfg = reconnecting(5, 10);
  cfg.read_timeout_ms = 100;
  cfg.open_timeout_ms = 100;
  auto src = open_v4l2_source(cfg, dev);
  FramePacket p;
  ASSERT_TRUE(src->read(p));
  dev->fail_next_dqbuf(EIO);
  ASSERT_TRUE(src->read(p));
  EXPECT_EQ(p.frame, 2);
  EXPECT_EQ(src->health().reconnects, 1u);
  EXPECT_NE(src->health().last_error.find("Input/output error"), std::string::npos) << src->health().last_error;
  // A stall: read_timeout_ms passes, the source re-opens (and stalls again
  // until the device recovers).
  dev->stall(true);
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(350));
    dev->stall(false);
  });
  ASSERT_TRUE(src->read(p));
  t.join();
  EXPECT_EQ(p.frame, 3);
  EXPECT_GE(src->health().reconnects, 2u);
  EXPECT_NE(src->health().last_error.find("no frame within"), std::string::npos) << src->health().last_error;
}

TEST(V4l2, DeviceAbsentAtStart) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  dev->unplug();
  SourceConfig cfg = reconnecting(5, 5);
  cfg.reconnect = false;
  const std::string m = message_of([&] { open_v4l2_source(cfg, dev); });
  EXPECT_NE(m.find("/dev/video0: no such device"), std::string::npos) << m;
  cfg.reconnect = true;
  FakeClock clock;  // the backoff's
  auto src = open_v4l2_source(cfg, dev, clock);
  EXPECT_EQ(src->health().state, "reconnecting");
  EXPECT_EQ(src->describe(), "v4l2 /dev/video0");
  ReadOnThread r(*src);
  EXPECT_EQ(next_wait(clock), 5ms);
  pass_wait(clock);
  EXPECT_EQ(next_wait(clock), 5ms);  // the re-open after 5 ms found the device still absent
  dev->replug();
  pass_wait(clock);
  r.join();
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.p.frame, 1);
  EXPECT_EQ(src->health().state, "streaming");
  EXPECT_EQ(src->health().failures, 2u);  // at the start, and the first re-open
  EXPECT_NE(src->describe().find("MJPG 640x480"), std::string::npos) << src->describe();
}

TEST(V4l2, InterruptDuringReconnect) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  const SourceConfig cfg = reconnecting(5000, 5000);
  FakeClock clock;  // the backoff's: it never passes here, only interrupt() ends the wait
  auto src = open_v4l2_source(cfg, dev, clock);
  FramePacket p;
  ASSERT_TRUE(src->read(p));
  dev->unplug();
  ReadOnThread r(*src);
  EXPECT_EQ(next_wait(clock), 5000ms);
  EXPECT_EQ(src->health().state, "reconnecting");
  const auto t0 = Steady::now();
  src->interrupt();
  r.join();
  EXPECT_LT(elapsed_ms(t0), 1500);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(src->health().state, "ended");
  EXPECT_EQ(dev->open_fds(), 0);
}

TEST(V4l2, SimulatedCameraPlaysAVideo) {
  const std::string vtest = CUETRACK_VTEST;
  if (!std::filesystem::exists(vtest)) GTEST_SKIP() << "vtest.avi not found: " << vtest;
  SimCameraConfig c;
  c.scene = sim_video_scene(vtest);
  c.formats = {V4L2_PIX_FMT_YUYV};
  auto dev = std::make_shared<SimulatedV4l2Device>(c);
  V4l2Source src(opts("yuyv", 640, 480), dev);
  cv::VideoCapture ref(vtest);
  ASSERT_TRUE(ref.isOpened());
  FramePacket p;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(src.read(p));
    cv::Mat want;
    ASSERT_TRUE(ref.read(want));
    cv::resize(want, want, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
    cv::Mat diff;
    cv::absdiff(p.image, want, diff);
    // YUYV halves the chroma resolution: small differences at edges only.
    EXPECT_LT(cv::mean(diff)[0] + cv::mean(diff)[1] + cv::mean(diff)[2], 3 * 4.0) << "frame " << i;
  }
}

TEST(V4l2, ConfigKeysAreValidated) {
  auto dev = std::make_shared<SimulatedV4l2Device>();
  auto expect_key = [&](SourceConfig cfg, const std::string& key) {
    cfg.uri = "/dev/video0";
    const std::string m = message_of([&] { open_v4l2_source(cfg, dev); });
    EXPECT_NE(m.find(key), std::string::npos) << m;
  };
  SourceConfig c;
  c.pixel_format = "rgb24";
  expect_key(c, "source.pixel_format");
  c = {};
  c.buffers = 1;
  expect_key(c, "source.buffers");
  c = {};
  c.reconnect_initial_ms = 0;
  expect_key(c, "source.reconnect_initial_ms");
  c = {};
  c.reconnect_initial_ms = 2000;
  c.reconnect_max_ms = 1000;
  expect_key(c, "source.reconnect_max_ms");
  c = {};
  c.read_timeout_ms = -5;
  expect_key(c, "source.read_timeout_ms");
  c = {};
  c.open_timeout_ms = 0;
  expect_key(c, "source.open_timeout_ms");
  c = {};
  c.fps = -1;
  expect_key(c, "source.fps");
  // The source itself checks the same ranges (it has no limits of its own): no open, no clamping.
  c = opts("auto");
  c.buffers = 33;
  try {
    V4l2Source src(c, dev);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("source.buffers: must be in [2, 32], got 33"), std::string::npos) << e.what();
  }
  EXPECT_EQ(dev->opens(), 0);
}

// The real syscalls: character devices that are not cameras.
TEST(V4l2, RealSyscallsOnANonCameraNode) {
  SourceConfig cfg;
  cfg.uri = "/dev/null";
  cfg.kind = "v4l2";
  std::string m = message_of([&] { open_source(cfg); });
  EXPECT_NE(m.find("/dev/null: not a V4L2 device"), std::string::npos) << m;
  cfg.uri = "/dev/video-cuetrack-absent";
  cfg.reconnect = false;
  m = message_of([&] { open_source(cfg); });
  EXPECT_NE(m.find("/dev/video-cuetrack-absent: no such device"), std::string::npos) << m;
}

// `uri: sim:...` goes through open_source like a real camera, paced.
TEST(V4l2, SimulatedCameraThroughOpenSource) {
  EXPECT_EQ(resolve_source_kind("sim:bars"), "v4l2");
  SourceConfig cfg;
  cfg.uri = "sim:bars";
  cfg.width = 320;
  cfg.height = 240;
  cfg.fps = 15;
  cfg.max_frames = 4;
  auto src = open_source(cfg);
  EXPECT_TRUE(src->live());
  EXPECT_DOUBLE_EQ(src->fps(), 15);
  EXPECT_NE(src->describe().find("simulated camera (bars)"), std::string::npos) << src->describe();
  FramePacket p;
  const auto t0 = Steady::now();
  for (int i = 1; i <= 4; ++i) {
    ASSERT_TRUE(src->read(p));
    EXPECT_EQ(p.frame, i);
    expect_bars(p.image, 12);
  }
  EXPECT_GE(elapsed_ms(t0), 3 * 66.6 - 5);  // paced at 15 fps
  EXPECT_FALSE(src->read(p));                // max_frames
  EXPECT_EQ(src->health().state, "streaming");
  src->interrupt();  // forwarded through the max_frames wrapper
  EXPECT_EQ(src->health().state, "ended");
  EXPECT_FALSE(src->read(p));

  cfg.uri = "sim:/nonexistent/clip.avi";
  const std::string m = message_of([&] { open_source(cfg); });
  EXPECT_NE(m.find("/nonexistent/clip.avi"), std::string::npos) << m;
  cfg.uri = "sim:";
  EXPECT_THROW(open_source(cfg), InputError);
}
