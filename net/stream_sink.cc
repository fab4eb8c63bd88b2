#include "net/stream_sink.h"

#include "net/messages.h"

namespace cuetrack {

void StreamSink::consume(const FramePacket& p) {
  server_.publish(encode_frame_message(p));
  for (const TrackEnd& e : p.ended) server_.publish(encode_track_end(p.source, p.frame, e));
}

void StreamSink::finish(const std::string& source, int last_frame, int frames, const std::vector<TrackEnd>& ended) {
  for (const TrackEnd& e : ended) server_.publish(encode_track_end(source, last_frame, e));
  server_.publish(encode_end_of_stream(source, frames));
}

}  // namespace cuetrack
