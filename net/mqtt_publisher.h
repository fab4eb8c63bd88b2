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
#include "core/options.h"
#include "pipeline/frame.h"
#include "pipeline/output/sink.h"

namespace cuetrack {

struct MqttConfig;
// What is wrong with one of mqtt's text keys (host, topic_prefix, instance, client_id, username,
// password), "" when nothing: the schema's check.
std::string mqtt_config_problem(const MqttConfig& c, const std::string& key);

struct MqttConfig {
  bool enabled = false;  // whether the daemon creates a publisher at all
  std::string host = "127.0.0.1";
  int port = 1883;
  // Topics are <topic_prefix>/<instance>/availability and
  // <topic_prefix>/<instance>/<source>/..., so daemons on several hosts can
  // share one broker and one prefix (docs/mqtt.md, "Many hosts, one broker").
  std::string topic_prefix = "cuetrack";
  // This daemon's topic level: "" = the host name (made a safe level as
  // source names are, mqtt_source_level).
  std::string instance;
  std::string client_id = "";  // empty: cuetrack-<hostname>-<pid> (+ -N for further publishers in a process)
  int qos = 0;
  int keepalive_s = 30;
  std::string username, password;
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

  template <class V>
  void visit(V& v) {
    v.field("enabled", enabled, "publish to a broker at all");
    v.field("host", host, "broker address or name");
    v.check("host", mqtt_config_problem(*this, "host"));
    v.field("port", port, closed(1, 65535), "broker port");
    v.field("topic_prefix", topic_prefix,
            "topics are `<prefix>/<instance>/<source>/{tracks,events,state}`, `<prefix>/<instance>/availability` "
            "and `<prefix>/<instance>/reload`; no `+`/`#`, no leading or trailing `/`, no empty level");
    v.check("topic_prefix", mqtt_config_problem(*this, "topic_prefix"));
    v.field("instance", instance,
            "this daemon's topic level, so that daemons on several hosts can share one broker and one prefix "
            "(docs/mqtt.md); empty: the host name, made one safe level as source names are; set: one level, no `/`, "
            "`+`, `#` or control characters");
    v.check("instance", mqtt_config_problem(*this, "instance"));
    v.field("client_id", client_id,
            "empty: `cuetrack-<hostname>-<pid>` (two daemons must not share one: the broker would disconnect the "
            "older)");
    v.check("client_id", mqtt_config_problem(*this, "client_id"));
    v.field("qos", qos, closed(0, 2), "QoS of every message (and of the last will)");
    v.field("keepalive_s", keepalive_s, closed(5, 65535),
            "MQTT keepalive in seconds; a silently dead connection is noticed within one to two of these");
    v.field("username", username, "empty: anonymous");
    v.check("username", mqtt_config_problem(*this, "username"));
    v.field("password", password, "only with `username`");
    v.check("password", mqtt_config_problem(*this, "password"));
    v.field("max_queued", max_queued, closed(1, 10000000),
            "messages waiting for the network while the broker is slow or down; beyond, `tracks`/`events` are "
            "dropped and counted");
    v.field("reconnect_min_s", reconnect_min_s, closed(1, 3600), "first reconnect wait, seconds");
    v.field("reconnect_max_s", reconnect_max_s, closed(1, 3600), "longest reconnect wait, seconds, >= `reconnect_min_s`");
    v.check("reconnect_max_s", reconnect_max_s >= reconnect_min_s
                                   ? ""
                                   : "must be >= mqtt.reconnect_min_s (" + std::to_string(reconnect_min_s) +
                                         "), got " + std::to_string(reconnect_max_s));
    v.field("shutdown_timeout_ms", shutdown_timeout_ms, closed(0, 60000),
            "bound on delivering the queue and \"offline\" at shutdown");
  }
  bool operator==(const MqttConfig&) const = default;
};

// Checks every key without connecting. Throws InputError naming the key,
// e.g. "mqtt.qos: must be in [0, 2], got 3".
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
