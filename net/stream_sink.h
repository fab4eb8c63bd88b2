// Output to socket clients: every frame becomes one "frame" message and
// every ended track one "track_end" message (docs/stream.md).
#pragma once

#include "net/track_server.h"
#include "pipeline/output/sink.h"

namespace cuetrack {

class StreamSink final : public FrameSink {
 public:
  explicit StreamSink(TrackServer& server) : server_(server) {}
  void consume(const FramePacket& p) override;
  void finish(const std::string& source, int last_frame, int frames, const std::vector<TrackEnd>& ended) override;

 private:
  TrackServer& server_;
};

}  // namespace cuetrack
