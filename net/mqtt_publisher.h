// MQTT output: the pipeline's tracks, track start/end events and per-source
// state published to an MQTT broker (docs/mqtt.md is the normative
// description of topics and payloads).
//
//   pipeline output stage --> MqttPublisher::sink(source).consume(p)
//        (encode + bounded queue, never touches the network)
//     --> sender thread --> mosquitto_publish --> libmosquitto's network thread
//
// Publishing never blocks the pipeline: consume() only encodes and queues.
// When the broker is down or slower than the pipeline, the queue fills up to
// max_queued messages and further messages are dropped and counted.
// libmosquitto stays inside the .cc file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/clock.h"
#include "pipeline/frame.h"
#include "pipeline/output/sink.h"

namespace cuetrack {

struct MqttConfig {
  bool enabled = false;  // whether the daemon creates a publisher at all
  std::string host = "127.0.0.1";
  int port = 1883;
  // Topics are <topic_prefix>/<instance>/availability and
  // <topic_prefix>/<instance>/<source>/..., so daemons on several hosts can
  // share one broker and one prefix (docs/mqtt.md, "Many hosts, one broker").
  std::string topic_prefix = "cuetrack";
  // This daemon's topic level: "" = the host name (made a safe level as
  // source names are, mqtt_source_level). Set: one topic level, non-empty,
  // without '/', '+', '#', control characters or invalid UTF-8.
  std::string instance;
  std::string client_id = "";  // empty: cuetrack-<hostname>-<pid> (+ -N for further publishers in a process)
  int qos = 0;                 // 0, 1 or 2, for every message (and the last will)
  int keepalive_s = 30;        // 5..65535
  std::string username, password;  // empty username: anonymous (then password must be empty too)
  // Messages waiting for the network (queued + handed to libmosquitto but not
  // yet written / acknowledged). Beyond this, new tracks/events messages are
  // dropped and counted; retained state messages are never dropped.
  int max_queued = 1000;
  // Reconnect backoff (libmosquitto's): the delay grows from reconnect_min_s
  // to reconnect_max_s (exponential) while the broker stays unreachable.
  int reconnect_min_s = 1;
  int reconnect_max_s = 30;
  // How long the destructor waits to deliver what is queued and the
  // "offline" availability before it disconnects anyway.
  int shutdown_timeout_ms = 2000;

  bool operator==(const MqttConfig&) const = default;
};

// Checks every key without connecting. Throws InputError naming the key,
// e.g. "mqtt.qos: 3 is not a QoS level (0, 1 or 2)".
void validate(const MqttConfig& config);

// The topic level used for a source name: '/', '+', '#' and control
// characters become '_' (so a path like "/data/a.avi" stays one level and no
// wildcard reaches a publish topic); an empty name becomes "_".
std::string mqtt_source_level(const std::string& source);

// {"type":"track_start","source":...,"frame":N,"id":...,"box":[l,t,w,h],"score":...}
// Box rounded to 2 decimals, score to 4, as in the frame message.
std::string encode_mqtt_track_start(const std::string& source, int frame, const TrackOutput& t);

class MqttPublisher {
 public:
  // Validates (InputError naming the key), then starts connecting in the
  // background and returns at once; an unreachable broker is not an error
  // (connected() stays false and the publisher keeps retrying with backoff).
  // Throws std::runtime_error when libmosquitto cannot create a client.
  // The reconnect backoff runs on `clock` (tests pass a fake one).
  explicit MqttPublisher(const MqttConfig& config, const Clock& clock = steady_clock());
  // Delivers what is queued (up to shutdown_timeout_ms), publishes
  // "offline" (retained) to <prefix>/availability, disconnects cleanly and
  // joins both threads. Sinks must not be used after this.
  ~MqttPublisher();
  MqttPublisher(const MqttPublisher&) = delete;
  MqttPublisher& operator=(const MqttPublisher&) = delete;

  // The sink for one source (created on first use; the same source name
  // returns the same sink). Each sink must be called from one thread at a
  // time, as the pipeline does; different sinks may run concurrently.
  // The reference stays valid for the publisher's lifetime.
  FrameSink& sink(const std::string& source);

  // A daemon-level message (not retained, dropped like tracks when the
  // queue is full) on <topic_prefix>/<instance>/<leaf>, e.g. "reload".
  void publish_daemon(const std::string& leaf, std::string payload);

  // True while a broker session is established (CONNACK accepted).
  bool connected() const;

  const std::string& client_id() const;
  // The instance topic level in use (the configured one or the host name's).
  const std::string& instance() const;
  // Topics, for logs and tests.
  std::string availability_topic() const;
  std::string topic(const std::string& source, const std::string& leaf) const;  // leaf: tracks/events/state

  struct Stats {
    std::uint64_t published = 0;   // messages written to the broker (QoS 0) or acknowledged (QoS 1/2)
    std::uint64_t dropped = 0;     // queue full, lost at a disconnect (QoS 0), or rejected by libmosquitto
    std::uint64_t connects = 0;    // sessions established
    std::uint64_t reconnects = 0;  // sessions established after the first one
    std::uint64_t disconnects = 0; // sessions lost (unexpectedly) or closed
    std::uint64_t queued = 0;      // waiting right now (same measure as max_queued)
    std::string last_error;        // last connection problem, "" if none
  };
  Stats stats() const;

  struct Impl;  // public for the .cc's callbacks; opaque elsewhere

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace cuetrack
