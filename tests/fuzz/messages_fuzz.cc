// Fuzzes the track stream's wire format (net/messages.h), both directions.
//
// First input byte even: the rest is a line received from a daemon (what
// `cuetrack watch` feeds to validate_message). validate_message must return
// a verdict and never throw or crash; a line it accepts is a JSON object
// with a non-negative integer "seq" and a string "type".
//
// First byte odd: the rest drives the encoders (FuzzedDataProvider). Any
// frame / track_end / end / source_state / error message built from in-range
// values, numbered with insert_seq, must be one line that validate_message
// accepts and that parses back to the same values (numbers to the rounding
// the encoder documents, strings exactly when they are valid UTF-8).
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "net/messages.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;
using nlohmann::json;

namespace {

void check_received_line(std::string_view line) {
  std::optional<std::string> verdict;
  try {
    verdict = validate_message(line);
  } catch (const std::exception& e) {
    fuzz::unexpected_exception(e.what());
  }
  if (verdict) {
    FUZZ_CHECK(!verdict->empty(), "empty violation text");
    return;
  }
  if (!line.empty() && line.back() == '\n') line.remove_suffix(1);
  const json m = json::parse(line, nullptr, false);
  FUZZ_CHECK(m.is_object(), "accepted a non-object");
  FUZZ_CHECK(m.contains("seq") && (m["seq"].is_number_unsigned() || (m["seq"].is_number_integer() && m["seq"] >= 0)),
             "accepted without a non-negative integer seq");
  FUZZ_CHECK(m.contains("type") && m["type"].is_string(), "accepted without a string type");
}

// True when `s` is valid UTF-8 that nlohmann's parser would also accept back
// (the encoder then keeps it byte for byte).
bool valid_utf8(const std::string& s) {
  try {
    (void)json(s).dump();  // throws type_error 316 on invalid UTF-8
    return true;
  } catch (const json::exception&) {
    return false;
  }
}

double rounded(double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  const double r = std::round(v * scale) / scale;
  return std::isfinite(r) ? r : v;
}

bool near(const json& j, double want, int decimals) {
  if (!j.is_number()) return false;
  const double got = j.get<double>(), r = rounded(want, decimals);
  return got == r || std::fabs(got - r) <= 1e-9 * std::fabs(r);
}

// A finite double from the provider: any magnitude, sometimes a "normal" one.
double finite(FuzzedDataProvider& in, double lo, double hi) {
  double v = in.ConsumeBool() ? in.ConsumeFloatingPointInRange(lo, hi) : in.ConsumeFloatingPoint<double>();
  if (!std::isfinite(v) || v < lo || v > hi) v = lo;
  return v;
}

// Encodes, numbers and checks one message; returns its parsed form.
json accept(const std::string& encoded, std::uint64_t seq) {
  FUZZ_CHECK(encoded.find('\n') == std::string::npos, "encoder output has a newline");
  std::string line;
  try {
    line = insert_seq(encoded, seq);
  } catch (const std::exception& e) {
    FUZZ_CHECK(false, "insert_seq refused an encoder's output: %s", e.what());
  }
  const auto verdict = validate_message(line + "\n");
  FUZZ_CHECK(!verdict, "encoded message rejected: %s\n  %s", verdict->c_str(), line.c_str());
  const json m = json::parse(line, nullptr, false);
  FUZZ_CHECK(m.is_object() && m["seq"] == seq, "seq lost: %s", line.c_str());
  return m;
}

void check_encoders(FuzzedDataProvider& in) {
  const std::string source = in.ConsumeRandomLengthString(64);
  const bool utf8 = valid_utf8(source);
  const std::uint64_t seq = in.ConsumeIntegral<std::uint64_t>();
  switch (in.ConsumeIntegralInRange(0, 4)) {
    case 0: {
      FramePacket p;
      p.source = source;
      p.frame = in.ConsumeIntegralInRange(1, std::numeric_limits<int>::max());
      p.capture_unix_ns = in.ConsumeIntegralInRange<std::int64_t>(0, std::numeric_limits<std::int64_t>::max());
      for (double& ms : p.stage_ms) ms = finite(in, 0, 1e12);
      const int n = in.ConsumeIntegralInRange(0, 20);
      for (int i = 0; i < n; ++i) {
        TrackOutput t;
        t.id = in.ConsumeIntegralInRange(1, std::numeric_limits<int>::max());
        t.box = Box{finite(in, -1e300, 1e300), finite(in, -1e300, 1e300), finite(in, 0, 1e300), finite(in, 0, 1e300)};
        t.score = finite(in, -1e300, 1e300);
        t.state = TrackState(in.ConsumeIntegralInRange(0, 2));
        p.tracks.push_back(t);
      }
      const json m = accept(encode_frame_message(p), seq);
      FUZZ_CHECK(m["type"] == "frame" && m["frame"] == p.frame, "frame number lost");
      if (utf8) FUZZ_CHECK(m["source"] == source, "source changed");
      FUZZ_CHECK(m["tracks"].size() == p.tracks.size(), "track count changed");
      for (std::size_t i = 0; i < p.tracks.size(); ++i) {
        const json& t = m["tracks"][i];
        const TrackOutput& o = p.tracks[i];
        FUZZ_CHECK(t["id"] == o.id && t["state"] == track_state_name(o.state), "track %zu id/state changed", i);
        FUZZ_CHECK(near(t["box"][0], o.box.x, 2) && near(t["box"][1], o.box.y, 2) && near(t["box"][2], o.box.w, 2) &&
                       near(t["box"][3], o.box.h, 2) && near(t["score"], o.score, 4),
                   "track %zu box/score changed", i);
      }
      const double ts = m["capture_ts"].get<double>();
      FUZZ_CHECK(std::fabs(ts - double(p.capture_unix_ns) / 1e9) <= 1e-6 + 1e-15 * ts, "capture_ts changed");
      break;
    }
    case 1: {
      TrackEnd e;
      e.id = in.ConsumeIntegralInRange(1, std::numeric_limits<int>::max());
      e.first_frame = in.ConsumeIntegralInRange(1, std::numeric_limits<int>::max());
      e.last_frame = in.ConsumeIntegralInRange(e.first_frame, std::numeric_limits<int>::max());
      e.length = in.ConsumeIntegralInRange(0, std::numeric_limits<int>::max());
      const int frame = in.ConsumeIntegralInRange(1, std::numeric_limits<int>::max());
      const json m = accept(encode_track_end(source, frame, e), seq);
      FUZZ_CHECK(m["id"] == e.id && m["first_frame"] == e.first_frame && m["last_frame"] == e.last_frame &&
                     m["length"] == e.length && m["frame"] == frame,
                 "track_end values changed");
      if (utf8) FUZZ_CHECK(m["source"] == source, "source changed");
      break;
    }
    case 2: {
      const int frames = in.ConsumeIntegralInRange(0, std::numeric_limits<int>::max());
      const json m = accept(encode_end_of_stream(source, frames), seq);
      FUZZ_CHECK(m["frames"] == frames, "frames changed");
      if (utf8) FUZZ_CHECK(m["source"] == source, "source changed");
      break;
    }
    case 3: {
      static const char* kStates[] = {"streaming", "reconnecting", "ended", "failed"};
      const std::string state = kStates[in.ConsumeIntegralInRange(0, 3)];
      const std::uint64_t reconnects = in.ConsumeIntegral<std::uint64_t>();
      const std::string error = in.ConsumeRandomLengthString(256);
      const json m = accept(encode_source_state(source, state, reconnects, error), seq);
      FUZZ_CHECK(m["state"] == state && m["reconnects"] == reconnects, "source_state values changed");
      if (valid_utf8(error)) FUZZ_CHECK(m["error"] == error, "error text changed");
      break;
    }
    default: {
      const json m = accept(encode_error(source), seq);
      if (utf8) FUZZ_CHECK(m["message"] == source, "error message changed");
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  if (data[0] % 2 == 0) {
    check_received_line(std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1));
  } else {
    FuzzedDataProvider in(data + 1, size - 1);
    check_encoders(in);
  }
  return 0;
}
