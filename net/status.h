// What the daemon reports about itself: plain data, filled by the daemon
// (daemon/), read by the HTTP endpoints (/metrics, /api/sources, /healthz)
// and anything else that shows state. No code here moves or computes it.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "net/track_server.h"
#include "pipeline/capture/source.h"
#include "pipeline/latency_stats.h"

namespace cuetrack {

struct FeedStatus {
  std::string name;           // source name from the config
  std::string uri;            // what it reads
  std::string kind;           // video | images | mot | v4l2 | stream
  bool live = false;          // live sources drop frames when behind
  std::string state;          // starting | running | reconnecting | ended | failed | stopped
  SourceHealth source;        // connection state and counters from the source
  std::uint64_t frames = 0;   // frames processed
  std::uint64_t dropped = 0;  // live frames dropped because the pipeline was behind
  double fps = 0;             // frames per second over the last 5 s (since start until then)
  int tracks = 0;             // targets reported Tracked in the last frame
  int last_frame = 0;         // frame number of the last processed frame
  std::int64_t last_frame_unix_ns = 0;  // capture time of that frame
  LatencyStats latency;       // cumulative per-stage latency histograms
};

struct DaemonStatus {
  std::vector<FeedStatus> feeds;
  std::size_t stream_clients = 0;  // TCP/Unix stream clients connected now
  TrackServer::Stats stream;       // stream server counters
  double uptime_s = 0;
};

using StatusProvider = std::function<DaemonStatus()>;

}  // namespace cuetrack
