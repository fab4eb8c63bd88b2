// The daemon's HTTP port (docs/http.md): Prometheus metrics, a health check,
// a JSON API and a live viewer, all on one listening socket.
//
//   GET /metrics      Prometheus text exposition (per-source counters, latency histograms)
//   GET /healthz      200 "ok" or 503 with the reason
//   GET /api/sources  JSON array: every feed with its status
//   GET /             the live viewer (embedded page; needs no files on disk)
//   GET /ws, /ws/<feed>  WebSocket: viewer frames of every feed / of one feed
//
// Here: the transport (one Asio I/O thread), the routing and the HTTP and
// WebSocket sessions. The server reads the daemon's state through a
// StatusProvider, called on the I/O thread for each /metrics, /healthz and
// /api/sources request. Video for the viewer comes from one FrameSink per
// feed (viewer_sink(), net/viewer_sink.h): only while a viewer watches that
// feed it hands at most viewer_fps frames a second to the encoder thread
// (net/jpeg_encoder.h), whose messages the I/O thread sends. consume() never
// waits on the network or on the encoder; a slow viewer only ever gets the
// newest frame of each feed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "core/clock.h"
#include "core/options.h"
#include "net/status.h"
#include "pipeline/output/sink.h"

namespace cuetrack {

struct HttpConfig {
  // false: the server binds nothing, port() is 0 and the viewer sinks drop
  // every frame at once (so the daemon can wire it unconditionally).
  bool enabled = true;
  std::string host = "127.0.0.1";
  int port = 8080;  // 0 = ephemeral (tests); see port()
  int viewer_fps = 5;
  int jpeg_quality = 70;
  // Connections served at once (HTTP and WebSocket together); further ones
  // get "503 too many clients" and are closed.
  int max_clients = 16;
  // Frames wider than this are scaled down before JPEG encoding (boxes keep
  // source coordinates; the page scales). 0 = never scale.
  int viewer_max_width = 1280;
  int viewer_trail = 20;

  template <class V>
  void visit(V& v) {
    v.field("enabled", enabled, "serve HTTP at all (`false`: nothing is bound, viewer sinks drop frames at once)");
    v.field("host", host, "address or name to listen on (localhost only by default)");
    v.check("host", host.empty() ? "must not be empty" : "");
    v.field("port", port, closed(0, 65535),
            "port of `/metrics`, `/healthz`, `/api/sources` and the viewer at `/` (0 = any free port, logged)");
    v.field("viewer_fps", viewer_fps, closed(1, 60),
            "viewer frames per second per feed; frames are JPEG-encoded only while a viewer watches");
    v.field("jpeg_quality", jpeg_quality, closed(1, 100), "JPEG quality of viewer frames");
    v.field("max_clients", max_clients, closed(1, 10000), "concurrent HTTP and WebSocket clients");
    v.field("viewer_max_width", viewer_max_width, closed(0, 100000),
            "viewer frames wider than this are downscaled before encoding (0 = never; else >= 16)");
    v.check("viewer_max_width", viewer_max_width > 0 && viewer_max_width < 16
                                    ? "must be 0 (no limit) or >= 16, got " + std::to_string(viewer_max_width)
                                    : "");
    v.field("viewer_trail", viewer_trail, closed(0, 1000), "trail length per track id, in frames (0 = no trails)");
  }
  bool operator==(const HttpConfig&) const = default;
};

// Checks every key without binding. Throws InputError naming the key
// ("http.port: must be in [0, 65535], got 70000").
void validate(const HttpConfig& config);

class HttpServer {
 public:
  // Binds and starts the I/O and encoder threads (nothing when disabled).
  // Throws InputError naming http.<key> for invalid values, and http.host /
  // http.port when the address cannot be resolved or bound (with the OS
  // reason). `status` may be empty: the status endpoints then answer 503.
  // The viewer's rate limit (viewer_fps) and the pipeline rate it shows run
  // on `clock` (tests pass a fake one).
  HttpServer(const HttpConfig& config, StatusProvider status, const Clock& clock = steady_clock());
  // Closes every connection and joins the threads. The sinks handed out by
  // viewer_sink() die with the server: stop the pipeline first.
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // The bound port (the real one when config.port was 0); 0 when disabled.
  int port() const;

  // The viewer sink of a feed, created on first use; the same name gives the
  // same sink. Thread safe. The reference stays valid for the server's life.
  // Each sink must be fed from one thread at a time (FrameSink contract).
  FrameSink& viewer_sink(const std::string& feed_name);

  struct Stats {
    std::uint64_t http_requests = 0;           // requests answered (any status)
    std::uint64_t clients_rejected = 0;        // over max_clients
    std::size_t viewers = 0;                   // WebSocket viewers connected now
    std::uint64_t viewer_frames_encoded = 0;   // frames JPEG-encoded for viewers
    std::uint64_t viewer_frames_sent = 0;      // frame messages written to viewers
    std::uint64_t viewer_frames_dropped = 0;   // replaced by a newer frame before a slow viewer took them
  };
  Stats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cuetrack
