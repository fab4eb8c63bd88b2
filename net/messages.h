// The track stream's wire format: newline-delimited JSON, one object a line.
// docs/stream.md is the normative description of every field.
//
// Encoders return the object text WITHOUT the "seq" field: the server numbers
// messages per client and inserts "seq":N right after the opening brace
// (insert_seq), so one encoded message is shared by every client. Encoder
// output is always a single line (no raw newlines) of valid UTF-8 JSON.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/frame.h"

namespace cuetrack {

// {"type":"frame","source":...,"frame":N,"segment":S,"capture_ts":unix seconds,
//  "latency_ms":{<stage_name>:ms,...,"total":sum},"tracks":[{"id","box","score","state"}...]}
// Boxes are rounded to 2 decimals, latencies to 3, scores to 4; capture_ts
// has microsecond precision. Non-finite numbers are written as null (a
// pipeline bug, which validate_message then reports).
std::string encode_frame_message(const FramePacket& p);

// {"type":"track_end","source":...,"frame":N,"id":...,"first_frame":...,"last_frame":...,"length":...}
std::string encode_track_end(const std::string& source, int frame, const TrackEnd& e);

// {"type":"end","source":...,"frames":N}
std::string encode_end_of_stream(const std::string& source, int frames);

// {"type":"source_state","source":...,"state":...,"reconnects":N,"error":...}:
// a source's connection state changed. `state` is one of "streaming",
// "reconnecting", "ended", "failed"; `reconnects` counts reconnection
// attempts so far; `error` is the last error ("" when none).
std::string encode_source_state(const std::string& source, const std::string& state,
                                std::uint64_t reconnects, const std::string& error);

// What a SIGHUP reload did: feeds kept running, restarted (changed or
// failed), started (added), stopped (removed); daemon-wide sections changed
// ("server", "mqtt", "http", "log").
struct ReloadSummary {
  std::vector<std::string> kept, restarted, started, stopped, changed;
};

// {"type":"reload","kept":[...],"restarted":[...],"started":[...],"stopped":[...],"changed":[...]}
std::string encode_reload(const ReloadSummary& r);

// {"type":"error","message":...}: the server's only message to a client it
// rejects (too many clients, bad token). Sent with seq 0.
std::string encode_error(const std::string& message);

// Inserts "seq":N as the first member of `object` ("{...}"). Throws
// std::invalid_argument when `object` is not brace-delimited or contains a
// newline (that would break the line framing).
std::string insert_seq(std::string_view object, std::uint64_t seq);

// Schema check of one received line (with or without its trailing newline).
// Returns a description of the first violation found, e.g.
// "tracks[2].box: expected an array of 4 numbers", or nullopt when valid.
// Unknown extra members are allowed (forward compatibility).
std::optional<std::string> validate_message(std::string_view line);

}  // namespace cuetrack
