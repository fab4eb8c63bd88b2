// pipeline/output/relay_sink.h: a feed's one sink, pointed at whatever
// daemon-wide sinks are current.
#include "pipeline/output/relay_sink.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace cuetrack {
namespace {

struct Recorder final : FrameSink {
  std::vector<std::string> calls;
  void consume(const FramePacket& p) override { calls.push_back("frame " + std::to_string(p.frame)); }
  void finish(const std::string& source, int last_frame, int frames, const std::vector<TrackEnd>& ended) override {
    calls.push_back("finish " + source + " " + std::to_string(last_frame) + " " + std::to_string(frames) + " " +
                    std::to_string(ended.size()));
  }
};

TEST(RelaySink, PassesEveryCallToItsCurrentTargets) {
  RelaySink relay;
  FramePacket p;
  p.frame = 1;
  relay.consume(p);  // no targets yet: nothing to reach
  Recorder a, b;
  relay.set({&a, &b});
  p.frame = 2;
  relay.consume(p);
  relay.set({&b});  // a reload replaced a's sink: a hears nothing more
  p.frame = 3;
  relay.consume(p);
  relay.finish("cam1", 3, 3, {TrackEnd{1, 1, 3, 3}});
  EXPECT_EQ(a.calls, (std::vector<std::string>{"frame 2"}));
  EXPECT_EQ(b.calls, (std::vector<std::string>{"frame 2", "frame 3", "finish cam1 3 3 1"}));
}

}  // namespace
}  // namespace cuetrack
