// A feed's window on the daemon-wide sinks (the stream server, the MQTT
// publisher, the viewer): the feed's pipeline keeps one RelaySink for its
// whole life, and the daemon points it at whatever sinks are current. A
// reload that replaces the MQTT publisher, restarts the HTTP server or
// rebinds the stream retargets the relay and leaves the running feed, its
// targets and its ids alone.
#pragma once

#include <mutex>
#include <string>
#include <vector>

#include "pipeline/output/sink.h"

namespace cuetrack {

class RelaySink final : public FrameSink {
 public:
  // Thread-safe against consume()/finish(): once set() returns, no call
  // reaches the previous targets any more, so they may be destroyed.
  void set(std::vector<FrameSink*> targets) {
    std::lock_guard lk(mu_);
    targets_ = std::move(targets);
  }
  void consume(const FramePacket& p) override {
    std::lock_guard lk(mu_);
    for (FrameSink* s : targets_) s->consume(p);
  }
  void finish(const std::string& source, int last_frame, int frames, const std::vector<TrackEnd>& ended) override {
    std::lock_guard lk(mu_);
    for (FrameSink* s : targets_) s->finish(source, last_frame, frames, ended);
  }

 private:
  std::mutex mu_;
  std::vector<FrameSink*> targets_;
};

}  // namespace cuetrack
