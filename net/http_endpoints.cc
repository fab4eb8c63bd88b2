#include "net/http_endpoints.h"

#include <charconv>
#include <cmath>
#include <functional>
#include <limits>

#include <nlohmann/json.hpp>

namespace cuetrack {
namespace {

// Prometheus sample values: shortest round-trip form, +Inf/-Inf/NaN spelled
// as the format wants them.
std::string num(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
std::string num(std::uint64_t v) { return std::to_string(v); }

// The feed states the daemon uses (net/status.h); cuetrack_feed_state has
// one series per state so dashboards can graph transitions.
constexpr const char* kFeedStates[] = {"starting", "running", "reconnecting", "ended", "failed", "stopped"};

class Writer {
 public:
  explicit Writer(std::string& out) : out_(out) {}
  void family(const char* name, const char* type, const char* help) {
    out_ += "# HELP ";
    out_ += name;
    out_ += ' ';
    out_ += help;
    out_ += "\n# TYPE ";
    out_ += name;
    out_ += ' ';
    out_ += type;
    out_ += '\n';
  }
  // labels: already formatted `k="v",k2="v2"` (may be empty).
  void sample(const std::string& name, const std::string& labels, const std::string& value) {
    out_ += name;
    if (!labels.empty()) {
      out_ += '{';
      out_ += labels;
      out_ += '}';
    }
    out_ += ' ';
    out_ += value;
    out_ += '\n';
  }

 private:
  std::string& out_;
};

std::string label(const char* key, const std::string& value) {
  return std::string(key) + "=\"" + prometheus_escape(value) + "\"";
}

bool source_up(const FeedStatus& f) { return f.state == "running" && f.source.state == "streaming"; }

void latency_histograms(Writer& w, const DaemonStatus& s) {
  w.family("cuetrack_stage_latency_seconds", "histogram",
           "Time a frame spent in each pipeline stage; stage=\"total\" is capture to output.");
  for (const FeedStatus& f : s.feeds) {
    const std::string src = label("source", f.name);
    for (int st = 0; st <= kStageCount; ++st) {
      const LatencyHistogram& h = st < kStageCount ? f.latency.stage[std::size_t(st)] : f.latency.total;
      const std::string labels = src + "," + label("stage", st < kStageCount ? stage_name(st) : "total");
      for (const LatencyBound& b : kLatencyBounds)
        w.sample("cuetrack_stage_latency_seconds_bucket", labels + ",le=\"" + b.label + "\"",
                 num(h.count_at_or_below(b.seconds * 1e3)));
      w.sample("cuetrack_stage_latency_seconds_bucket", labels + ",le=\"+Inf\"", num(h.count()));
      w.sample("cuetrack_stage_latency_seconds_sum", labels, num(h.sum() / 1e3));
      w.sample("cuetrack_stage_latency_seconds_count", labels, num(h.count()));
    }
  }
}

}  // namespace

std::string prometheus_escape(const std::string& value) {
  std::string out;
  out.reserve(value.size());
  for (char c : value) {
    if (c == '\\') out += "\\\\";
    else if (c == '"') out += "\\\"";
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}

std::string render_metrics(const DaemonStatus& s, const HttpServer::Stats& http) {
  std::string out;
  out.reserve(4096 + s.feeds.size() * 12000);
  Writer w(out);

  using FeedValue = std::function<std::string(const FeedStatus&)>;
  auto per_feed = [&](const char* name, const char* type, const char* help, const FeedValue& value) {
    w.family(name, type, help);
    for (const FeedStatus& f : s.feeds) w.sample(name, label("source", f.name), value(f));
  };

  w.family("cuetrack_source_info", "gauge", "Configured feeds (always 1): what each reads.");
  for (const FeedStatus& f : s.feeds)
    w.sample("cuetrack_source_info",
             label("source", f.name) + "," + label("kind", f.kind) + "," + label("uri", f.uri) + "," +
                 label("live", f.live ? "true" : "false"),
             "1");
  per_feed("cuetrack_frames_total", "counter", "Frames processed.", [](const FeedStatus& f) { return num(f.frames); });
  per_feed("cuetrack_fps", "gauge", "Frames processed per second over the last few seconds.",
           [](const FeedStatus& f) { return num(f.fps); });
  per_feed("cuetrack_dropped_frames_total", "counter", "Live frames dropped because the pipeline was behind.",
           [](const FeedStatus& f) { return num(f.dropped); });
  per_feed("cuetrack_source_reconnects_total", "counter", "Successful re-opens of the source after a loss.",
           [](const FeedStatus& f) { return num(f.source.reconnects); });
  per_feed("cuetrack_source_failures_total", "counter", "Source losses (read or open failures).",
           [](const FeedStatus& f) { return num(f.source.failures); });
  per_feed("cuetrack_source_up", "gauge", "1 when the feed is running and its source streaming, else 0.",
           [](const FeedStatus& f) { return std::string(source_up(f) ? "1" : "0"); });

  w.family("cuetrack_feed_state", "gauge", "1 for the feed's current state, 0 for the others.");
  for (const FeedStatus& f : s.feeds) {
    bool known = false;
    for (const char* st : kFeedStates) {
      known = known || f.state == st;
      w.sample("cuetrack_feed_state", label("source", f.name) + "," + label("state", st), f.state == st ? "1" : "0");
    }
    if (!known && !f.state.empty())
      w.sample("cuetrack_feed_state", label("source", f.name) + "," + label("state", f.state), "1");
  }
  per_feed("cuetrack_tracks", "gauge", "Targets reported Tracked in the last frame.",
           [](const FeedStatus& f) { return std::to_string(f.tracks); });
  per_feed("cuetrack_last_frame", "gauge", "Frame number of the last processed frame.",
           [](const FeedStatus& f) { return std::to_string(f.last_frame); });
  per_feed("cuetrack_last_frame_timestamp_seconds", "gauge", "Capture time of the last processed frame (Unix seconds).",
           [](const FeedStatus& f) { return num(double(f.last_frame_unix_ns) / 1e9); });
  latency_histograms(w, s);

  auto global = [&](const char* name, const char* type, const char* help, const std::string& value) {
    w.family(name, type, help);
    w.sample(name, "", value);
  };
  global("cuetrack_stream_clients", "gauge", "Track stream clients connected now.", num(std::uint64_t(s.stream_clients)));
  global("cuetrack_stream_messages_published_total", "counter", "Messages published on the track stream.",
         num(s.stream.messages_published));
  global("cuetrack_stream_messages_dropped_total", "counter", "Stream messages dropped for slow clients (drop_oldest).",
         num(s.stream.messages_dropped));
  global("cuetrack_stream_clients_accepted_total", "counter", "Track stream connections accepted.",
         num(s.stream.clients_accepted));
  global("cuetrack_stream_clients_rejected_total", "counter", "Track stream connections rejected (over max_clients).",
         num(s.stream.clients_rejected));
  global("cuetrack_stream_clients_disconnected_slow_total", "counter",
         "Track stream clients closed by the disconnect policy.", num(s.stream.clients_disconnected_slow));
  global("cuetrack_uptime_seconds", "gauge", "Seconds since the daemon started.", num(s.uptime_s));
  global("cuetrack_http_requests_total", "counter", "HTTP requests answered.", num(http.http_requests));
  global("cuetrack_http_clients_rejected_total", "counter", "HTTP connections rejected (over http.max_clients).",
         num(http.clients_rejected));
  global("cuetrack_viewers", "gauge", "Live viewer WebSocket connections now.", num(std::uint64_t(http.viewers)));
  global("cuetrack_viewer_frames_encoded_total", "counter", "Frames JPEG-encoded for viewers.",
         num(http.viewer_frames_encoded));
  global("cuetrack_viewer_frames_sent_total", "counter", "Frame messages written to viewers.",
         num(http.viewer_frames_sent));
  global("cuetrack_viewer_frames_dropped_total", "counter",
         "Viewer frames replaced by a newer one before a slow viewer took them.", num(http.viewer_frames_dropped));
  return out;
}

Health evaluate_health(const DaemonStatus& s) {
  Health h;
  if (s.feeds.empty()) {
    h.reason = "no feeds";
    return h;
  }
  for (const FeedStatus& f : s.feeds) {
    std::string problem;
    if (f.state == "running") {
      if (f.source.state != "streaming") problem = "source is " + f.source.state;
    } else if (f.state != "ended" && f.state != "stopped") {
      problem = "is " + (f.state.empty() ? std::string("in no state") : f.state);
    }
    if (problem.empty()) continue;
    if (!f.source.last_error.empty()) problem += ": " + f.source.last_error;
    if (!h.reason.empty()) h.reason += "; ";
    h.reason += "feed \"" + f.name + "\" " + problem;
  }
  h.ok = h.reason.empty();
  return h;
}

std::string render_sources_json(const DaemonStatus& s) {
  using nlohmann::json;
  auto latency = [](const LatencyHistogram& h) {
    return json{{"count", h.count()},          {"mean_ms", h.mean()},          {"p50_ms", h.quantile(0.5)},
                {"p90_ms", h.quantile(0.9)},   {"p99_ms", h.quantile(0.99)},   {"max_ms", h.max()}};
  };
  json arr = json::array();
  for (const FeedStatus& f : s.feeds) {
    json lat = json::object();
    for (int st = 0; st < kStageCount; ++st) lat[stage_name(st)] = latency(f.latency.stage[std::size_t(st)]);
    lat["total"] = latency(f.latency.total);
    arr.push_back(json{
        {"name", f.name},
        {"uri", f.uri},
        {"kind", f.kind},
        {"live", f.live},
        {"state", f.state},
        {"up", source_up(f)},
        {"source", {{"state", f.source.state}, {"reconnects", f.source.reconnects},
                    {"failures", f.source.failures}, {"last_error", f.source.last_error}}},
        {"frames", f.frames},
        {"dropped", f.dropped},
        {"fps", f.fps},
        {"tracks", f.tracks},
        {"last_frame", f.last_frame},
        {"last_frame_ts", double(f.last_frame_unix_ns) / 1e9},
        {"latency", lat},
    });
  }
  return arr.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace cuetrack
