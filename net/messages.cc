#include "net/messages.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace cuetrack {
namespace {

// --- writing -------------------------------------------------------------
// The encoders write JSON by hand: member order is fixed (type first, as in
// the docs), number formatting is controlled, and a frame costs no DOM.

// Appends `s` as a JSON string. Invalid UTF-8 bytes become U+FFFD so that
// any strict JSON parser accepts the line (source names may come from paths).
void append_string(std::string& out, std::string_view s) {
  out.push_back('"');
  std::size_t i = 0;
  while (i < s.size()) {
    unsigned char c = static_cast<unsigned char>(s[i]);
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(static_cast<char>(c));
      ++i;
    } else if (c < 0x20) {
      switch (c) {
        case '\n': out += "\\n"; break;
        case '\r': out += "\\r"; break;
        case '\t': out += "\\t"; break;
        default: {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        }
      }
      ++i;
    } else if (c < 0x80) {
      out.push_back(static_cast<char>(c));
      ++i;
    } else {
      // Length and validity of a multi-byte sequence (RFC 3629: no
      // overlongs, no surrogates, nothing above U+10FFFF).
      std::size_t len = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 0;
      bool ok = len != 0 && c >= 0xC2 && c <= 0xF4 && i + len <= s.size();
      for (std::size_t k = 1; ok && k < len; ++k)
        ok = (static_cast<unsigned char>(s[i + k]) & 0xC0) == 0x80;
      if (ok && len == 3) {
        unsigned char c1 = static_cast<unsigned char>(s[i + 1]);
        ok = !(c == 0xE0 && c1 < 0xA0) && !(c == 0xED && c1 >= 0xA0);
      }
      if (ok && len == 4) {
        unsigned char c1 = static_cast<unsigned char>(s[i + 1]);
        ok = !(c == 0xF0 && c1 < 0x90) && !(c == 0xF4 && c1 >= 0x90);
      }
      if (ok) {
        out.append(s.substr(i, len));
        i += len;
      } else {
        out += "\xEF\xBF\xBD";
        ++i;
      }
    }
  }
  out.push_back('"');
}

template <class Int>
void append_int(std::string& out, Int v) {
  char buf[24];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

// Rounds to `decimals` places and writes the shortest text that reads back
// as that value (so 12.5 stays "12.5", not "12.50" or "12.499999").
void append_number(std::string& out, double v, int decimals) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  double scale = std::pow(10.0, decimals);
  double r = std::round(v * scale) / scale;
  if (!std::isfinite(r)) r = v;  // |v| so large that scaling overflowed
  if (r == 0) r = 0;              // no "-0"
  char buf[40];
  auto res = std::to_chars(buf, buf + sizeof buf, r);
  out.append(buf, res.ptr);
}

// Unix seconds with exactly microsecond precision, formatted from the integer
// nanoseconds (a double would lose the last digits at 1.7e9 s).
void append_unix_seconds(std::string& out, std::int64_t ns) {
  std::int64_t us = ns / 1000;  // truncates toward zero
  if (us < 0) {
    out.push_back('-');
    us = -us;
  }
  append_int(out, static_cast<long long>(us / 1000000));
  char frac[8];
  std::snprintf(frac, sizeof frac, ".%06lld", static_cast<long long>(us % 1000000));
  out += frac;
}

void append_key(std::string& out, const char* key) {
  out.push_back('"');
  out += key;  // keys are fixed ASCII identifiers
  out += "\":";
}

// --- validation ------------------------------------------------------------
using nlohmann::json;

bool is_int(const json& v) { return v.is_number_integer(); }
bool is_nonneg_int(const json& v) {
  return v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0);
}

// Each check returns the violation for `key` inside `obj`, or nullopt.
std::optional<std::string> need_string(const json& obj, const std::string& where, const char* key) {
  auto it = obj.find(key);
  if (it == obj.end()) return where + key + ": missing";
  if (!it->is_string()) return where + key + ": expected a string";
  return std::nullopt;
}

std::optional<std::string> need_int(const json& obj, const std::string& where, const char* key,
                                    std::int64_t min) {
  auto it = obj.find(key);
  if (it == obj.end()) return where + key + ": missing";
  if (!is_int(*it)) return where + key + ": expected an integer";
  // Non-negative literals parse as unsigned: compare those unsigned, so that
  // huge values neither wrap nor slip past a positive minimum.
  bool below = it->is_number_unsigned()
                   ? min > 0 && it->get<std::uint64_t>() < static_cast<std::uint64_t>(min)
                   : it->get<std::int64_t>() < min;
  if (below)
    return where + key + ": must be >= " + std::to_string(min);
  return std::nullopt;
}

std::optional<std::string> need_number(const json& obj, const std::string& where, const char* key,
                                       bool nonneg) {
  auto it = obj.find(key);
  if (it == obj.end()) return where + key + ": missing";
  if (!it->is_number()) return where + key + ": expected a number";
  if (nonneg && it->get<double>() < 0) return where + key + ": must be >= 0";
  return std::nullopt;
}

#define CUETRACK_CHECK(expr)      \
  do {                            \
    if (auto v_ = (expr)) return v_; \
  } while (0)

std::optional<std::string> validate_frame(const json& m) {
  CUETRACK_CHECK(need_string(m, "", "source"));
  CUETRACK_CHECK(need_int(m, "", "frame", 1));
  if (m.contains("segment")) CUETRACK_CHECK(need_int(m, "", "segment", 0));
  CUETRACK_CHECK(need_number(m, "", "capture_ts", true));
  auto lat = m.find("latency_ms");
  if (lat == m.end()) return std::string("latency_ms: missing");
  if (!lat->is_object()) return std::string("latency_ms: expected an object");
  for (int s = 0; s < kStageCount; ++s)
    CUETRACK_CHECK(need_number(*lat, "latency_ms.", stage_name(s), true));
  CUETRACK_CHECK(need_number(*lat, "latency_ms.", "total", true));
  auto tracks = m.find("tracks");
  if (tracks == m.end()) return std::string("tracks: missing");
  if (!tracks->is_array()) return std::string("tracks: expected an array");
  for (std::size_t i = 0; i < tracks->size(); ++i) {
    const json& t = (*tracks)[i];
    std::string where = "tracks[" + std::to_string(i) + "]";
    if (!t.is_object()) return where + ": expected an object";
    where += ".";
    CUETRACK_CHECK(need_int(t, where, "id", 0));  // 0: a tentative track, no identity yet
    auto box = t.find("box");
    if (box == t.end()) return where + "box: missing";
    bool box_ok = box->is_array() && box->size() == 4;
    for (std::size_t k = 0; box_ok && k < 4; ++k) box_ok = (*box)[k].is_number();
    if (!box_ok) return where + "box: expected an array of 4 numbers [x, y, w, h]";
    if ((*box)[2].get<double>() < 0 || (*box)[3].get<double>() < 0)
      return where + "box: width and height must be >= 0";
    CUETRACK_CHECK(need_number(t, where, "score", false));
    CUETRACK_CHECK(need_string(t, where, "state"));
    const std::string& st = t["state"].get_ref<const std::string&>();
    if (st != track_state_name(TrackState::Tentative) && st != track_state_name(TrackState::Tracked) &&
        st != track_state_name(TrackState::Lost))
      return where + "state: unknown state \"" + st + "\"";
    if (t["id"].get<std::uint64_t>() == 0 && st != track_state_name(TrackState::Tentative))
      return where + "id: 0 (no identity) is only for state \"tentative\"";
  }
  return std::nullopt;
}

std::optional<std::string> validate_track_end(const json& m) {
  CUETRACK_CHECK(need_string(m, "", "source"));
  CUETRACK_CHECK(need_int(m, "", "frame", 1));
  CUETRACK_CHECK(need_int(m, "", "id", 1));
  CUETRACK_CHECK(need_int(m, "", "first_frame", 1));
  CUETRACK_CHECK(need_int(m, "", "last_frame", 1));
  CUETRACK_CHECK(need_int(m, "", "length", 0));
  if (m["last_frame"].get<std::uint64_t>() < m["first_frame"].get<std::uint64_t>())
    return std::string("last_frame: must be >= first_frame");
  return std::nullopt;
}

std::optional<std::string> validate_reload(const json& m) {
  for (const char* key : {"kept", "restarted", "started", "stopped", "changed"}) {
    auto it = m.find(key);
    if (it == m.end()) return std::string(key) + ": missing";
    if (!it->is_array()) return std::string(key) + ": expected an array of strings";
    for (const json& v : *it)
      if (!v.is_string()) return std::string(key) + ": expected an array of strings";
  }
  return std::nullopt;
}

std::optional<std::string> validate_source_state(const json& m) {
  CUETRACK_CHECK(need_string(m, "", "source"));
  CUETRACK_CHECK(need_string(m, "", "state"));
  const std::string& st = m["state"].get_ref<const std::string&>();
  if (st != "streaming" && st != "reconnecting" && st != "ended" && st != "failed")
    return "state: unknown state \"" + st + "\" (expected streaming, reconnecting, ended or failed)";
  CUETRACK_CHECK(need_int(m, "", "reconnects", 0));
  CUETRACK_CHECK(need_string(m, "", "error"));
  return std::nullopt;
}

}  // namespace

std::string encode_frame_message(const FramePacket& p) {
  std::string out;
  out.reserve(200 + 80 * p.tracks.size());
  out += "{\"type\":\"frame\",";
  append_key(out, "source");
  append_string(out, p.source);
  out += ',';
  append_key(out, "frame");
  append_int(out, p.frame);
  out += ',';
  append_key(out, "segment");
  append_int(out, p.segment);
  out += ',';
  append_key(out, "capture_ts");
  append_unix_seconds(out, p.capture_unix_ns);
  out += ",\"latency_ms\":{";
  double total = 0;
  for (int s = 0; s < kStageCount; ++s) {
    append_key(out, stage_name(s));
    append_number(out, p.stage_ms[s], 3);
    out += ',';
    total += p.stage_ms[s];
  }
  append_key(out, "total");
  append_number(out, total, 3);
  out += "},\"tracks\":[";
  for (std::size_t i = 0; i < p.tracks.size(); ++i) {
    const TrackOutput& t = p.tracks[i];
    if (i) out += ',';
    out += "{\"id\":";
    append_int(out, t.id);
    out += ",\"box\":[";
    append_number(out, t.box.x, 2);
    out += ',';
    append_number(out, t.box.y, 2);
    out += ',';
    append_number(out, t.box.w, 2);
    out += ',';
    append_number(out, t.box.h, 2);
    out += "],\"score\":";
    append_number(out, t.score, 4);
    out += ",\"state\":\"";
    out += track_state_name(t.state);
    out += "\"}";
  }
  out += "]}";
  return out;
}

std::string encode_track_end(const std::string& source, int frame, const TrackEnd& e) {
  std::string out = "{\"type\":\"track_end\",\"source\":";
  append_string(out, source);
  out += ",\"frame\":";
  append_int(out, frame);
  out += ",\"id\":";
  append_int(out, e.id);
  out += ",\"first_frame\":";
  append_int(out, e.first_frame);
  out += ",\"last_frame\":";
  append_int(out, e.last_frame);
  out += ",\"length\":";
  append_int(out, e.length);
  out += '}';
  return out;
}

std::string encode_reload(const ReloadSummary& r) {
  std::string out = "{\"type\":\"reload\"";
  const std::pair<const char*, const std::vector<std::string>*> lists[] = {
      {"kept", &r.kept}, {"restarted", &r.restarted}, {"started", &r.started}, {"stopped", &r.stopped},
      {"changed", &r.changed}};
  for (const auto& [key, names] : lists) {
    out += ',';
    append_key(out, key);
    out += '[';
    for (std::size_t i = 0; i < names->size(); ++i) {
      if (i) out += ',';
      append_string(out, (*names)[i]);
    }
    out += ']';
  }
  out += '}';
  return out;
}

std::string encode_end_of_stream(const std::string& source, int frames) {
  std::string out = "{\"type\":\"end\",\"source\":";
  append_string(out, source);
  out += ",\"frames\":";
  append_int(out, frames);
  out += '}';
  return out;
}

std::string encode_source_state(const std::string& source, const std::string& state,
                                std::uint64_t reconnects, const std::string& error) {
  std::string out = "{\"type\":\"source_state\",\"source\":";
  append_string(out, source);
  out += ",\"state\":";
  append_string(out, state);
  out += ",\"reconnects\":";
  append_int(out, reconnects);
  out += ",\"error\":";
  append_string(out, error);
  out += '}';
  return out;
}

std::string encode_error(const std::string& message) {
  std::string out = "{\"type\":\"error\",\"message\":";
  append_string(out, message);
  out += '}';
  return out;
}

std::string insert_seq(std::string_view object, std::uint64_t seq) {
  if (object.size() < 2 || object.front() != '{' || object.back() != '}')
    throw std::invalid_argument("stream message must be a JSON object \"{...}\"");
  if (object.find('\n') != std::string_view::npos)
    throw std::invalid_argument("stream message must not contain a newline");
  std::string out;
  out.reserve(object.size() + 24);
  out += "{\"seq\":";
  append_int(out, seq);
  // An empty object "{}" (or "{ }") takes no separating comma.
  std::size_t first = object.find_first_not_of(" \t\r", 1);
  if (object[first] != '}') out += ',';
  out.append(object.substr(1));
  return out;
}

std::optional<std::string> validate_message(std::string_view line) {
  if (!line.empty() && line.back() == '\n') line.remove_suffix(1);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  json m = json::parse(line.begin(), line.end(), nullptr, /*allow_exceptions=*/false);
  if (m.is_discarded()) return std::string("not valid JSON");
  if (!m.is_object()) return std::string("expected a JSON object");
  auto seq = m.find("seq");
  if (seq == m.end()) return std::string("seq: missing");
  if (!is_nonneg_int(*seq)) return std::string("seq: expected a non-negative integer");
  auto type = m.find("type");
  if (type == m.end()) return std::string("type: missing");
  if (!type->is_string()) return std::string("type: expected a string");
  const std::string& t = type->get_ref<const std::string&>();
  if (t == "frame") return validate_frame(m);
  if (t == "track_end") return validate_track_end(m);
  if (t == "end") {
    CUETRACK_CHECK(need_string(m, "", "source"));
    CUETRACK_CHECK(need_int(m, "", "frames", 0));
    return std::nullopt;
  }
  if (t == "source_state") return validate_source_state(m);
  if (t == "reload") return validate_reload(m);
  if (t == "error") return need_string(m, "", "message");
  return "type: unknown message type \"" + t + "\"";
}

}  // namespace cuetrack
