#include "net/jpeg_encoder.h"

#include <algorithm>
#include <exception>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace cuetrack {

std::shared_ptr<const std::string> pack_viewer_message(const std::string& json, const std::vector<unsigned char>& jpeg) {
  auto msg = std::make_shared<std::string>();
  msg->reserve(4 + json.size() + jpeg.size());
  const auto n = static_cast<std::uint32_t>(json.size());
  msg->push_back(char((n >> 24) & 0xff));
  msg->push_back(char((n >> 16) & 0xff));
  msg->push_back(char((n >> 8) & 0xff));
  msg->push_back(char(n & 0xff));
  msg->append(json);
  msg->append(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  return msg;
}

JpegEncoder::JpegEncoder(int jpeg_quality, int max_width, Deliver deliver)
    : quality_(jpeg_quality), max_width_(max_width), deliver_(std::move(deliver)), thread_([this] { run(); }) {}

JpegEncoder::~JpegEncoder() { stop(); }

void JpegEncoder::stop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

JpegEncoder::Slot& JpegEncoder::slot(int feed) {
  if (slots_.size() <= std::size_t(feed)) slots_.resize(std::size_t(feed) + 1);
  return slots_[std::size_t(feed)];
}

void JpegEncoder::put_frame(int feed, ViewerFrame f) {
  bool replaced;
  {
    std::lock_guard lock(mu_);
    Slot& s = slot(feed);
    replaced = s.pending && s.has_frame;
    s.frame = std::move(f);
    s.has_frame = true;
    s.end.clear();  // an end still pending is obsolete: the source restarted
    s.pending = true;
  }
  if (replaced) ++replaced_;
  cv_.notify_one();
}

void JpegEncoder::put_end(int feed, std::string end_json) {
  {
    std::lock_guard lock(mu_);
    Slot& s = slot(feed);
    s.end = std::move(end_json);
    s.pending = true;
  }
  cv_.notify_one();
}

// A throw out of the loop (say, bad_alloc in a message) restarts it; the
// encoder thread only ends when stopped.
void JpegEncoder::run() {
  for (;;) {
    try {
      loop();
      return;
    } catch (...) {
    }
  }
}

void JpegEncoder::loop() {
  const std::vector<int> params{cv::IMWRITE_JPEG_QUALITY, quality_};
  std::vector<unsigned char> jpeg;
  cv::Mat scaled;
  for (;;) {
    int feed = -1;
    Slot s;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] {
        return stopping_ || std::any_of(slots_.begin(), slots_.end(), [](const Slot& x) { return x.pending; });
      });
      if (stopping_) return;
      for (std::size_t k = 0; k < slots_.size() && feed < 0; ++k) {
        const std::size_t i = (next_ + k) % slots_.size();
        if (slots_[i].pending) feed = int(i);
      }
      next_ = std::size_t(feed) + 1;
      s = std::move(slots_[std::size_t(feed)]);
      slots_[std::size_t(feed)] = Slot{};
    }
    if (s.has_frame) {
      jpeg.clear();
      const cv::Mat& image = s.frame.image;
      try {
        const cv::Mat* img = &image;
        if (!image.empty() && max_width_ > 0 && image.cols > max_width_) {
          const double f = double(max_width_) / image.cols;
          cv::resize(image, scaled, cv::Size(max_width_, std::max(1, int(image.rows * f + 0.5))), 0, 0, cv::INTER_AREA);
          img = &scaled;
        }
        if (!img->empty() && (img->depth() == CV_8U) && (img->channels() == 1 || img->channels() == 3)) {
          cv::imencode(".jpg", *img, jpeg, params);
          ++encoded_;
        }
      } catch (const std::exception&) {
        jpeg.clear();  // an odd image: the viewer still gets the boxes
      }
      deliver_(feed, pack_viewer_message(s.frame.json, jpeg), false);
    }
    if (!s.end.empty()) deliver_(feed, pack_viewer_message(s.end, {}), true);
  }
}

}  // namespace cuetrack
