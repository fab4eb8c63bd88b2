// Output stage: where finished frames go, in frame order.
//
//   FramePacket (tracks, ended, stage_ms) --> FrameSink::consume (MOT file, socket, broker, viewer)
//
// Sinks are called from one thread at a time, in frame order. Where sinks
// live: the interface, file sinks and sinks that only pass frames on
// (relay_sink.h) here in pipeline/output/; every sink that speaks a network
// protocol in net/, beside its protocol (stream_sink, mqtt_publisher,
// viewer_sink).
#pragma once

#include <string>
#include <vector>

#include "pipeline/frame.h"

namespace cuetrack {

class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void consume(const FramePacket& p) = 0;
  // End of stream: the tracks still alive have ended at `last_frame`.
  virtual void finish(const std::string& source, int last_frame, int frames, const std::vector<TrackEnd>& ended) {}
};

}  // namespace cuetrack
