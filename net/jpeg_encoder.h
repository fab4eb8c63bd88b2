// The viewer's encoder thread: turns the newest pending frame of each feed
// into a viewer message (JPEG-encoded pixels) off the pipeline's threads.
//
// Each feed has one slot. put_frame() replaces what the slot holds (a frame
// not yet encoded is dropped, an end still pending is obsolete: the source
// restarted); put_end() adds an end-of-stream message after the slot's frame.
// Neither waits on the encoding. The thread takes pending slots round robin
// over the feeds (a busy feed cannot starve the others when encoding falls
// behind), scales frames wider than max_width down, encodes them and hands
// each message to `deliver` (on the encoder thread; the HTTP server posts it
// to its I/O thread).
//
// Viewer message (docs/http.md): a 4-byte big-endian JSON length, the JSON,
// then the JPEG (absent for pixel-less frames, odd images and end messages).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace cuetrack {

// What a viewer sink hands to the encoder for one frame.
struct ViewerFrame {
  cv::Mat image;     // a private copy (empty for pixel-less frames)
  std::string json;  // the frame's viewer JSON
};

// The viewer message of `json` and `jpeg` (the layout above).
std::shared_ptr<const std::string> pack_viewer_message(const std::string& json, const std::vector<unsigned char>& jpeg);

class JpegEncoder {
 public:
  using Deliver = std::function<void(int feed, std::shared_ptr<const std::string> msg, bool is_end)>;
  // Starts the thread. jpeg_quality 1..100; max_width 0: never scale.
  JpegEncoder(int jpeg_quality, int max_width, Deliver deliver);
  // stop().
  ~JpegEncoder();
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;

  // Feed indices count from 0; any thread, never blocks on encoding.
  void put_frame(int feed, ViewerFrame f);
  void put_end(int feed, std::string end_json);

  // Stops and joins the thread; what is still pending is dropped, and later
  // frames are never encoded. Idempotent; not concurrently with itself.
  void stop();

  std::uint64_t encoded() const { return encoded_; }  // frames JPEG-encoded
  std::uint64_t replaced() const { return replaced_; }  // frames replaced in their slot before being encoded

 private:
  struct Slot {
    bool pending = false;
    bool has_frame = false;
    ViewerFrame frame;
    std::string end;  // "" if none
  };
  Slot& slot(int feed);  // under mu_
  void run();
  void loop();

  const int quality_, max_width_;
  const Deliver deliver_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::vector<Slot> slots_;  // per feed index
  std::size_t next_ = 0;     // round robin
  std::atomic<std::uint64_t> encoded_{0}, replaced_{0};
  std::thread thread_;
};

}  // namespace cuetrack
