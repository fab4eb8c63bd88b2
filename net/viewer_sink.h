// The sink that feeds the live viewer (docs/http.md): one per feed, created
// by HttpServer::viewer_sink(name). On the pipeline thread it keeps each
// track's trail and the feed's rate, and, only while a viewer watches the
// feed (or every feed), hands at most viewer_fps frames a second to the
// JPEG encoder (net/jpeg_encoder.h): the frame message with the viewer's
// members (width, height, hz, trails) and a private copy of the pixels.
// consume() never waits on the network or on the encoder.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <deque>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/clock.h"
#include "net/jpeg_encoder.h"
#include "pipeline/output/sink.h"

namespace cuetrack {

class ViewerSink final : public FrameSink {
 public:
  // Feed `index` of `encoder` (nullptr: the HTTP port is disabled and every
  // frame is dropped at once). `every_feed_viewers` counts the viewers of
  // every feed (/ws); the rate limit and the rate shown run on `clock`.
  ViewerSink(std::string name, int index, int viewer_fps, int trail, const Clock& clock, JpegEncoder* encoder,
             std::shared_ptr<const std::atomic<int>> every_feed_viewers);
  void consume(const FramePacket& p) override;
  void finish(const std::string& source, int last_frame, int frames, const std::vector<TrackEnd>& ended) override;

  const std::string& name() const { return name_; }
  int index() const { return index_; }
  // The viewers of this feed alone (/ws/<name>); each session holds a share.
  const std::shared_ptr<std::atomic<int>>& watchers() const { return watchers_; }

 private:
  struct Trail {
    std::deque<std::pair<float, float>> points;
    int last_frame = 0;
  };
  bool watched() const;
  double hz() const;
  void update_trails(const FramePacket& p);
  std::string frame_json(const FramePacket& p) const;

  const std::string name_;
  const int index_;
  const int fps_, trail_;
  const Clock& clock_;
  JpegEncoder* const encoder_;
  const std::shared_ptr<const std::atomic<int>> every_feed_;
  const std::shared_ptr<std::atomic<int>> watchers_;

  // Pipeline thread only.
  std::array<Clock::time_point, 16> times_{};
  std::size_t n_times_ = 0;
  Clock::time_point last_handoff_{};
  std::unordered_map<int, Trail> trails_;
  int last_frame_ = 0;
};

}  // namespace cuetrack
