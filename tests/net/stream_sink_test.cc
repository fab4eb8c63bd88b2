// net/stream_sink: what a feed's frames become on the track stream, read by a
// real client of a TrackServer on loopback: one "frame" message per frame,
// then one "track_end" per track that ended in it; at the end of the stream
// a "track_end" for each track still alive, then "end".
#include "net/stream_sink.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "net/messages.h"
#include "net/track_server.h"
#include "tests/net/test_client.h"

namespace cuetrack {
namespace {

using cuetrack::testing::TestClient;
using cuetrack::testing::wait_until;
using nlohmann::json;

TEST(StreamSink, FramesTrackEndsAndTheEndOfStreamInOrder) {
  ServerConfig c;
  c.port = 0;
  TrackServer server(c);
  TestClient client(server.port());
  ASSERT_TRUE(client.connected());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));

  StreamSink sink(server);
  FramePacket p;
  p.source = "cam1";
  p.frame = 12;
  p.width = 640;
  p.height = 480;
  TrackOutput t;
  t.id = 3;
  t.box = Box{1, 2, 30, 60};
  t.score = 0.8;
  p.tracks.push_back(t);
  p.ended.push_back(TrackEnd{5, 2, 11, 10});
  sink.consume(p);
  sink.finish("cam1", 12, 12, {TrackEnd{3, 4, 12, 9}});

  std::vector<json> got;
  for (int k = 0; k < 4; ++k) {
    auto line = client.read_line();
    ASSERT_TRUE(line) << "message " << k;
    EXPECT_EQ(validate_message(*line), std::nullopt) << *line;
    got.push_back(json::parse(*line));
  }
  EXPECT_EQ(got[0]["type"], "frame");
  EXPECT_EQ(got[0]["frame"], 12);
  ASSERT_EQ(got[0]["tracks"].size(), 1u);
  EXPECT_EQ(got[0]["tracks"][0]["id"], 3);
  EXPECT_EQ(got[1]["type"], "track_end");  // ended in frame 12
  EXPECT_EQ(got[1]["id"], 5);
  EXPECT_EQ(got[1]["frame"], 12);
  EXPECT_EQ(got[1]["last_frame"], 11);
  EXPECT_EQ(got[2]["type"], "track_end");  // alive at the end of the stream
  EXPECT_EQ(got[2]["id"], 3);
  EXPECT_EQ(got[2]["length"], 9);
  EXPECT_EQ(got[3]["type"], "end");
  EXPECT_EQ(got[3]["source"], "cam1");
  EXPECT_EQ(got[3]["frames"], 12);
  for (int k = 0; k < 4; ++k) EXPECT_EQ(got[std::size_t(k)]["seq"], k);
}

}  // namespace
}  // namespace cuetrack
