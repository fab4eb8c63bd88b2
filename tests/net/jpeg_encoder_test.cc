// net/jpeg_encoder: the viewer's encoder thread on its own: the message
// layout, JPEG pixels scaled to max_width, pixel-less frames, the end after
// its frame, one slot per feed (a newer frame replaces one not yet encoded)
// and round robin over the feeds.
#include "net/jpeg_encoder.h"

#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/net/viewer_messages.h"

namespace cuetrack {
namespace {

using testing_util::ViewerMessages;

ViewerFrame frame(const std::string& json, int w = 320, int h = 240) {
  ViewerFrame f;
  f.json = json;
  if (w > 0) {
    f.image = cv::Mat(h, w, CV_8UC3, cv::Scalar(30, 60, 90));
    cv::rectangle(f.image, cv::Rect(10, 20, 40, 80), cv::Scalar(255, 255, 255), cv::FILLED);
  }
  return f;
}

cv::Mat decode(const std::string& jpeg) {
  std::vector<unsigned char> bytes(jpeg.begin(), jpeg.end());
  return bytes.empty() ? cv::Mat() : cv::imdecode(bytes, cv::IMREAD_COLOR);
}

TEST(ViewerMessage, IsTheJsonLengthBigEndianTheJsonThenTheJpeg) {
  const std::string json(300, 'x');
  const auto m = pack_viewer_message(json, {0xff, 0xd8});
  ASSERT_EQ(m->size(), 4 + 300 + 2u);
  EXPECT_EQ((*m)[0], 0);
  EXPECT_EQ((*m)[1], 0);
  EXPECT_EQ(std::uint8_t((*m)[2]), 1);
  EXPECT_EQ(std::uint8_t((*m)[3]), 300 - 256);
  EXPECT_EQ(m->substr(4, 300), json);
  EXPECT_EQ(std::uint8_t(m->back()), 0xd8);
}

TEST(JpegEncoder, EncodesScalesAndSendsTheEndAfterItsFrame) {
  ViewerMessages got;
  JpegEncoder enc(70, 160, got.deliver());
  enc.put_frame(0, frame("{\"a\":1}"));
  ASSERT_TRUE(got.wait_for(1));
  enc.put_frame(1, frame("{\"b\":2}", 0));  // pixel-less: JSON only
  ASSERT_TRUE(got.wait_for(2));
  enc.put_frame(0, frame("{\"c\":3}", 100, 50));  // narrower than max_width: kept
  enc.put_end(0, "{\"type\":\"end\"}");
  ASSERT_TRUE(got.wait_for(4));
  const auto m = got.all();
  EXPECT_EQ(m[0].feed, 0);
  EXPECT_EQ(m[0].json, "{\"a\":1}");
  EXPECT_FALSE(m[0].is_end);
  const cv::Mat a = decode(m[0].jpeg);
  ASSERT_FALSE(a.empty()) << "not a JPEG";
  EXPECT_EQ(a.cols, 160);  // scaled down to max_width, aspect kept
  EXPECT_EQ(a.rows, 120);
  EXPECT_EQ(m[1].feed, 1);
  EXPECT_EQ(m[1].json, "{\"b\":2}");
  EXPECT_TRUE(m[1].jpeg.empty());
  EXPECT_EQ(decode(m[2].jpeg).cols, 100);
  EXPECT_EQ(m[3].feed, 0);
  EXPECT_TRUE(m[3].is_end);
  EXPECT_EQ(m[3].json, "{\"type\":\"end\"}");
  EXPECT_TRUE(m[3].jpeg.empty());
  EXPECT_EQ(enc.encoded(), 2u);
  EXPECT_EQ(enc.replaced(), 0u);
}

TEST(JpegEncoder, ANewerFrameReplacesOneNotYetEncodedAndFeedsTakeTurns) {
  // The first delivery blocks the encoder thread until the test opens the
  // gate, so what the test puts meanwhile waits in the slots.
  std::mutex mu;
  std::condition_variable cv;
  bool open = false, entered = false;
  ViewerMessages got;
  auto record = got.deliver();
  JpegEncoder enc(70, 0, [&](int feed, std::shared_ptr<const std::string> msg, bool is_end) {
    {
      std::unique_lock lock(mu);
      entered = true;
      cv.notify_all();
      cv.wait(lock, [&] { return open; });
    }
    record(feed, std::move(msg), is_end);
  });
  enc.put_frame(0, frame("0:first"));
  {
    // The encoder has taken 0:first and blocks delivering it.
    std::unique_lock lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(20), [&] { return entered; }));
  }
  EXPECT_EQ(enc.encoded(), 1u);
  enc.put_frame(0, frame("0:old"));
  enc.put_frame(0, frame("0:new"));  // replaces 0:old
  enc.put_frame(1, frame("1:only"));
  enc.put_end(2, "2:end");
  enc.put_frame(3, frame("3:restarted"));
  enc.put_end(3, "3:end-old");
  enc.put_frame(3, frame("3:again"));  // a frame after an end: the source restarted, the end is obsolete
  EXPECT_EQ(enc.replaced(), 2u);
  {
    std::lock_guard lock(mu);
    open = true;
  }
  cv.notify_all();
  ASSERT_TRUE(got.wait_for(5));
  const auto m = got.all();
  ASSERT_EQ(m.size(), 5u);
  // Round robin from the feed after 0: 1, 2, 3, then 0 again.
  EXPECT_EQ(m[0].json, "0:first");
  EXPECT_EQ(m[1].json, "1:only");
  EXPECT_EQ(m[2].json, "2:end");
  EXPECT_TRUE(m[2].is_end);
  EXPECT_EQ(m[3].json, "3:again");
  EXPECT_EQ(m[4].json, "0:new");
}

TEST(JpegEncoder, OddImagesStillCarryTheirJson) {
  ViewerMessages got;
  JpegEncoder enc(70, 0, got.deliver());
  ViewerFrame f;
  f.json = "{}";
  f.image = cv::Mat(20, 20, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));  // not 8-bit: not encoded
  enc.put_frame(0, std::move(f));
  ASSERT_TRUE(got.wait_for(1));
  EXPECT_EQ(got.all()[0].json, "{}");
  EXPECT_TRUE(got.all()[0].jpeg.empty());
  EXPECT_EQ(enc.encoded(), 0u);
}

TEST(JpegEncoder, StopDropsWhatIsPendingAndIsIdempotent) {
  ViewerMessages got;
  JpegEncoder enc(70, 0, got.deliver());
  enc.stop();
  enc.put_frame(0, frame("late"));
  enc.stop();
  EXPECT_EQ(got.size(), 0u);
  EXPECT_EQ(enc.encoded(), 0u);
}

}  // namespace
}  // namespace cuetrack
