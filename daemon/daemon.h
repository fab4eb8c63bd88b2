// The daemon: several named feeds, each with its own pipeline on its own
// thread, sharing one track stream server. One feed's failure never stalls
// another; SIGHUP reloads the configuration (a broken file is refused and
// the running one kept) and touches only the feeds whose configuration
// changed; SIGTERM drains every pipeline and flushes outputs.
//
//   feeds[i] ──► Pipeline (thread) ──► sinks: RelaySink ─► StreamSink ─► TrackServer (shared)
//                                                       ─► MQTT, viewer (shared)
//                                            MotResultWriter (output.mot_file)
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "config/config.h"
#include "core/clock.h"
#include "net/status.h"

namespace cuetrack {

class Daemon {
 public:
  struct Options {
    std::string config_path;
    int wait_for_clients = 0;   // hold the feeds until this many stream clients are connected
    double wait_timeout_s = 30;
    std::string state_dir;  // --state-dir: tracker snapshots (daemon/tracker_state.h); "" = state.dir, $STATE_DIRECTORY
    // The daemon's loops, its fps gauges and uptime, the wait for clients, the snapshot interval and
    // a snapshot's age, the viewer's rate limit and MQTT's backoff run on it (tests pass a fake one).
    const Clock* clock = &steady_clock();
  };

  // Loads and validates the config; binds the servers. Throws InputError.
  explicit Daemon(Options opt);
  ~Daemon();

  // Runs until `stop` is set or every feed has ended. `reload` is polled and
  // cleared: when set, the config file is re-read and applied.
  // Returns the exit code: 0 when every feed ended normally or on stop,
  // 1 when a feed failed.
  int run(const std::atomic<bool>& stop, std::atomic<bool>& reload);

  DaemonStatus status() const;
  int stream_port() const;
  int http_port() const;

 private:
  struct Feed;
  std::unique_ptr<Feed> launch(const FeedConfig& fc);
  void start_feeds();
  void start_mqtt();
  void start_http();
  void stop_feeds();
  // Points every feed's relay at the current daemon-wide sinks; without
  // MQTT / HTTP while those are being replaced.
  void retarget(bool with_mqtt = true, bool with_http = true);
  bool apply_reload();
  void log_status(double dt);
  void sample_fps();
  void publish_source_states();
  void resolve_state();

  Options opt_;
  Config cfg_;
  std::string state_dir_;  // "" = no snapshots
  std::unique_ptr<class TrackServer> server_;
  std::unique_ptr<class StreamSink> stream_;
  std::unique_ptr<class MqttPublisher> mqtt_;  // when mqtt.enabled
  std::unique_ptr<class HttpServer> http_;     // /metrics, /healthz, /api/sources, viewer
  // Guards feeds_ (the vector, not the feeds' own state) and the server_
  // pointer: status() runs on the HTTP thread while a reload may rebind.
  mutable std::mutex feeds_mu_;
  std::vector<std::unique_ptr<Feed>> feeds_;
  Clock::time_point started_;
};

}  // namespace cuetrack
