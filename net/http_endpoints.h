// What the status endpoints answer, as plain functions of the daemon's
// status (no networking here; net/http_server.cc serves them and the tests
// check them directly). docs/http.md lists every metric and field.
#pragma once

#include <string>

#include "net/http_server.h"
#include "net/status.h"

namespace cuetrack {

// /metrics: Prometheus text exposition format 0.0.4. Every family has its
// # HELP and # TYPE lines; per-feed samples carry source="<name>".
// `http` adds the HTTP server's own counters (viewers, viewer frames).
std::string render_metrics(const DaemonStatus& status, const HttpServer::Stats& http);

// The fixed `le` bounds of cuetrack_stage_latency_seconds, in seconds, as
// written in the label (ascending; +Inf follows them).
struct LatencyBound {
  const char* label;
  double seconds;
};
inline constexpr LatencyBound kLatencyBounds[] = {
    {"0.00001", 1e-5}, {"0.000025", 2.5e-5}, {"0.00005", 5e-5}, {"0.0001", 1e-4}, {"0.00025", 2.5e-4},
    {"0.0005", 5e-4},  {"0.001", 1e-3},      {"0.0025", 2.5e-3}, {"0.005", 5e-3}, {"0.01", 1e-2},
    {"0.025", 2.5e-2}, {"0.05", 5e-2},       {"0.1", 0.1},       {"0.25", 0.25},  {"0.5", 0.5},
    {"1", 1.0},        {"2.5", 2.5},         {"5", 5.0},         {"10", 10.0},
};

// Escapes a Prometheus label value (backslash, double quote, newline).
std::string prometheus_escape(const std::string& value);

// /healthz: healthy when there is at least one feed and every feed is
// running with its source streaming, or has ended or been stopped normally.
// `reason` names each feed at fault ("feed \"cam1\" is reconnecting: <error>"),
// joined by "; ".
struct Health {
  bool ok = false;
  std::string reason;
};
Health evaluate_health(const DaemonStatus& status);

// /api/sources: a JSON array with one object per feed (docs/http.md).
std::string render_sources_json(const DaemonStatus& status);

}  // namespace cuetrack
