#include "net/mqtt_publisher.h"

#include <mosquitto.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/clock.h"
#include "core/error.h"
#include "net/messages.h"

// Threading (see docs/mqtt.md, "Implementation"):
//
// - The pipeline thread(s) only encode and append to `pending` under `m`,
//   and poke an eventfd; they never call libmosquitto.
// - One network thread owns the mosquitto client: it connects with
//   non-blocking connects, runs the socket with poll() + mosquitto_loop_read/
//   write/misc, reconnects with backoff, hands pending messages to
//   mosquitto_publish, and runs libmosquitto's callbacks. It never holds `m`
//   while inside libmosquitto (callbacks take `m` themselves).
//
// Why not mosquitto_loop_start: its reconnect loop uses blocking connects and
// a reconnect attempt overwrites the "disconnecting" state set by
// mosquitto_disconnect, so a destructor racing an attempt to an unreachable
// broker could wait forever. Owning the loop keeps shutdown bounded.

namespace cuetrack {
namespace {

void lib_init() {
  static std::once_flag once;
  std::call_once(once, [] { mosquitto_lib_init(); });
}

bool utf8_ok(const std::string& s) {
  return s.size() <= 65535 && mosquitto_validate_utf8(s.c_str(), int(s.size())) == MOSQ_ERR_SUCCESS;
}

bool has_space_or_control(const std::string& s) {
  return std::any_of(s.begin(), s.end(), [](char c) {
    unsigned char u = static_cast<unsigned char>(c);
    return u <= 0x20 || u == 0x7F;
  });
}

double rounded(double v, int decimals) {
  if (!std::isfinite(v)) return v;  // nlohmann writes NaN/inf as null
  const double scale = std::pow(10.0, decimals);
  return std::round(v * scale) / scale;
}

std::string host_name() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') std::strcpy(host, "host");
  return host;
}

std::string default_client_id() {
  static std::atomic<int> instances{0};
  std::string id = "cuetrack-" + host_name() + "-" + std::to_string(::getpid());
  const int n = ++instances;
  if (n > 1) id += "-" + std::to_string(n);
  return id;
}

std::string describe(int rc) {
  if (rc == MOSQ_ERR_ERRNO) return std::strerror(errno);
  return mosquitto_strerror(rc);
}

}  // namespace

std::string mqtt_config_problem(const MqttConfig& c, const std::string& key) {
  auto has_control = [](const std::string& s) {
    return std::any_of(s.begin(), s.end(), [](char ch) { return static_cast<unsigned char>(ch) < 0x20; });
  };
  if (key == "host") {
    if (c.host.empty()) return "must not be empty";
    if (has_space_or_control(c.host)) return "\"" + c.host + "\" contains spaces or control characters";
  } else if (key == "topic_prefix") {
    const std::string& p = c.topic_prefix;
    if (p.empty()) return "must not be empty";
    if (p.size() > 1024) return "longer than 1024 bytes";
    if (!utf8_ok(p)) return "is not valid UTF-8";
    if (p.find_first_of("+#") != std::string::npos) return "\"" + p + "\" contains an MQTT wildcard ('+' or '#')";
    if (p.front() == '/' || p.back() == '/') return "\"" + p + "\" must not start or end with '/'";
    if (p.find("//") != std::string::npos) return "\"" + p + "\" contains an empty topic level (\"//\")";
    if (has_control(p)) return "contains control characters";
  } else if (key == "instance") {
    const std::string& i = c.instance;
    if (i.empty()) return "";
    if (i.size() > 256) return "longer than 256 bytes";
    if (!utf8_ok(i)) return "is not valid UTF-8";
    if (i.find_first_of("/+#") != std::string::npos) return "\"" + i + "\" must be one topic level (no '/', '+' or '#')";
    if (has_control(i)) return "contains control characters";
  } else if (key == "client_id") {
    if (c.client_id.size() > 256) return "longer than 256 bytes";
    if (!utf8_ok(c.client_id)) return "is not valid UTF-8";
    if (has_space_or_control(c.client_id)) return "\"" + c.client_id + "\" contains spaces or control characters";
  } else if (key == "username") {
    if (!utf8_ok(c.username)) return "is not valid UTF-8";
  } else if (key == "password") {
    if (c.password.size() > 65535) return "longer than 65535 bytes";
    if (c.username.empty() && !c.password.empty()) return "set without mqtt.username (MQTT does not allow that)";
  }
  return "";
}

void validate(const MqttConfig& c) { validate_options("mqtt", c); }

std::string mqtt_source_level(const std::string& source) {
  if (source.empty()) return "_";
  std::string out = source;
  for (char& ch : out) {
    unsigned char u = static_cast<unsigned char>(ch);
    if (ch == '/' || ch == '+' || ch == '#' || u < 0x20 || u == 0x7F) ch = '_';
  }
  // Invalid UTF-8 would make every publish fail: replace such bytes too.
  if (!utf8_ok(out)) {
    for (char& ch : out)
      if (static_cast<unsigned char>(ch) >= 0x80) ch = '_';
  }
  if (out.size() > 1024) out.resize(1024);
  return out;
}

std::string encode_mqtt_track_start(const std::string& source, int frame, const TrackOutput& t) {
  nlohmann::ordered_json j;
  j["type"] = "track_start";
  j["source"] = source;
  j["frame"] = frame;
  j["id"] = t.id;
  j["box"] = {rounded(t.box.x, 2), rounded(t.box.y, 2), rounded(t.box.w, 2), rounded(t.box.h, 2)};
  j["score"] = rounded(t.score, 4);
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// ---------------------------------------------------------------------------

struct MqttPublisher::Impl {
  struct Msg {
    std::string topic, payload;
    bool retain = false;
    bool state = false;  // a retained per-source state: never dropped
  };
  struct StateEntry {
    std::string value;
    int pending = 0;  // how many of this topic's state messages are still in `pending`
  };

  MqttConfig cfg;
  std::string id;
  std::string instance;     // topic level of this daemon
  std::string base;         // <topic_prefix>/<instance>
  std::string avail_topic;  // <base>/availability
  mosquitto* mosq = nullptr;
  int wake_fd = -1;
  std::atomic<bool> wake_armed{false};
  std::atomic<bool> connected{false};

  // --- shared with the pipeline, under m ---
  mutable std::mutex m;
  std::deque<Msg> pending;
  std::map<std::string, StateEntry> states;
  bool stop = false;
  bool announce = false;    // session just established: publish availability + states first
  std::int64_t sent = 0;    // handed to libmosquitto in this session
  std::int64_t acked = 0;   // of those, written (QoS 0) or acknowledged (QoS 1/2)
  std::int64_t in_hand = 0; // being handed over right now
  Stats st;

  // The reconnect backoff runs on this clock (tests: a fake one); the
  // shutdown bound is real time whatever it is: a destructor must end.
  const Clock* clock = &steady_clock();
  std::condition_variable stop_cv;  // with m: wakes a network thread waiting to reconnect

  // --- network thread only ---
  bool session = false;
  int backoff_s = 1;
  Clock::time_point next_attempt{};  // on `clock`
  bool first_attempt = true;
  bool refused = false;  // the broker answered CONNECT with a refusal

  std::mutex sinks_m;
  std::map<std::string, std::unique_ptr<FrameSink>> sinks;

  std::thread net;

  std::uint64_t inflight_locked() const { return sent > acked ? std::uint64_t(sent - acked) : 0; }
  std::uint64_t queued_locked() const { return pending.size() + inflight_locked() + std::uint64_t(in_hand); }

  void wake() {
    if (!wake_armed.exchange(true)) {
      std::uint64_t one = 1;
      [[maybe_unused]] ssize_t n = ::write(wake_fd, &one, sizeof one);
    }
  }

  // Pipeline side.
  void enqueue(const std::string& topic, std::string payload) {
    {
      std::lock_guard lk(m);
      if (queued_locked() >= std::uint64_t(cfg.max_queued)) {
        ++st.dropped;
        return;
      }
      pending.push_back(Msg{topic, std::move(payload), false, false});
    }
    if (connected.load(std::memory_order_relaxed)) wake();
  }
  void enqueue_state(const std::string& topic, const std::string& value) {
    {
      std::lock_guard lk(m);
      StateEntry& e = states[topic];
      e.value = value;
      ++e.pending;
      pending.push_back(Msg{topic, value, true, true});
    }
    if (connected.load(std::memory_order_relaxed)) wake();
  }

  // --- libmosquitto callbacks (network thread) ---
  static void on_connect(mosquitto*, void* self, int rc) {
    auto* s = static_cast<Impl*>(self);
    std::lock_guard lk(s->m);
    if (rc == 0) {
      s->session = true;
      s->backoff_s = s->cfg.reconnect_min_s;
      s->connected.store(true);
      ++s->st.connects;
      if (s->st.connects > 1) ++s->st.reconnects;
      s->announce = true;
    } else {
      s->refused = true;  // the disconnect that follows keeps this reason
      s->st.last_error = "broker " + s->cfg.host + ":" + std::to_string(s->cfg.port) +
                         " refused the connection: " + mosquitto_connack_string(rc);
    }
  }
  static void on_disconnect(mosquitto*, void* self, int rc) {
    auto* s = static_cast<Impl*>(self);
    std::lock_guard lk(s->m);
    if (s->session) {
      ++s->st.disconnects;
      // libmosquitto discards unsent QoS 0 packets when it reconnects; QoS
      // 1/2 messages it keeps and resends (their late acks are absorbed by
      // the rebase in hand_over).
      if (s->cfg.qos == 0) s->st.dropped += s->inflight_locked();
      s->sent = s->acked = 0;
    }
    if (rc != 0 && !s->refused)
      s->st.last_error = (s->session ? "connection lost: "
                                     : "cannot connect to " + s->cfg.host + ":" + std::to_string(s->cfg.port) + ": ") +
                         describe(rc);
    s->session = false;
    s->connected.store(false);
    s->next_attempt = std::max(s->next_attempt, s->clock->now() + std::chrono::seconds(s->cfg.reconnect_min_s));
  }
  static void on_publish(mosquitto*, void* self, int) {
    auto* s = static_cast<Impl*>(self);
    std::lock_guard lk(s->m);
    ++s->acked;
    ++s->st.published;
  }

  // Network thread, m NOT held: libmosquitto may call on_publish from inside.
  int publish_raw(const Msg& msg) {
    return mosquitto_publish(mosq, nullptr, msg.topic.c_str(), int(msg.payload.size()), msg.payload.data(), cfg.qos,
                             msg.retain);
  }
  // With m held: books the outcome of publish_raw (anything but NO_CONN).
  void account_locked(int rc, const Msg& msg) {
    if (rc == MOSQ_ERR_SUCCESS || rc == MOSQ_ERR_CONN_LOST || rc == MOSQ_ERR_ERRNO) {
      // Queued inside libmosquitto (a write error surfaces in the next loop call).
      ++sent;
      if (acked > sent) acked = sent;  // late acks of messages from a previous session
    } else {
      ++st.dropped;
      st.last_error = "cannot publish to " + msg.topic + ": " + mosquitto_strerror(rc);
    }
  }
  // Network thread, m held by `lk` on entry and exit. Returns false when
  // there is no connection (the message was not taken).
  bool hand_over(std::unique_lock<std::mutex>& lk, const Msg& msg) {
    ++in_hand;
    lk.unlock();
    const int rc = publish_raw(msg);
    lk.lock();
    --in_hand;
    if (rc == MOSQ_ERR_NO_CONN) return false;
    account_locked(rc, msg);
    return true;
  }

  void pump() {
    std::unique_lock lk(m);
    if (!session) return;
    if (announce) {
      announce = false;
      std::vector<Msg> control{Msg{avail_topic, "online", true, false}};
      for (const auto& [topic, e] : states)
        if (e.pending == 0) control.push_back(Msg{topic, e.value, true, false});
      for (const Msg& c : control) {
        if (!hand_over(lk, c)) {
          announce = true;  // connection gone; announce again on the next session
          return;
        }
      }
    }
    while (session && !pending.empty()) {
      Msg msg = std::move(pending.front());
      pending.pop_front();
      if (msg.state) --states[msg.topic].pending;
      ++in_hand;
      lk.unlock();
      const int rc = publish_raw(msg);
      lk.lock();
      --in_hand;
      if (rc == MOSQ_ERR_NO_CONN) {
        if (msg.state) ++states[msg.topic].pending;
        pending.push_front(std::move(msg));
        return;
      }
      account_locked(rc, msg);
    }
  }

  void try_connect() {
    refused = false;
    int rc;
    if (first_attempt) {
      first_attempt = false;
      rc = mosquitto_connect_async(mosq, cfg.host.c_str(), cfg.port, cfg.keepalive_s);
    } else {
      rc = mosquitto_reconnect_async(mosq);
    }
    std::lock_guard lk(m);
    if (rc != MOSQ_ERR_SUCCESS)
      st.last_error = "cannot connect to " + cfg.host + ":" + std::to_string(cfg.port) + ": " + describe(rc);
    next_attempt = clock->now() + std::chrono::seconds(backoff_s);
    backoff_s = std::min(backoff_s * 2, cfg.reconnect_max_s);
  }

  // One poll round over the wake fd and the client socket; runs libmosquitto's
  // read/write/keepalive work. `timeout_ms` bounds the wait.
  void io_round(int timeout_ms) {
    pollfd fds[2];
    fds[0] = {wake_fd, POLLIN, 0};
    int n = 1;
    const int sock = mosquitto_socket(mosq);
    if (sock >= 0) {
      fds[1] = {sock, short(POLLIN | (mosquitto_want_write(mosq) ? POLLOUT : 0)), 0};
      n = 2;
    }
    const int r = ::poll(fds, nfds_t(n), timeout_ms);
    if (r > 0 && (fds[0].revents & POLLIN)) {
      wake_armed.store(false);
      std::uint64_t v;
      [[maybe_unused]] ssize_t got = ::read(wake_fd, &v, sizeof v);
    }
    if (sock >= 0) {
      if (r > 0 && (fds[1].revents & (POLLIN | POLLERR | POLLHUP))) mosquitto_loop_read(mosq, 1);
      if (mosquitto_socket(mosq) >= 0 && r > 0 && (fds[1].revents & POLLOUT)) mosquitto_loop_write(mosq, 1);
      if (mosquitto_socket(mosq) >= 0) mosquitto_loop_misc(mosq);
    }
  }

  void flush_writes() {
    if (mosquitto_socket(mosq) >= 0 && mosquitto_want_write(mosq)) mosquitto_loop_write(mosq, 1);
  }

  void run() {
    for (;;) {
      {
        std::lock_guard lk(m);
        if (stop) break;
      }
      if (mosquitto_socket(mosq) < 0) {
        if (clock->now() >= next_attempt) try_connect();
        if (mosquitto_socket(mosq) < 0) {
          // No connection, so nothing to poll (the pipeline side only pokes
          // the wake fd while connected): wait for the next attempt or a stop.
          std::unique_lock lk(m);
          clock->wait_until(lk, stop_cv, next_attempt, [this] { return stop; });
          continue;
        }
      }
      io_round(1000);
      pump();
      flush_writes();
    }
    shutdown();
  }

  // Bounded: delivers what is queued, says "offline", disconnects cleanly.
  void shutdown() {
    using Steady = std::chrono::steady_clock;
    const auto deadline = Steady::now() + std::chrono::milliseconds(cfg.shutdown_timeout_ms);
    auto left_ms = [&] {
      return int(std::max<long long>(
          0, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Steady::now()).count()));
    };
    if (!session) return;  // no session: destroying the client is all there is
    pump();
    bool taken;
    {
      std::unique_lock lk(m);
      taken = hand_over(lk, Msg{avail_topic, "offline", true, false});
    }
    if (!taken) return;
    flush_writes();
    for (;;) {
      {
        std::lock_guard lk(m);
        if (!session || inflight_locked() == 0 || left_ms() == 0) break;
      }
      io_round(std::min(left_ms(), 50));
      pump();  // a reconnect cannot happen here, but stay consistent
    }
    if (!session) return;
    mosquitto_disconnect(mosq);
    flush_writes();
    while (mosquitto_socket(mosq) >= 0 && left_ms() > 0) io_round(std::min(left_ms(), 50));
  }
};

namespace {

class MqttSink final : public FrameSink {
 public:
  MqttSink(MqttPublisher::Impl& impl, const std::string& source, const std::string& base)
      : impl_(impl), tracks_(base + "/tracks"), events_(base + "/events"), state_(base + "/state") {}

  void consume(const FramePacket& p) override {
    if (!running_) {
      impl_.enqueue_state(state_, "running");
      running_ = true;
    }
    impl_.enqueue(tracks_, encode_frame_message(p));
    for (const TrackOutput& t : p.tracks)
      if (t.state == TrackState::Tracked && started_.insert(t.id).second)
        impl_.enqueue(events_, encode_mqtt_track_start(p.source, p.frame, t));
    for (const TrackEnd& e : p.ended) {
      impl_.enqueue(events_, encode_track_end(p.source, p.frame, e));
      started_.erase(e.id);
    }
  }

  void finish(const std::string& source, int last_frame, int frames, const std::vector<TrackEnd>& ended) override {
    for (const TrackEnd& e : ended) impl_.enqueue(events_, encode_track_end(source, last_frame, e));
    impl_.enqueue(events_, encode_end_of_stream(source, frames));
    impl_.enqueue_state(state_, "ended");
    started_.clear();
    running_ = false;
  }

 private:
  MqttPublisher::Impl& impl_;
  const std::string tracks_, events_, state_;
  std::unordered_set<int> started_;
  bool running_ = false;
};

}  // namespace

MqttPublisher::MqttPublisher(const MqttConfig& config, const Clock& clock) : impl_(std::make_unique<Impl>()) {
  validate(config);
  lib_init();
  Impl& s = *impl_;
  s.cfg = config;
  s.clock = &clock;
  s.id = config.client_id.empty() ? default_client_id() : config.client_id;
  s.instance = config.instance.empty() ? mqtt_source_level(host_name()) : config.instance;
  s.base = config.topic_prefix + "/" + s.instance;
  s.avail_topic = s.base + "/availability";
  s.backoff_s = config.reconnect_min_s;

  s.wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (s.wake_fd < 0) throw std::runtime_error(std::string("mqtt: eventfd: ") + std::strerror(errno));
  s.mosq = mosquitto_new(s.id.c_str(), true, &s);
  if (!s.mosq) {
    ::close(s.wake_fd);
    throw std::runtime_error(std::string("mqtt: cannot create a client: ") + std::strerror(errno));
  }
  auto fail = [&](const char* what, int rc) {
    mosquitto_destroy(s.mosq);
    ::close(s.wake_fd);
    throw std::runtime_error(std::string("mqtt: ") + what + ": " + mosquitto_strerror(rc));
  };
  int rc = mosquitto_int_option(s.mosq, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
  if (rc != MOSQ_ERR_SUCCESS) fail("protocol version", rc);
  const char offline[] = "offline";
  rc = mosquitto_will_set(s.mosq, s.avail_topic.c_str(), int(sizeof offline - 1), offline, config.qos, true);
  if (rc != MOSQ_ERR_SUCCESS) fail("last will", rc);
  if (!config.username.empty()) {
    rc = mosquitto_username_pw_set(s.mosq, config.username.c_str(),
                                   config.password.empty() ? nullptr : config.password.c_str());
    if (rc != MOSQ_ERR_SUCCESS) fail("credentials", rc);
  }
  mosquitto_connect_callback_set(s.mosq, &Impl::on_connect);
  mosquitto_disconnect_callback_set(s.mosq, &Impl::on_disconnect);
  mosquitto_publish_callback_set(s.mosq, &Impl::on_publish);
  s.next_attempt = clock.now();
  s.net = std::thread([&s] { s.run(); });
}

MqttPublisher::~MqttPublisher() {
  Impl& s = *impl_;
  {
    std::lock_guard lk(s.m);
    s.stop = true;
    s.stop_cv.notify_all();
  }
  std::uint64_t one = 1;
  [[maybe_unused]] ssize_t n = ::write(s.wake_fd, &one, sizeof one);
  if (s.net.joinable()) s.net.join();
  mosquitto_destroy(s.mosq);
  ::close(s.wake_fd);
}

FrameSink& MqttPublisher::sink(const std::string& source) {
  std::lock_guard lk(impl_->sinks_m);
  auto& slot = impl_->sinks[source];
  if (!slot) slot = std::make_unique<MqttSink>(*impl_, source, impl_->base + "/" + mqtt_source_level(source));
  return *slot;
}

void MqttPublisher::publish_daemon(const std::string& leaf, std::string payload) {
  impl_->enqueue(impl_->base + "/" + leaf, std::move(payload));
}

bool MqttPublisher::connected() const { return impl_->connected.load(); }

const std::string& MqttPublisher::client_id() const { return impl_->id; }

const std::string& MqttPublisher::instance() const { return impl_->instance; }

std::string MqttPublisher::availability_topic() const { return impl_->avail_topic; }

std::string MqttPublisher::topic(const std::string& source, const std::string& leaf) const {
  return impl_->base + "/" + mqtt_source_level(source) + "/" + leaf;
}

MqttPublisher::Stats MqttPublisher::stats() const {
  std::lock_guard lk(impl_->m);
  Stats out = impl_->st;
  out.queued = impl_->queued_locked();
  return out;
}

}  // namespace cuetrack
