// net/viewer_sink: the per-feed sink behind the viewer, against a real
// JpegEncoder and a fake clock: nothing handed on while nobody watches, the
// rate limit and the pipeline rate on the clock, the trails (tentative ids
// have none, an ended track's goes, a restarted source starts over) and the
// end message. A disabled port (no encoder): tests/net/http_server_test.cc.
#include "net/viewer_sink.h"

#include <gtest/gtest.h>

#include <chrono>

#include <nlohmann/json.hpp>

#include "tests/net/viewer_messages.h"
#include "tests/support/fake_clock.h"

namespace cuetrack {
namespace {

using namespace std::chrono_literals;
using testing_util::FakeClock;
using testing_util::ViewerMessages;

FramePacket packet(int frame, std::vector<int> ids = {7}) {
  FramePacket p;
  p.source = "cam1";
  p.frame = frame;
  p.width = 64;
  p.height = 48;
  p.image = cv::Mat(48, 64, CV_8UC3, cv::Scalar(30, 60, 90));
  for (int id : ids) {
    TrackOutput t;
    t.id = id;
    t.box = Box{double(frame), 10.0 * id, 4, 8};
    t.score = 0.9;
    p.tracks.push_back(t);
  }
  return p;
}

struct Feed {
  explicit Feed(int fps = 1000, int trail = 3)
      : enc(70, 0, got.deliver()),
        every(std::make_shared<std::atomic<int>>(0)),
        sink("cam1", 0, fps, trail, clock, &enc, every) {}
  nlohmann::json frame(std::size_t k) const { return nlohmann::json::parse(got.all().at(k).json); }

  FakeClock clock;
  ViewerMessages got;
  JpegEncoder enc;
  std::shared_ptr<std::atomic<int>> every;
  ViewerSink sink;
};

TEST(ViewerSink, HandsFramesOnOnlyWhileSomeoneWatches) {
  Feed f;
  for (int k = 1; k <= 5; ++k, f.clock.advance(10ms)) f.sink.consume(packet(k));
  f.enc.stop();  // nothing can be pending in the encoder's slot unseen
  EXPECT_EQ(f.got.size(), 0u);
  EXPECT_EQ(f.enc.replaced(), 0u);

  Feed one;
  ++*one.sink.watchers();  // a viewer of this feed
  one.sink.consume(packet(1));
  ASSERT_TRUE(one.got.wait_for(1));
  --*one.sink.watchers();
  ++*one.every;  // a viewer of every feed
  one.clock.advance(10ms);
  one.sink.consume(packet(2));
  ASSERT_TRUE(one.got.wait_for(2));
  EXPECT_EQ(one.frame(0)["frame"], 1);
  EXPECT_EQ(one.frame(1)["frame"], 2);
  EXPECT_FALSE(one.got.all()[1].jpeg.empty());
  EXPECT_EQ(one.frame(1)["width"], 64);
  EXPECT_EQ(one.frame(1)["height"], 48);
}

TEST(ViewerSink, RateLimitOnTheClockAndThePipelineRateItShows) {
  Feed f(/*fps=*/5);
  ++*f.sink.watchers();
  // 11 frames 20 ms apart (50 a second): at 5 a second, frames 1, 11.
  for (int k = 1; k <= 11; ++k) {
    f.sink.consume(packet(k));
    if (k == 1) {
      ASSERT_TRUE(f.got.wait_for(1));
    }
    f.clock.advance(20ms);
  }
  ASSERT_TRUE(f.got.wait_for(2));
  f.enc.stop();
  ASSERT_EQ(f.got.size(), 2u);
  EXPECT_EQ(f.frame(0)["frame"], 1);
  EXPECT_EQ(f.frame(0)["hz"], 0.0);  // one frame: no rate yet
  EXPECT_EQ(f.frame(1)["frame"], 11);
  EXPECT_DOUBLE_EQ(f.frame(1)["hz"].get<double>(), 50.0);
}

TEST(ViewerSink, TrailsFollowIdentifiedTracksOnly) {
  Feed f(1000, /*trail=*/3);
  ++*f.sink.watchers();
  std::size_t n = 0;
  auto step = [&](FramePacket p) {
    f.sink.consume(p);
    EXPECT_TRUE(f.got.wait_for(++n));
    f.clock.advance(10ms);
    return f.frame(n - 1)["trails"];
  };
  step(packet(1, {7, 0}));
  step(packet(2, {7, 0}));
  auto t = step(packet(3, {7, 8, 0}));
  ASSERT_EQ(t.size(), 2u);                          // ids 7 and 8; tentative (id 0) has none
  EXPECT_EQ(t["7"].size(), 3u);                     // one foot point per frame
  EXPECT_EQ(t["7"][2], nlohmann::json({5.0, 78.0}));  // (cx, bottom) of frame 3's box
  EXPECT_EQ(t["8"].size(), 1u);
  t = step(packet(4, {7}));
  EXPECT_EQ(t["7"].size(), 3u);  // at most `trail` points
  EXPECT_FALSE(t.contains("8"));  // only ids present in this frame
  FramePacket ended = packet(5, {});
  ended.ended.push_back(TrackEnd{7, 1, 4, 4});
  EXPECT_TRUE(step(ended).empty());
  t = step(packet(6, {7}));
  EXPECT_EQ(t["7"].size(), 1u);  // an ended track's trail is gone
  t = step(packet(2, {7}));      // the source restarted (a looping file)
  EXPECT_EQ(t["7"].size(), 1u);
}

TEST(ViewerSink, FinishSendsTheEndNamedAfterTheSourceOrTheFeed) {
  Feed f;
  f.sink.finish("cam-src", 9, 9, {});
  ASSERT_TRUE(f.got.wait_for(1));
  f.sink.finish("", 3, 3, {});
  ASSERT_TRUE(f.got.wait_for(2));
  const auto m = f.got.all();
  for (const auto& e : m) {
    EXPECT_TRUE(e.is_end);
    EXPECT_TRUE(e.jpeg.empty());
  }
  EXPECT_EQ(nlohmann::json::parse(m[0].json), nlohmann::json::parse(R"({"type":"end","source":"cam-src","frames":9})"));
  EXPECT_EQ(nlohmann::json::parse(m[1].json), nlohmann::json::parse(R"({"type":"end","source":"cam1","frames":3})"));
}

}  // namespace
}  // namespace cuetrack
