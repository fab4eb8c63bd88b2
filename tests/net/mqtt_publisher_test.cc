// MQTT output against a real mosquitto broker that each test starts itself
// on a free loopback port (skipped when /usr/sbin/mosquitto is absent), plus
// a fake broker that accepts a session and then never reads (slow broker).
// Every wait is bounded.
#include <arpa/inet.h>
#include <fcntl.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "net/messages.h"
#include "net/mqtt_publisher.h"
#include "tests/support/fake_clock.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

using namespace std::chrono_literals;
using cuetrack::testing::message_of;
using Clock = std::chrono::steady_clock;

constexpr const char* kMosquitto = "/usr/sbin/mosquitto";
constexpr const char* kPasswd = "/usr/bin/mosquitto_passwd";

bool have_mosquitto() { return ::access(kMosquitto, X_OK) == 0; }

#define REQUIRE_MOSQUITTO()                                                                      \
  do {                                                                                           \
    if (!have_mosquitto())                                                                       \
      GTEST_SKIP() << kMosquitto << " not found: install the Debian package 'mosquitto' to run " \
                   << "the MQTT broker tests";                                                   \
  } while (0)

void lib_init_once() {
  static std::once_flag once;
  std::call_once(once, [] { mosquitto_lib_init(); });
}

int free_port() {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

bool port_accepts(int port) {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

// A mosquitto broker on 127.0.0.1:<port>, config and log in a temp dir.
class Broker {
 public:
  explicit Broker(int port) : port_(port) {
    char tmpl[] = "/tmp/cuetrack-mqtt-XXXXXX";
    if (::mkdtemp(tmpl)) dir_ = tmpl;
  }
  // Requires a password (before start()). mosquitto drops root privileges
  // to its own user, so the file must be readable by others.
  bool add_user(const std::string& user, const std::string& password) {
    const std::string file = dir_ + "/passwd";
    const std::string cmd = std::string(kPasswd) + " -b " + (password_file_.empty() ? "-c " : "") + "'" + file +
                            "' '" + user + "' '" + password + "' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) return false;
    ::chmod(dir_.c_str(), 0755);
    ::chmod(file.c_str(), 0644);
    password_file_ = file;
    return true;
  }
  ~Broker() {
    stop();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  Broker(const Broker&) = delete;
  Broker& operator=(const Broker&) = delete;

  int port() const { return port_; }

  // Starts the broker and waits (<= 5 s) until it accepts connections.
  ::testing::AssertionResult start() {
    if (dir_.empty()) return ::testing::AssertionFailure() << "mkdtemp failed";
    const std::string conf = dir_ + "/mosquitto.conf";
    const std::string log = dir_ + "/mosquitto.log";
    {
      std::ofstream out(conf);
      out << "listener " << port_ << " 127.0.0.1\n"
          << "persistence false\n"
          << "log_dest stderr\n";
      if (password_file_.empty())
        out << "allow_anonymous true\n";
      else
        out << "allow_anonymous false\npassword_file " << password_file_ << "\n";
    }
    pid_ = ::fork();
    if (pid_ == 0) {
      int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      ::execl(kMosquitto, "mosquitto", "-c", conf.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    if (pid_ < 0) return ::testing::AssertionFailure() << "fork failed";
    const auto deadline = Clock::now() + 5s;
    while (Clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return ::testing::AssertionFailure() << "mosquitto exited at start: " << log_text();
      }
      if (port_accepts(port_)) return ::testing::AssertionSuccess();
      std::this_thread::sleep_for(10ms);
    }
    return ::testing::AssertionFailure() << "mosquitto did not listen on port " << port_ << " within 5 s: "
                                         << log_text();
  }

  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    const auto deadline = Clock::now() + 3s;
    int status = 0;
    while (Clock::now() < deadline) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(5ms);
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  std::string log_text() const {
    std::ifstream in(dir_ + "/mosquitto.log");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  int port_;
  std::string dir_;
  std::string password_file_;
  pid_t pid_ = -1;
};

struct Received {
  std::string topic, payload;
  bool retain = false;
};

// A libmosquitto subscriber with its own network thread; records everything.
class Subscriber {
 public:
  Subscriber(int port, const std::string& filter) {
    lib_init_once();
    mosq_ = mosquitto_new(nullptr, true, this);
    mosquitto_message_callback_set(mosq_, [](mosquitto*, void* self, const mosquitto_message* m) {
      auto* s = static_cast<Subscriber*>(self);
      std::lock_guard lk(s->m_);
      s->msgs_.push_back(Received{m->topic, std::string(static_cast<const char*>(m->payload), size_t(m->payloadlen)),
                                  m->retain});
    });
    mosquitto_subscribe_callback_set(mosq_, [](mosquitto*, void* self, int, int, const int*) {
      auto* s = static_cast<Subscriber*>(self);
      s->subscribed_.store(true);
    });
    if (mosquitto_connect(mosq_, "127.0.0.1", port, 10) != MOSQ_ERR_SUCCESS) return;
    if (mosquitto_loop_start(mosq_) != MOSQ_ERR_SUCCESS) return;
    started_ = true;
    if (mosquitto_subscribe(mosq_, nullptr, filter.c_str(), 1) != MOSQ_ERR_SUCCESS) return;
    ok_ = wait_until([&] { return subscribed_.load(); }, 5s);
  }
  ~Subscriber() {
    mosquitto_disconnect(mosq_);
    if (started_) mosquitto_loop_stop(mosq_, false);
    mosquitto_destroy(mosq_);
  }
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  bool ok() const { return ok_; }

  std::vector<Received> on(const std::string& topic) const {
    std::lock_guard lk(m_);
    std::vector<Received> out;
    for (const Received& r : msgs_)
      if (r.topic == topic) out.push_back(r);
    return out;
  }
  // Waits (bounded) until `topic` has received at least n messages.
  std::vector<Received> wait(const std::string& topic, std::size_t n, std::chrono::milliseconds timeout = 5s) const {
    wait_until([&] { return on(topic).size() >= n; }, timeout);
    return on(topic);
  }
  // Waits until the last message on `topic` has this payload.
  bool wait_last(const std::string& topic, const std::string& payload, std::chrono::milliseconds timeout = 5s) const {
    return wait_until(
        [&] {
          auto v = on(topic);
          return !v.empty() && v.back().payload == payload;
        },
        timeout);
  }

 private:
  mosquitto* mosq_ = nullptr;
  bool started_ = false, ok_ = false;
  std::atomic<bool> subscribed_{false};
  mutable std::mutex m_;
  std::vector<Received> msgs_;
};

// The one message `topic` has got (waiting for it) carries `payload`, and
// the retain flag when `check_retained` (use under ASSERT_NO_FATAL_FAILURE).
void expect_one(const Subscriber& sub, const std::string& topic, const std::string& payload, bool check_retained) {
  const auto got = sub.wait(topic, 1);
  ASSERT_EQ(got.size(), 1u) << topic;
  EXPECT_EQ(got[0].payload, payload) << topic;
  if (check_retained) {
    EXPECT_TRUE(got[0].retain) << topic;
  }
}

// A new subscriber to `topic` gets `payload`, retained.
void expect_retained(int port, const std::string& topic, const std::string& payload) {
  Subscriber after(port, topic);
  ASSERT_TRUE(after.ok()) << topic;
  expect_one(after, topic, payload, true);
}

MqttConfig config_for(int port, const std::string& prefix) {
  MqttConfig c;
  c.enabled = true;
  c.port = port;
  c.topic_prefix = prefix;
  c.instance = "node";
  c.reconnect_min_s = 1;
  c.reconnect_max_s = 1;
  c.shutdown_timeout_ms = 1000;
  return c;
}

FramePacket packet(const std::string& source, int frame, std::vector<TrackOutput> tracks = {},
                   std::vector<TrackEnd> ended = {}) {
  FramePacket p;
  p.source = source;
  p.frame = frame;
  p.capture_unix_ns = 1765680000'000000000LL + std::int64_t(frame) * 40'000'000LL;
  p.tracks = std::move(tracks);
  p.ended = std::move(ended);
  p.stage_ms[0] = 0.5;
  return p;
}

TrackOutput track(int id, double x, TrackState state = TrackState::Tracked) {
  TrackOutput t;
  t.id = id;
  t.box = Box{x, 20.123, 30, 60};
  t.score = 0.87654;
  t.state = state;
  return t;
}

nlohmann::json parse(const std::string& s) { return nlohmann::json::parse(s); }

// Frame numbers of received frame messages; {0} when there are none.
std::vector<int> frame_numbers(const std::vector<Received>& msgs) {
  std::vector<int> out;
  for (const Received& r : msgs) out.push_back(parse(r.payload)["frame"].get<int>());
  if (out.empty()) out.push_back(0);
  return out;
}

// --- configuration and encoding (no broker) -----------------------------

void expect_key_error(const MqttConfig& c, const std::string& key) {
  const std::string m = message_of([&] { validate(c); });
  EXPECT_EQ(m.rfind(key + ":", 0), 0u) << m;
}

TEST(MqttConfig, DefaultsAreValid) {
  EXPECT_NO_THROW(validate(MqttConfig{}));
}

TEST(MqttConfig, BadValuesNameTheirKey) {
  auto with = [](auto f) {
    MqttConfig c;
    f(c);
    return c;
  };
  expect_key_error(with([](MqttConfig& c) { c.host = ""; }), "mqtt.host");
  expect_key_error(with([](MqttConfig& c) { c.host = "bro ker"; }), "mqtt.host");
  expect_key_error(with([](MqttConfig& c) { c.port = 0; }), "mqtt.port");
  expect_key_error(with([](MqttConfig& c) { c.port = 70000; }), "mqtt.port");
  expect_key_error(with([](MqttConfig& c) { c.topic_prefix = ""; }), "mqtt.topic_prefix");
  expect_key_error(with([](MqttConfig& c) { c.topic_prefix = "a/+/b"; }), "mqtt.topic_prefix");
  expect_key_error(with([](MqttConfig& c) { c.topic_prefix = "a/#"; }), "mqtt.topic_prefix");
  expect_key_error(with([](MqttConfig& c) { c.topic_prefix = "/cuetrack"; }), "mqtt.topic_prefix");
  expect_key_error(with([](MqttConfig& c) { c.topic_prefix = "cuetrack/"; }), "mqtt.topic_prefix");
  expect_key_error(with([](MqttConfig& c) { c.topic_prefix = "a//b"; }), "mqtt.topic_prefix");
  expect_key_error(with([](MqttConfig& c) { c.topic_prefix = "bad\xff"; }), "mqtt.topic_prefix");
  expect_key_error(with([](MqttConfig& c) { c.instance = "a/b"; }), "mqtt.instance");
  expect_key_error(with([](MqttConfig& c) { c.instance = "host+"; }), "mqtt.instance");
  expect_key_error(with([](MqttConfig& c) { c.instance = "#"; }), "mqtt.instance");
  expect_key_error(with([](MqttConfig& c) { c.instance = "tab\there"; }), "mqtt.instance");
  expect_key_error(with([](MqttConfig& c) { c.instance = "bad\xff"; }), "mqtt.instance");
  expect_key_error(with([](MqttConfig& c) { c.client_id = "has space"; }), "mqtt.client_id");
  expect_key_error(with([](MqttConfig& c) { c.client_id = std::string(300, 'x'); }), "mqtt.client_id");
  expect_key_error(with([](MqttConfig& c) { c.qos = 3; }), "mqtt.qos");
  expect_key_error(with([](MqttConfig& c) { c.qos = -1; }), "mqtt.qos");
  expect_key_error(with([](MqttConfig& c) { c.keepalive_s = 2; }), "mqtt.keepalive_s");
  expect_key_error(with([](MqttConfig& c) { c.keepalive_s = 70000; }), "mqtt.keepalive_s");
  expect_key_error(with([](MqttConfig& c) { c.password = "secret"; }), "mqtt.password");
  expect_key_error(with([](MqttConfig& c) { c.username = "bad\xc0"; }), "mqtt.username");
  expect_key_error(with([](MqttConfig& c) { c.max_queued = 0; }), "mqtt.max_queued");
  expect_key_error(with([](MqttConfig& c) { c.reconnect_min_s = 0; }), "mqtt.reconnect_min_s");
  expect_key_error(with([](MqttConfig& c) { c.reconnect_max_s = 0; }), "mqtt.reconnect_max_s");
  expect_key_error(with([](MqttConfig& c) { c.shutdown_timeout_ms = -1; }), "mqtt.shutdown_timeout_ms");
}

TEST(MqttConfig, PublisherRejectsBadConfigBeforeConnecting) {
  MqttConfig c;
  c.qos = 7;
  const std::string m = message_of([&] { MqttPublisher pub(c); });
  EXPECT_NE(m.find("mqtt.qos"), std::string::npos) << m;
}

TEST(MqttTopics, SourceNamesBecomeOneSafeLevel) {
  EXPECT_EQ(mqtt_source_level("vtest"), "vtest");
  EXPECT_EQ(mqtt_source_level("/data/a.avi"), "_data_a.avi");
  EXPECT_EQ(mqtt_source_level("cam+1#"), "cam_1_");
  EXPECT_EQ(mqtt_source_level(""), "_");
  EXPECT_EQ(mqtt_source_level("a\nb"), "a_b");
  EXPECT_EQ(mqtt_source_level("caf\xc3\xa9"), "caf\xc3\xa9");  // valid UTF-8 kept
  EXPECT_EQ(mqtt_source_level("bad\xff"), "bad_");
}

// Daemons on several hosts share one broker: each has its own topic level,
// the host name unless mqtt.instance says otherwise, so neither overwrites
// the other's availability, last will or per-source topics.
TEST(MqttTopics, InstanceLevelDefaultsToTheHostName) {
  char host[256] = {};
  ASSERT_EQ(::gethostname(host, sizeof host - 1), 0);
  MqttConfig c;
  c.port = free_port();  // nobody listens: the publisher keeps retrying in the background
  c.reconnect_min_s = c.reconnect_max_s = 1;
  c.shutdown_timeout_ms = 10;
  {
    MqttPublisher pub(c);
    EXPECT_EQ(pub.instance(), mqtt_source_level(host));
    EXPECT_EQ(pub.availability_topic(), "cuetrack/" + mqtt_source_level(host) + "/availability");
    EXPECT_EQ(pub.topic("cam", "tracks"), "cuetrack/" + mqtt_source_level(host) + "/cam/tracks");
  }
  c.instance = "rack-2.cam-host";
  MqttPublisher pub(c);
  EXPECT_EQ(pub.instance(), "rack-2.cam-host");
  EXPECT_EQ(pub.availability_topic(), "cuetrack/rack-2.cam-host/availability");
  EXPECT_EQ(pub.topic("cam/1", "state"), "cuetrack/rack-2.cam-host/cam_1/state");
}

TEST(MqttTopics, TrackStartPayload) {
  TrackOutput t = track(7, 10.456);
  auto j = parse(encode_mqtt_track_start("cam\"1", 12, t));
  EXPECT_EQ(j["type"], "track_start");
  EXPECT_EQ(j["source"], "cam\"1");
  EXPECT_EQ(j["frame"], 12);
  EXPECT_EQ(j["id"], 7);
  ASSERT_EQ(j["box"].size(), 4u);
  EXPECT_DOUBLE_EQ(j["box"][0].get<double>(), 10.46);
  EXPECT_DOUBLE_EQ(j["box"][1].get<double>(), 20.12);
  EXPECT_DOUBLE_EQ(j["score"].get<double>(), 0.8765);
  // The type comes first, as in the stream's messages.
  EXPECT_EQ(encode_mqtt_track_start("s", 1, t).rfind("{\"type\":\"track_start\"", 0), 0u);
  t.score = std::nan("");
  EXPECT_TRUE(parse(encode_mqtt_track_start("s", 1, t))["score"].is_null());
  EXPECT_NO_THROW(parse(encode_mqtt_track_start("bad\xff", 1, t)));  // invalid UTF-8 replaced
}

// --- against a real broker -------------------------------------------------

TEST(MqttPublisher, PublishesTracksEventsAndRetainedState) {
  REQUIRE_MOSQUITTO();
  Broker broker(free_port());
  ASSERT_TRUE(broker.start());
  Subscriber sub(broker.port(), "ct/#");
  ASSERT_TRUE(sub.ok());

  const std::string src = "cam/1";
  auto pub = std::make_unique<MqttPublisher>(config_for(broker.port(), "ct"));
  EXPECT_EQ(pub->topic(src, "tracks"), "ct/node/cam_1/tracks");
  EXPECT_EQ(pub->availability_topic(), "ct/node/availability");
  ASSERT_TRUE(wait_until([&] { return pub->connected(); }, 5s)) << pub->stats().last_error;
  EXPECT_EQ(pub->client_id().rfind("cuetrack-", 0), 0u);

  FrameSink& sink = pub->sink(src);
  EXPECT_EQ(&sink, &pub->sink(src));
  // Track 1 tracked from frame 1; track 2 tentative for two frames, tracked
  // from 3, ends at 11; track 1 is still alive at the end of the stream.
  for (int f = 1; f <= 20; ++f) {
    std::vector<TrackOutput> tracks{track(1, f)};
    if (f <= 10) tracks.push_back(track(2, 100 + f, f <= 2 ? TrackState::Tentative : TrackState::Tracked));
    std::vector<TrackEnd> ended;
    if (f == 11) ended.push_back(TrackEnd{2, 3, 10, 8});
    sink.consume(packet(src, f, tracks, ended));
  }
  sink.finish(src, 20, 20, {TrackEnd{1, 1, 20, 20}});

  auto frames = sub.wait("ct/node/cam_1/tracks", 20);
  ASSERT_EQ(frames.size(), 20u);
  for (int i = 0; i < 20; ++i) {
    EXPECT_FALSE(frames[i].retain);
    EXPECT_EQ(validate_message(insert_seq(frames[i].payload, 0)), std::nullopt) << frames[i].payload;
    auto j = parse(frames[i].payload);
    EXPECT_EQ(j["type"], "frame");
    EXPECT_EQ(j["source"], src);
    EXPECT_EQ(j["frame"], i + 1);  // in order
    EXPECT_EQ(j["tracks"].size(), i < 10 ? 2u : 1u);
  }

  auto events = sub.wait("ct/node/cam_1/events", 5);
  ASSERT_EQ(events.size(), 5u);
  std::vector<std::string> seen;
  for (const Received& r : events) {
    auto j = parse(r.payload);
    std::ostringstream s;
    s << j["type"].get<std::string>() << ":" << (j.contains("frame") ? j["frame"] : j["frames"]).get<int>();
    if (j.contains("id")) s << ":" << j["id"].get<int>();
    seen.push_back(s.str());
  }
  EXPECT_EQ(seen, (std::vector<std::string>{"track_start:1:1", "track_start:3:2", "track_end:11:2",
                                            "track_end:20:1", "end:20"}));
  auto start2 = parse(events[1].payload);
  EXPECT_DOUBLE_EQ(start2["box"][0].get<double>(), 103.0);
  auto end2 = parse(events[2].payload);
  EXPECT_EQ(end2["first_frame"], 3);
  EXPECT_EQ(end2["length"], 8);

  ASSERT_TRUE(sub.wait_last("ct/node/cam_1/state", "ended"));
  auto states = sub.on("ct/node/cam_1/state");
  ASSERT_EQ(states.size(), 2u);
  EXPECT_EQ(states[0].payload, "running");

  const auto st = pub->stats();
  EXPECT_EQ(st.published, 28u);  // online + running + 20 frames + 5 events + ended
  EXPECT_EQ(st.dropped, 0u);
  EXPECT_EQ(st.connects, 1u);
  EXPECT_EQ(st.reconnects, 0u);
  EXPECT_EQ(st.queued, 0u);

  {  // A late subscriber sees the retained availability and state.
    Subscriber late(broker.port(), "ct/#");
    ASSERT_TRUE(late.ok());
    ASSERT_NO_FATAL_FAILURE(expect_one(late, "ct/node/availability", "online", true));
    ASSERT_NO_FATAL_FAILURE(expect_one(late, "ct/node/cam_1/state", "ended", true));
    EXPECT_TRUE(late.on("ct/node/cam_1/tracks").empty());  // frames are not retained
  }

  pub.reset();  // clean shutdown: "offline", retained
  EXPECT_TRUE(sub.wait_last("ct/node/availability", "offline"));
  expect_retained(broker.port(), "ct/node/availability", "offline");
}

TEST(MqttPublisher, QoS1DeliversEverythingInOrder) {
  REQUIRE_MOSQUITTO();
  Broker broker(free_port());
  ASSERT_TRUE(broker.start());
  Subscriber sub(broker.port(), "q1/#");
  ASSERT_TRUE(sub.ok());
  MqttConfig c = config_for(broker.port(), "q1");
  c.qos = 1;
  c.max_queued = 5000;
  MqttPublisher pub(c);
  ASSERT_TRUE(wait_until([&] { return pub.connected(); }, 5s));
  FrameSink& sink = pub.sink("s");
  for (int f = 1; f <= 500; ++f) sink.consume(packet("s", f, {track(1, f)}));
  auto frames = sub.wait("q1/node/s/tracks", 500);
  ASSERT_EQ(frames.size(), 500u);
  for (int i = 0; i < 500; ++i) EXPECT_EQ(parse(frames[i].payload)["frame"], i + 1);
  EXPECT_TRUE(wait_until([&] { return pub.stats().queued == 0; }, 5s));
  EXPECT_EQ(pub.stats().published, 1u + 1u + 500u + 1u);  // online, running, frames, one track_start
  EXPECT_EQ(pub.stats().dropped, 0u);
}

TEST(MqttPublisher, SourcesFromSeveralThreadsKeepTheirOwnOrder) {
  REQUIRE_MOSQUITTO();
  Broker broker(free_port());
  ASSERT_TRUE(broker.start());
  Subscriber sub(broker.port(), "multi/node/+/tracks");
  ASSERT_TRUE(sub.ok());
  MqttConfig c = config_for(broker.port(), "multi");
  c.max_queued = 10000;
  MqttPublisher pub(c);
  ASSERT_TRUE(wait_until([&] { return pub.connected(); }, 5s));
  std::vector<std::thread> threads;
  for (const char* name : {"a", "b", "c"})
    threads.emplace_back([&pub, name] {
      FrameSink& sink = pub.sink(name);
      for (int f = 1; f <= 300; ++f) sink.consume(packet(name, f, {track(1, f)}));
    });
  for (auto& t : threads) t.join();
  for (const char* name : {"a", "b", "c"}) {
    const std::string topic = std::string("multi/node/") + name + "/tracks";
    auto frames = sub.wait(topic, 300);
    ASSERT_EQ(frames.size(), 300u) << topic;
    auto got = frame_numbers(frames);
    std::vector<int> want(300);
    for (int i = 0; i < 300; ++i) want[i] = i + 1;
    EXPECT_EQ(got, want) << topic;
  }
  EXPECT_EQ(pub.stats().dropped, 0u);
}

TEST(MqttPublisher, LastWillWhenThePublisherDiesUncleanly) {
  REQUIRE_MOSQUITTO();
  Broker broker(free_port());
  ASSERT_TRUE(broker.start());
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(ready[0]);
    char c = 'e';
    try {
      MqttPublisher pub(config_for(broker.port(), "will"));
      const auto deadline = Clock::now() + 5s;
      while (!pub.connected() && Clock::now() < deadline) std::this_thread::sleep_for(5ms);
      pub.sink("s").consume(packet("s", 1));
      const auto d2 = Clock::now() + 5s;  // wait until "online" and the frame are out
      while (pub.stats().queued > 0 && Clock::now() < d2) std::this_thread::sleep_for(5ms);
      c = pub.connected() ? 'y' : 'n';
      [[maybe_unused]] ssize_t n = ::write(ready[1], &c, 1);
      for (;;) ::pause();  // killed by the parent, never destructed
    } catch (...) {
      [[maybe_unused]] ssize_t n = ::write(ready[1], &c, 1);
    }
    ::_exit(1);
  }
  ::close(ready[1]);
  pollfd pfd{ready[0], POLLIN, 0};
  char c = 0;
  const bool got = ::poll(&pfd, 1, 10000) == 1 && ::read(ready[0], &c, 1) == 1;
  ::close(ready[0]);
  if (!got || c != 'y') {
    ::kill(child, SIGKILL);
    ::waitpid(child, nullptr, 0);
    FAIL() << "child publisher did not connect (" << c << ")";
  }
  Subscriber sub(broker.port(), "will/#");
  ASSERT_TRUE(sub.ok());
  ASSERT_NO_FATAL_FAILURE(expect_one(sub, "will/node/availability", "online", true));

  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  ASSERT_TRUE(sub.wait_last("will/node/availability", "offline")) << "no last will after SIGKILL";
  expect_retained(broker.port(), "will/node/availability", "offline");
}

TEST(MqttPublisher, BrokerDownAtStartNeverBlocksAndConnectsLater) {
  REQUIRE_MOSQUITTO();
  Broker broker(free_port());  // not started yet: connection refused
  MqttConfig c = config_for(broker.port(), "late");
  c.max_queued = 100;
  c.reconnect_min_s = 1;
  c.reconnect_max_s = 4;
  testing_util::FakeClock clock;  // the reconnect backoff's: its waits are exact, and pass when advanced
  const auto t0 = Clock::now();
  MqttPublisher pub(c, clock);
  FrameSink& sink = pub.sink("s");
  for (int f = 1; f <= 3000; ++f) sink.consume(packet("s", f));
  const double ms = ms_since(t0);
  EXPECT_LT(ms, 1000.0) << "constructor + 3000 frames took " << ms << " ms without a broker";
  EXPECT_FALSE(pub.connected());
  auto st = pub.stats();
  EXPECT_EQ(st.queued, 100u);            // "running" + frames 1..99
  EXPECT_EQ(st.dropped, 3000u - 99u);    // frames 100..3000
  EXPECT_EQ(st.published, 0u);
  EXPECT_EQ(st.connects, 0u);

  // Refused attempts back off 1, 2, 4, 4 s (the clock's, however long the
  // refusal takes); no attempt comes before its time.
  for (const auto wait : {1s, 2s, 4s, 4s}) {
    const auto wake = clock.next_wakeup();
    ASSERT_TRUE(wake) << "the publisher never waited to reconnect: " << pub.stats().last_error;
    EXPECT_EQ(*wake - clock.now(), wait);
    EXPECT_FALSE(pub.stats().last_error.empty());
    clock.advance_to(*wake);
  }
  const auto wake = clock.next_wakeup();
  ASSERT_TRUE(wake);
  EXPECT_EQ(*wake - clock.now(), 4s);
  EXPECT_FALSE(pub.connected());
  ASSERT_TRUE(broker.start());
  clock.advance_to(*wake);  // the next attempt finds the broker
  ASSERT_TRUE(wait_until([&] { return pub.connected(); }, 10s)) << pub.stats().last_error;
  // What was queued goes out: online + running + 99 frames.
  ASSERT_TRUE(wait_until([&] { return pub.stats().published == 101u; }, 5s)) << pub.stats().published;
  st = pub.stats();
  EXPECT_EQ(st.queued, 0u);
  EXPECT_EQ(st.connects, 1u);
  EXPECT_EQ(st.reconnects, 0u);

  Subscriber sub(broker.port(), "late/#");
  ASSERT_TRUE(sub.ok());
  ASSERT_NO_FATAL_FAILURE(expect_one(sub, "late/node/s/state", "running", false));
  for (int f = 3001; f <= 3005; ++f) sink.consume(packet("s", f));
  // The broker may still be routing the tail of the backlog when the
  // subscription starts: check order, and that the new frames all arrive.
  ASSERT_TRUE(wait_until([&] { return frame_numbers(sub.on("late/node/s/tracks")).back() == 3005; }, 5s));
  auto got = frame_numbers(sub.on("late/node/s/tracks"));
  EXPECT_TRUE(std::is_sorted(got.begin(), got.end()));
  EXPECT_EQ(std::vector<int>(got.end() - 5, got.end()), (std::vector<int>{3001, 3002, 3003, 3004, 3005}));
  EXPECT_LE(got.size(), 5u + 99u);
}

TEST(MqttPublisher, ReconnectsAfterBrokerRestartAndReannounces) {
  REQUIRE_MOSQUITTO();
  Broker broker(free_port());
  ASSERT_TRUE(broker.start());
  testing_util::FakeClock clock;  // the reconnect backoff's: the test advances it past the wait
  MqttPublisher pub(config_for(broker.port(), "re"), clock);
  ASSERT_TRUE(wait_until([&] { return pub.connected(); }, 5s));
  FrameSink& sink = pub.sink("s");
  sink.consume(packet("s", 1));
  ASSERT_TRUE(wait_until([&] { return pub.stats().queued == 0; }, 5s));

  broker.stop();  // no persistence: the retained messages are gone with it
  ASSERT_TRUE(wait_until([&] { return !pub.connected(); }, 5s));
  const auto t0 = Clock::now();
  for (int f = 2; f <= 50; ++f) sink.consume(packet("s", f));
  EXPECT_LT(ms_since(t0), 500.0);

  // The publisher waits reconnect_min_s (1 s) on its clock before it tries again, and not before.
  const auto wake = clock.next_wakeup();
  ASSERT_TRUE(wake) << "the publisher never waited to reconnect: " << pub.stats().last_error;
  EXPECT_EQ(*wake - clock.now(), 1s);
  ASSERT_TRUE(broker.start());
  EXPECT_FALSE(pub.connected());
  clock.advance_to(*wake);
  ASSERT_TRUE(wait_until([&] { return pub.connected(); }, 10s)) << pub.stats().last_error;
  ASSERT_TRUE(wait_until([&] { return pub.stats().queued == 0; }, 5s));
  const auto st = pub.stats();
  EXPECT_EQ(st.connects, 2u);
  EXPECT_EQ(st.reconnects, 1u);
  EXPECT_EQ(st.disconnects, 1u);
  EXPECT_FALSE(st.last_error.empty());

  // The new broker knows the availability and the state again (retained).
  Subscriber sub(broker.port(), "re/#");
  ASSERT_TRUE(sub.ok());
  ASSERT_NO_FATAL_FAILURE(expect_one(sub, "re/node/availability", "online", false));
  ASSERT_NO_FATAL_FAILURE(expect_one(sub, "re/node/s/state", "running", false));
  sink.consume(packet("s", 51));
  ASSERT_TRUE(wait_until([&] { return frame_numbers(sub.on("re/node/s/tracks")).back() == 51; }, 5s));
  auto got = frame_numbers(sub.on("re/node/s/tracks"));
  EXPECT_TRUE(std::is_sorted(got.begin(), got.end()));  // frames 2..50 may still be in flight at subscribe time
}

TEST(MqttPublisher, UsesCredentialsAndReportsARefusal) {
  REQUIRE_MOSQUITTO();
  if (::access(kPasswd, X_OK) != 0) GTEST_SKIP() << kPasswd << " not found (Debian package 'mosquitto')";
  Broker broker(free_port());
  ASSERT_TRUE(broker.add_user("tracker", "s3cret"));
  ASSERT_TRUE(broker.start());
  MqttConfig c = config_for(broker.port(), "auth");
  c.username = "tracker";
  c.password = "s3cret";
  {
    MqttPublisher pub(c);
    ASSERT_TRUE(wait_until([&] { return pub.connected(); }, 5s)) << pub.stats().last_error;
  }
  for (const auto& [user, password] : {std::pair<std::string, std::string>{"tracker", "wrong"}, {"", ""}}) {
    c.username = user;
    c.password = password;
    auto pub = std::make_unique<MqttPublisher>(c);
    ASSERT_TRUE(wait_until([&] { return pub->stats().last_error.find("refused") != std::string::npos; }, 5s))
        << "user '" << user << "': " << pub->stats().last_error;
    EXPECT_NE(pub->stats().last_error.find("not authorised"), std::string::npos) << pub->stats().last_error;
    EXPECT_FALSE(pub->connected());
    EXPECT_EQ(pub->stats().connects, 0u);
    const auto t0 = Clock::now();
    for (int f = 1; f <= 100; ++f) pub->sink("s").consume(packet("s", f));
    pub.reset();
    EXPECT_LT(ms_since(t0), 1000.0);
  }
}

// Accepts one client, answers its CONNECT with a CONNACK, then never reads:
// a broker that is up but slower than the pipeline.
class StallingBroker {
 public:
  StallingBroker() {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    int small = 4096;
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    ::listen(fd_, 4);
    thread_ = std::thread([this] { run(); });
  }
  ~StallingBroker() {
    stop_.store(true);
    thread_.join();
    if (client_ >= 0) ::close(client_);
    ::close(fd_);
  }
  int port() const { return port_; }

 private:
  void run() {
    while (!stop_.load()) {
      pollfd p{client_ < 0 ? fd_ : client_, POLLIN, 0};
      if (::poll(&p, 1, 20) != 1) continue;
      if (client_ < 0) {
        client_ = ::accept(fd_, nullptr, nullptr);
        continue;
      }
      if (!answered_) {
        char buf[512];
        if (::read(client_, buf, sizeof buf) > 0) {
          const unsigned char connack[4] = {0x20, 0x02, 0x00, 0x00};
          [[maybe_unused]] ssize_t n = ::write(client_, connack, sizeof connack);
          answered_ = true;
        }
      } else {
        std::this_thread::sleep_for(20ms);  // stalled: never read again
      }
    }
  }
  int fd_ = -1, client_ = -1, port_ = 0;
  bool answered_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(MqttPublisher, SlowBrokerDropsInsteadOfBlocking) {
  StallingBroker broker;
  MqttConfig c = config_for(broker.port(), "slow");
  c.max_queued = 200;
  c.shutdown_timeout_ms = 300;
  auto pub = std::make_unique<MqttPublisher>(c);
  ASSERT_TRUE(wait_until([&] { return pub->connected(); }, 5s)) << pub->stats().last_error;
  FrameSink& sink = pub->sink("s");
  std::vector<TrackOutput> tracks;
  for (int id = 1; id <= 40; ++id) tracks.push_back(track(id, id * 10.0));
  const int n = 8000;  // ~3 KB a frame: far more than the socket buffers hold
  const auto t0 = Clock::now();
  for (int f = 1; f <= n; ++f) sink.consume(packet("s", f, tracks));
  const double ms = ms_since(t0);
  EXPECT_LT(ms, 5000.0) << n << " frames took " << ms << " ms against a stalled broker";
  EXPECT_TRUE(pub->connected());
  const std::uint64_t total = 1 + n + 1 + 40;  // "online", frames, "running", one track_start per id
  // Every message is published, dropped or still queued, and the queue is bounded.
  EXPECT_TRUE(wait_until(
      [&] {
        auto st = pub->stats();
        return st.published + st.dropped + st.queued == total;
      },
      3s));
  auto st = pub->stats();
  EXPECT_EQ(st.published + st.dropped + st.queued, total)
      << "published " << st.published << " dropped " << st.dropped << " queued " << st.queued;
  EXPECT_GT(st.dropped, 0u);
  EXPECT_LE(st.queued, 200u);
  EXPECT_LT(st.published, total);

  const auto t1 = Clock::now();
  pub.reset();  // cannot deliver: gives up after shutdown_timeout_ms
  EXPECT_LT(ms_since(t1), 3000.0);
}

}  // namespace
}  // namespace cuetrack
