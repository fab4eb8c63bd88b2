// Encoding round trips (parsed back with nlohmann) and the schema check.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "net/messages.h"

namespace cuetrack {
namespace {

using nlohmann::json;

FramePacket sample_packet() {
  FramePacket p;
  p.source = "vtest";
  p.frame = 13;
  p.capture_unix_ns = 1765680000123456789LL;
  p.stage_ms = {0.4, 3.1, 0.8, 0.1, 0.05, 0.02};
  p.tracks.push_back({3, Box{10.126, 20.004, 30.5, 60.999}, 0.91, TrackState::Tracked});
  p.tracks.push_back({7, Box{-5.0, 0.0, 12.0, 24.0}, 0.4, TrackState::Lost});
  p.tracks.push_back({9, Box{1, 2, 3, 4}, 0.123456, TrackState::Tentative});
  return p;
}

TEST(Messages, FrameRoundTrip) {
  FramePacket p = sample_packet();
  std::string text = encode_frame_message(p);
  EXPECT_EQ(text.find('\n'), std::string::npos);
  EXPECT_EQ(text.rfind("{\"type\":\"frame\",", 0), 0u) << text;
  json m = json::parse(text);
  EXPECT_FALSE(m.contains("seq"));
  EXPECT_EQ(m["type"], "frame");
  EXPECT_EQ(m["source"], "vtest");
  EXPECT_EQ(m["frame"], 13);
  EXPECT_EQ(m["segment"], 0);
  // Microseconds, truncated; the text carries exactly 6 decimals.
  EXPECT_NE(text.find("\"capture_ts\":1765680000.123456,"), std::string::npos) << text;
  EXPECT_NEAR(m["capture_ts"].get<double>(), 1765680000.123456, 1e-6);
  const json& lat = m["latency_ms"];
  double sum = 0;
  for (int s = 0; s < kStageCount; ++s) {
    ASSERT_TRUE(lat.contains(stage_name(s))) << stage_name(s);
    EXPECT_DOUBLE_EQ(lat[stage_name(s)].get<double>(), p.stage_ms[s]);
    sum += p.stage_ms[s];
  }
  EXPECT_NEAR(lat["total"].get<double>(), sum, 1e-9);
  EXPECT_EQ(lat.size(), static_cast<std::size_t>(kStageCount + 1));
  ASSERT_EQ(m["tracks"].size(), 3u);
  const json& t0 = m["tracks"][0];
  EXPECT_EQ(t0["id"], 3);
  EXPECT_EQ(t0["box"], json::parse("[10.13,20.0,30.5,61.0]"));
  EXPECT_DOUBLE_EQ(t0["score"].get<double>(), 0.91);
  EXPECT_EQ(t0["state"], "tracked");
  EXPECT_EQ(m["tracks"][1]["state"], "lost");
  EXPECT_EQ(m["tracks"][1]["box"][0], -5.0);
  EXPECT_EQ(m["tracks"][2]["state"], "tentative");
  EXPECT_DOUBLE_EQ(m["tracks"][2]["score"].get<double>(), 0.1235);
  // Rounded boxes print short: no "10.126" and no float noise.
  EXPECT_NE(text.find("[10.13,20,30.5,61]"), std::string::npos) << text;
}

TEST(Messages, FrameWithoutTracks) {
  FramePacket p;
  p.source = "cam";
  p.frame = 1;
  json m = json::parse(encode_frame_message(p));
  EXPECT_TRUE(m["tracks"].is_array());
  EXPECT_TRUE(m["tracks"].empty());
  EXPECT_EQ(m["capture_ts"].get<double>(), 0.0);
  p.segment = 3;  // the fourth pass of a looping file
  m = json::parse(encode_frame_message(p));
  EXPECT_EQ(m["segment"], 3);
  EXPECT_FALSE(validate_message(insert_seq(encode_frame_message(p), 0)).has_value());
  EXPECT_EQ(m["latency_ms"]["total"].get<double>(), 0.0);
}

TEST(Messages, SourceIsEscapedAndValidUtf8) {
  FramePacket p;
  p.frame = 2;
  p.source = std::string("a\"b\\c\nd\te\x01 caf\xC3\xA9 bad\xFF\xC3 end");
  std::string text = encode_frame_message(p);
  EXPECT_EQ(text.find('\n'), std::string::npos);
  json m = json::parse(text);  // throws on invalid UTF-8
  EXPECT_EQ(m["source"], std::string("a\"b\\c\nd\te\x01 caf\xC3\xA9 bad\xEF\xBF\xBD\xEF\xBF\xBD end"));
  EXPECT_FALSE(validate_message(insert_seq(text, 0)).has_value());
}

TEST(Messages, TrackEndAndEndRoundTrip) {
  json e = json::parse(encode_track_end("vtest", 13, TrackEnd{3, 2, 12, 11}));
  EXPECT_EQ(e, json::parse(R"({"type":"track_end","source":"vtest","frame":13,"id":3,)"
                           R"("first_frame":2,"last_frame":12,"length":11})"));
  json end = json::parse(encode_end_of_stream("vtest", 795));
  EXPECT_EQ(end, json::parse(R"({"type":"end","source":"vtest","frames":795})"));
  json err = json::parse(encode_error("too many clients"));
  EXPECT_EQ(err["type"], "error");
  EXPECT_EQ(err["message"], "too many clients");
}

TEST(Messages, InsertSeq) {
  EXPECT_EQ(insert_seq(R"({"type":"end"})", 0), R"({"seq":0,"type":"end"})");
  EXPECT_EQ(insert_seq(R"({"a":1})", 18446744073709551615ull), R"({"seq":18446744073709551615,"a":1})");
  EXPECT_EQ(insert_seq("{}", 5), R"({"seq":5})");
  EXPECT_EQ(insert_seq("{ }", 5), R"({"seq":5 })");
  EXPECT_THROW(insert_seq("[1]", 0), std::invalid_argument);
  EXPECT_THROW(insert_seq("", 0), std::invalid_argument);
  EXPECT_THROW(insert_seq("{\"a\":1}\n", 0), std::invalid_argument);
  EXPECT_THROW(insert_seq("{\"a\":\n1}", 0), std::invalid_argument);
}

TEST(Messages, ValidateAcceptsEncoderOutputWithSeq) {
  FramePacket p = sample_packet();
  EXPECT_EQ(validate_message(insert_seq(encode_frame_message(p), 0)), std::nullopt);
  EXPECT_EQ(validate_message(insert_seq(encode_frame_message(p), 41) + "\n"), std::nullopt);
  EXPECT_EQ(validate_message(insert_seq(encode_track_end("v", 13, {3, 2, 12, 11}), 1)), std::nullopt);
  EXPECT_EQ(validate_message(insert_seq(encode_end_of_stream("v", 0), 2)), std::nullopt);
  EXPECT_EQ(validate_message(insert_seq(encode_error("full"), 0)), std::nullopt);
  // Unknown extra members are allowed.
  EXPECT_EQ(validate_message(R"({"seq":0,"type":"end","source":"v","frames":3,"future":true})"),
            std::nullopt);
}

// Each bad line must be rejected, and the violation must name what is wrong.
struct BadCase {
  const char* line;
  const char* expect;  // substring of the violation
};

TEST(Messages, ValidateRejectsBadMessages) {
  const std::string lat =
      R"("latency_ms":{"capture":0,"detection":0,"features":0,"scoring":0,"association":0,"output":0,"total":0})";
  const std::string f = R"({"seq":0,"type":"frame","source":"v","frame":1,"capture_ts":1.5,)" + lat;
  std::vector<std::pair<std::string, std::string>> cases = {
      {"", "not valid JSON"},
      {"{\"seq\":0,", "not valid JSON"},
      {"{\"seq\":0,\"type\":\"end\",\"source\":\"v\",\"frames\":1} trailing", "not valid JSON"},
      {"[1,2]", "JSON object"},
      {R"({"type":"end","source":"v","frames":1})", "seq: missing"},
      {R"({"seq":-1,"type":"end","source":"v","frames":1})", "seq"},
      {R"({"seq":1.5,"type":"end","source":"v","frames":1})", "seq"},
      {R"({"seq":"1","type":"end","source":"v","frames":1})", "seq"},
      {R"({"seq":0,"source":"v","frames":1})", "type: missing"},
      {R"({"seq":0,"type":7})", "type"},
      {R"({"seq":0,"type":"frames"})", "unknown message type"},
      {R"({"seq":0,"type":"end","frames":1})", "source: missing"},
      {R"({"seq":0,"type":"end","source":"v","frames":-2})", "frames"},
      {R"({"seq":0,"type":"end","source":"v"})", "frames: missing"},
      {R"({"seq":0,"type":"error"})", "message: missing"},
      {f + R"(})", "tracks: missing"},
      {f + R"(,"tracks":{}})", "tracks: expected an array"},
      {f + R"(,"tracks":[{"id":-3,"box":[1,2,3,4],"score":1,"state":"tracked"}]})", "tracks[0].id"},
      {f + R"(,"tracks":[{"id":0,"box":[1,2,3,4],"score":1,"state":"tracked"}]})", "tracks[0].id"},
      {f + R"(,"tracks":[{"id":1.5,"box":[1,2,3,4],"score":1,"state":"tracked"}]})", "tracks[0].id"},
      {f + R"(,"tracks":[{"box":[1,2,3,4],"score":1,"state":"tracked"}]})", "tracks[0].id: missing"},
      {f + R"(,"tracks":[{"id":1,"box":[1,2,3,4],"score":1,"state":"tracked"},)"
               R"({"id":2,"box":[1,2,3],"score":1,"state":"tracked"}]})",
       "tracks[1].box"},
      {f + R"(,"tracks":[{"id":1,"box":[1,2,"3",4],"score":1,"state":"tracked"}]})", "tracks[0].box"},
      {f + R"(,"tracks":[{"id":1,"box":[1,2,3,4,5],"score":1,"state":"tracked"}]})", "tracks[0].box"},
      {f + R"(,"tracks":[{"id":1,"box":[1,2,-3,4],"score":1,"state":"tracked"}]})", "tracks[0].box"},
      {f + R"(,"tracks":[{"id":1,"box":[1,2,null,4],"score":1,"state":"tracked"}]})", "tracks[0].box"},
      {f + R"(,"tracks":[{"id":1,"box":[1,2,3,4],"state":"tracked"}]})", "tracks[0].score: missing"},
      {f + R"(,"tracks":[{"id":1,"box":[1,2,3,4],"score":1,"state":"gone"}]})", "tracks[0].state"},
      {f + R"(,"tracks":[7]})", "tracks[0]: expected an object"},
      {R"({"seq":0,"type":"frame","source":"v","frame":1,"segment":-1,"capture_ts":1,)" + lat + R"(,"tracks":[]})",
       "segment: must be >= 0"},
      {R"({"seq":0,"type":"frame","source":"v","frame":0,"capture_ts":1,)" + lat + R"(,"tracks":[]})",
       "frame: must be >= 1"},
      {R"({"seq":0,"type":"frame","source":"v","frame":1,"capture_ts":"now",)" + lat + R"(,"tracks":[]})",
       "capture_ts"},
      {R"({"seq":0,"type":"frame","source":"v","frame":1,"capture_ts":1,"latency_ms":{"capture":1},"tracks":[]})",
       "latency_ms.detection: missing"},
      {R"({"seq":0,"type":"track_end","source":"v","frame":3,"id":2,"first_frame":1,"last_frame":2})",
       "length: missing"},
      {R"({"seq":0,"type":"track_end","source":"v","frame":3,"id":-2,"first_frame":1,"last_frame":2,"length":2})",
       "id"},
      {R"({"seq":0,"type":"track_end","source":"v","frame":3,"id":2,"first_frame":5,"last_frame":2,"length":2})",
       "last_frame"},
  };
  for (const auto& [line, expect] : cases) {
    auto v = validate_message(line);
    ASSERT_TRUE(v.has_value()) << "accepted: " << line;
    EXPECT_NE(v->find(expect), std::string::npos) << "line: " << line << "\nviolation: " << *v;
  }
}

TEST(Messages, ATentativeTrackMayHaveNoIdentity) {
  const std::string lat =
      R"("latency_ms":{"capture":0,"detection":0,"features":0,"scoring":0,"association":0,"output":0,"total":0})";
  const std::string f = R"({"seq":0,"type":"frame","source":"v","frame":1,"capture_ts":1.5,)" + lat;
  EXPECT_FALSE(validate_message(f + R"(,"tracks":[{"id":0,"box":[1,2,3,4],"score":1,"state":"tentative"}]})"));
  const auto lost = validate_message(f + R"(,"tracks":[{"id":0,"box":[1,2,3,4],"score":1,"state":"lost"}]})");
  ASSERT_TRUE(lost.has_value());
  EXPECT_NE(lost->find("tracks[0].id: 0"), std::string::npos) << *lost;
}

TEST(Messages, SourceStateRoundTrip) {
  {
    ReloadSummary r;
    r.kept = {"a", "b\"c"};
    r.stopped = {"gone"};
    r.changed = {"mqtt", "log"};
    const std::string text = encode_reload(r);
    EXPECT_EQ(json::parse(text), json::parse(R"({"type":"reload","kept":["a","b\"c"],"restarted":[],"started":[],)"
                                             R"("stopped":["gone"],"changed":["mqtt","log"]})"));
    EXPECT_EQ(validate_message(insert_seq(text, 9)), std::nullopt);
    EXPECT_NE(validate_message(R"({"seq":1,"type":"reload","kept":[1],"restarted":[],"started":[],"stopped":[],"changed":[]})"),
              std::nullopt);
    EXPECT_NE(validate_message(R"({"seq":1,"type":"reload","kept":[]})"), std::nullopt);
  }
  json m = json::parse(encode_source_state("cam1", "reconnecting", 3, "connection refused"));
  EXPECT_EQ(m, json::parse(R"({"type":"source_state","source":"cam1","state":"reconnecting",)"
                           R"("reconnects":3,"error":"connection refused"})"));
  // Member order is fixed: type first.
  EXPECT_EQ(encode_source_state("a", "streaming", 0, ""),
            R"({"type":"source_state","source":"a","state":"streaming","reconnects":0,"error":""})");
  for (const char* st : {"streaming", "reconnecting", "ended", "failed"})
    EXPECT_EQ(validate_message(insert_seq(encode_source_state("s", st, 7, ""), 4)), std::nullopt) << st;
  // Escaping and huge counters survive.
  std::string text = encode_source_state("x\"\n\xff", "failed", 18446744073709551615ull, "bad \"url\"\n");
  EXPECT_EQ(text.find('\n'), std::string::npos);
  EXPECT_EQ(validate_message(insert_seq(text, 0)), std::nullopt);
  json f = json::parse(text);
  EXPECT_EQ(f["reconnects"].get<std::uint64_t>(), 18446744073709551615ull);
  EXPECT_EQ(f["error"], "bad \"url\"\n");
}

TEST(Messages, SourceStateRejectsBadMembers) {
  std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"seq":0,"type":"source_state","state":"streaming","reconnects":0,"error":""})", "source: missing"},
      {R"({"seq":0,"type":"source_state","source":"v","reconnects":0,"error":""})", "state: missing"},
      {R"({"seq":0,"type":"source_state","source":"v","state":"paused","reconnects":0,"error":""})",
       "state: unknown state"},
      {R"({"seq":0,"type":"source_state","source":"v","state":3,"reconnects":0,"error":""})", "state"},
      {R"({"seq":0,"type":"source_state","source":"v","state":"ended","error":""})", "reconnects: missing"},
      {R"({"seq":0,"type":"source_state","source":"v","state":"ended","reconnects":-1,"error":""})",
       "reconnects"},
      {R"({"seq":0,"type":"source_state","source":"v","state":"ended","reconnects":1.5,"error":""})",
       "reconnects"},
      {R"({"seq":0,"type":"source_state","source":"v","state":"ended","reconnects":"2","error":""})",
       "reconnects"},
      {R"({"seq":0,"type":"source_state","source":"v","state":"ended","reconnects":2})", "error: missing"},
      {R"({"seq":0,"type":"source_state","source":"v","state":"ended","reconnects":2,"error":null})",
       "error: expected a string"},
  };
  for (const auto& [line, expect] : cases) {
    auto v = validate_message(line);
    ASSERT_TRUE(v.has_value()) << "accepted: " << line;
    EXPECT_NE(v->find(expect), std::string::npos) << "line: " << line << "\nviolation: " << *v;
  }
}

TEST(Messages, NonFiniteNumbersAreFlagged) {
  FramePacket p = sample_packet();
  p.tracks[0].box.w = std::numeric_limits<double>::quiet_NaN();
  std::string text = encode_frame_message(p);
  ASSERT_NO_THROW(json::parse(text));
  auto v = validate_message(insert_seq(text, 0));
  ASSERT_TRUE(v.has_value());
  EXPECT_NE(v->find("tracks[0].box"), std::string::npos) << *v;
}

}  // namespace
}  // namespace cuetrack
