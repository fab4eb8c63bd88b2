// What the viewer tests collect from a JpegEncoder (net/jpeg_encoder.h): its
// deliver callback records every message, unpacked into JSON and JPEG, and a
// test waits for the n-th one (a bounded wait on a condition variable).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "net/jpeg_encoder.h"

namespace testing_util {

struct ViewerMessage {
  int feed = -1;
  bool is_end = false;
  std::string json;
  std::string jpeg;
};

// Splits a viewer message (4-byte big-endian JSON length, JSON, JPEG).
inline ViewerMessage unpack_viewer_message(const std::string& m) {
  ViewerMessage v;
  if (m.size() < 4) return v;
  const std::uint32_t n = (std::uint32_t(std::uint8_t(m[0])) << 24) | (std::uint32_t(std::uint8_t(m[1])) << 16) |
                          (std::uint32_t(std::uint8_t(m[2])) << 8) | std::uint32_t(std::uint8_t(m[3]));
  if (m.size() < 4 + std::size_t(n)) return v;
  v.json = m.substr(4, n);
  v.jpeg = m.substr(4 + n);
  return v;
}

class ViewerMessages {
 public:
  cuetrack::JpegEncoder::Deliver deliver() {
    return [this](int feed, std::shared_ptr<const std::string> msg, bool is_end) {
      ViewerMessage v = unpack_viewer_message(*msg);
      v.feed = feed;
      v.is_end = is_end;
      std::lock_guard lock(mu_);
      got_.push_back(std::move(v));
      cv_.notify_all();
    };
  }
  // Waits until at least n messages arrived (false after the bound: a lost message).
  bool wait_for(std::size_t n, std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return got_.size() >= n; });
  }
  std::vector<ViewerMessage> all() const {
    std::lock_guard lock(mu_);
    return got_;
  }
  std::size_t size() const {
    std::lock_guard lock(mu_);
    return got_.size();
  }

 private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<ViewerMessage> got_;
};

}  // namespace testing_util
