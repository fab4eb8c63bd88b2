// End to end, as a user runs it: cuetrackd on recorded video and on a
// MOTChallenge folder, a real TCP client, and `cuetrack track` on the same
// input and config for comparison.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <thread>
#include <tuple>

#include <nlohmann/json.hpp>

#include "config/config.h"
#include "core/mot_format.h"
#include "net/messages.h"
#include "tests/integration/process.h"
#include "tests/support/mot_sequence.h"

namespace fs = std::filesystem;
using testing_util::LineClient;
using testing_util::eventually;
using testing_util::port_from_log;
using testing_util::Process;

namespace {

const std::string kBin = CUETRACK_BIN_DIR;
const std::string kMot = std::string(CUETRACK_SHARED_DIR) + "/data/mot";

struct Row {
  int frame, id;
  double x, y, w, h;
};

fs::path scratch(const std::string& name) { return testing_util::scratch_dir("it", name); }

struct Streamed {
  std::vector<Row> rows;  // "tracked" tracks of every frame message
  int frames = 0;
  int end_frames = -1;  // from the "end" message
  int track_ends = 0;
  std::string error;
};

// Reads the whole stream, checking every message against the schema,
// contiguous seq from 0 and increasing frame numbers.
Streamed read_stream(LineClient& c) {
  Streamed s;
  long expect_seq = 0;
  int last_frame = 0;
  while (auto line = c.next(60)) {
    if (auto err = cuetrack::validate_message(*line)) {
      s.error = "schema: " + *err + " in " + *line;
      return s;
    }
    auto j = nlohmann::json::parse(*line);
    if (j["seq"].get<long>() != expect_seq) {
      s.error = "seq " + std::to_string(j["seq"].get<long>()) + " where " + std::to_string(expect_seq) + " was due";
      return s;
    }
    ++expect_seq;
    const std::string type = j["type"];
    if (type == "frame") {
      const int f = j["frame"];
      if (f <= last_frame) {
        s.error = "frame " + std::to_string(f) + " after " + std::to_string(last_frame);
        return s;
      }
      last_frame = f;
      ++s.frames;
      for (const auto& t : j["tracks"])
        if (t["state"] == "tracked")
          s.rows.push_back({f, t["id"].get<int>(), t["box"][0], t["box"][1], t["box"][2], t["box"][3]});
    } else if (type == "track_end") {
      ++s.track_ends;
    } else if (type == "end") {
      s.end_frames = j["frames"];
      return s;
    }
  }
  s.error = "stream ended without an 'end' message";
  return s;
}

std::vector<Row> rows_of(const std::string& path) {
  std::vector<Row> out;
  for (const auto& r : cuetrack::read_mot_file(path)) out.push_back({r.frame, r.id, r.box.x, r.box.y, r.box.w, r.box.h});
  return out;
}

void expect_same_tracks(std::vector<Row> a, std::vector<Row> b) {
  auto key = [](const Row& r) { return std::tie(r.frame, r.id); };
  auto less = [&](const Row& l, const Row& r) { return key(l) < key(r); };
  std::sort(a.begin(), a.end(), less);
  std::sort(b.begin(), b.end(), less);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].frame, b[i].frame) << "row " << i;
    ASSERT_EQ(a[i].id, b[i].id) << "row " << i << " frame " << a[i].frame;
    EXPECT_NEAR(a[i].x, b[i].x, 0.011);
    EXPECT_NEAR(a[i].y, b[i].y, 0.011);
    EXPECT_NEAR(a[i].w, b[i].w, 0.011);
    EXPECT_NEAR(a[i].h, b[i].h, 0.011);
  }
}

// Deadlines of eventually() are generous: the suite also runs under sanitizers (5-15x slower).

// SIGTERM: the daemon drains, flushes and exits 0 within timeout_s.
void expect_clean_stop(Process& d, double timeout_s = 30) {
  d.signal(SIGTERM);
  const auto rc = d.wait(timeout_s);
  ASSERT_TRUE(rc.has_value()) << "no exit within " << timeout_s << " s: " << d.err();
  EXPECT_EQ(*rc, 0) << d.err();
}

// The HTTP port the daemon logs once it serves ("http: metrics, health and
// viewer on http://HOST:PORT/"); -1 when it logs none within 30 s.
int http_port_from_log(Process& d) { return testing_util::port_logged(d, testing_util::kHttpPortLine, 30); }

// Why the MQTT tests cannot run here ("" when they can).
std::string mosquitto_missing() {
  for (const char* f : {"/usr/sbin/mosquitto", "/usr/bin/mosquitto_sub", "/usr/bin/mosquitto_pub"})
    if (!fs::exists(f)) return std::string(f) + " not installed (mosquitto, mosquitto-clients)";
  return "";
}

// A mosquitto broker on a free loopback port, and a mosquitto_sub of
// `prefix`/# that listens (a probe it is subscribed to came back) unless
// error says otherwise. Both die with the object.
struct Broker {
  Broker(const fs::path& dir, const std::string& prefix) {
    {
      const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      socklen_t len = sizeof a;
      ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
      port = ntohs(a.sin_port);
      ::close(fd);
    }
    std::ofstream(dir / "m.conf") << "listener " << port << " 127.0.0.1\nallow_anonymous true\n";
    broker = std::make_unique<Process>(std::vector<std::string>{"/usr/sbin/mosquitto", "-c", (dir / "m.conf").string()},
                                       (dir / "bo").string(), (dir / "be").string());
    if (!eventually([&] { return LineClient(port).connected(); }, 10)) {
      error = "broker did not start";
      return;
    }
    sub = std::make_unique<Process>(std::vector<std::string>{"/usr/bin/mosquitto_sub", "-h", "127.0.0.1", "-p",
                                                             std::to_string(port), "-t", prefix + "/#", "-v"},
                                    (dir / "sub.txt").string(), (dir / "se").string());
    if (!eventually(
            [&] {
              testing_util::run({"/usr/bin/mosquitto_pub", "-h", "127.0.0.1", "-p", std::to_string(port), "-t",
                                 prefix + "/probe", "-m", "probe"},
                                nullptr, nullptr, 10);
              return sub->out().find(prefix + "/probe") != std::string::npos;
            },
            30))
      error = "mosquitto_sub did not subscribe: " + sub->err();
  }
  int port = 0;
  std::unique_ptr<Process> broker, sub;
  std::string error;
};

// Runs cuetrackd on `config_yaml` with one client, then `cuetrack track`
// with the same config, and compares.
void daemon_matches_cli(const std::string& name, const std::string& config_yaml, int expect_frames) {
  const fs::path dir = scratch(name);
  const std::string cfg = (dir / "cuetrackd.yaml").string();
  std::ofstream(cfg) << config_yaml << "server: {host: 127.0.0.1, port: 0}\nhttp: {port: 0}\noutput: {mot_file: "
                     << (dir / "daemon.txt").string() << "}\n";

  Process d({kBin + "/cuetrackd", "--config", cfg, "--wait-for-clients", "1"}, (dir / "d.out").string(),
            (dir / "d.err").string());
  ASSERT_TRUE(d.started());
  const int port = port_from_log(d, 30);
  ASSERT_GT(port, 0) << d.err();
  LineClient client(port);
  ASSERT_TRUE(client.connected());
  Streamed s = read_stream(client);
  ASSERT_EQ(s.error, "") << d.err();
  auto rc = d.wait(60);
  ASSERT_TRUE(rc.has_value()) << "daemon did not exit after its feed ended";
  EXPECT_EQ(*rc, 0) << d.err();
  EXPECT_EQ(s.frames, expect_frames);
  EXPECT_EQ(s.end_frames, expect_frames);
  EXPECT_GT(s.rows.size(), 0u);
  EXPECT_GT(s.track_ends, 0);

  // The same input and config through the command-line tool.
  const std::string uri = cuetrack::parse_config(config_yaml, "x").source.uri;
  std::string out, err;
  const std::string res = (dir / "cli.txt").string();
  ASSERT_EQ(testing_util::run({kBin + "/cuetrack", "track", uri, "--config", cfg, "--out", res, "--quiet"}, &out, &err), 0)
      << err;
  EXPECT_NE(out.find("Hz"), std::string::npos) << out;
  EXPECT_NE(out.find("p99"), std::string::npos) << out;
  expect_same_tracks(s.rows, rows_of(res));
  expect_same_tracks(rows_of((dir / "daemon.txt").string()), rows_of(res));
}

}  // namespace

TEST(Daemon, StreamsVtestWithBuiltinDetectorLikeTheCli) {
  if (!fs::exists(CUETRACK_VTEST)) GTEST_SKIP() << "default feed not found: " << CUETRACK_VTEST << " (apt-get install opencv-doc)";
  daemon_matches_cli("vtest",
                     "source: {name: vtest, uri: " + std::string(CUETRACK_VTEST) + ", max_frames: 120}\n"
                     "detector: {kind: builtin}\n",
                     120);
}

TEST(Daemon, StreamsMotSequenceWithItsDetectionsLikeTheCli) {
  const std::string seq = kMot + "/TUD-Campus";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  daemon_matches_cli("tud", "source: {name: TUD-Campus, uri: " + seq + "}\n", 71);
}

TEST(Daemon, RunsMotSequenceWithoutImages) {
  const std::string seq = kMot + "/MOT17-05-DPM";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  const fs::path dir = scratch("noimg");
  std::string out, err;
  const std::string res = (dir / "res.txt").string();
  ASSERT_EQ(testing_util::run({kBin + "/cuetrack", "track", seq, "--out", res, "--quiet"}, &out, &err), 0) << err;
  const auto rows = rows_of(res);
  EXPECT_GT(rows.size(), 1000u);
  std::set<int> frames;
  for (const auto& r : rows) frames.insert(r.frame);
  EXPECT_GT(frames.size(), 500u);  // MOT17-05 has 837 frames
}

TEST(Cli, MissingInputIsAClearError) {
  std::string out, err;
  EXPECT_EQ(testing_util::run({kBin + "/cuetrack", "track", "/nonexistent/video.avi", "--quiet"}, &out, &err), 1);
  EXPECT_NE(err.find("/nonexistent/video.avi"), std::string::npos) << err;
}

TEST(Cli, MalformedDetFileNamesFileAndLine) {
  const std::string seq = kMot + "/TUD-Campus";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  const fs::path dir = scratch("baddet");
  const std::string det = (dir / "det.txt").string();
  std::ofstream(det) << "1,-1,10,10,20,40,1\n2,-1,10,ten,20,40,1\n";
  std::string out, err;
  EXPECT_EQ(testing_util::run({kBin + "/cuetrack", "track", seq, "--det", det, "--quiet"}, &out, &err), 1);
  EXPECT_NE(err.find(det + ":2:"), std::string::npos) << err;
}

TEST(Cli, BadConfigValueNamesKey) {
  const fs::path dir = scratch("badcfg");
  const std::string cfg = (dir / "bad.yaml").string();
  std::ofstream(cfg) << "tracker:\n  baseline:\n    max_age: -3\n";
  std::string out, err;
  EXPECT_EQ(testing_util::run({kBin + "/cuetrack", "track", CUETRACK_VTEST, "--config", cfg, "--quiet"}, &out, &err), 1);
  EXPECT_NE(err.find("tracker.baseline.max_age"), std::string::npos) << err;
  EXPECT_EQ(testing_util::run({kBin + "/cuetrackd", "--check-config", cfg}, &out, &err), 1);
  EXPECT_NE(err.find("tracker.baseline.max_age"), std::string::npos) << err;
  std::ofstream(cfg) << "pipeline: {threads: 2}\n";
  EXPECT_EQ(testing_util::run({kBin + "/cuetrackd", "--check-config", cfg}, &out, &err), 0) << err;
}

TEST(Daemon, SigtermDrainsAndKeepsResults) {
  const std::string seq = kMot + "/MOT17-04-DPM";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  const fs::path dir = scratch("sigterm");
  const std::string cfg = (dir / "c.yaml").string(), res = (dir / "res.txt").string();
  std::ofstream(cfg) << "source: {uri: " << seq << ", realtime: true}\nserver: {port: 0}\nhttp: {port: 0}\noutput: {mot_file: " << res << "}\n";
  Process d({kBin + "/cuetrackd", "--config", cfg}, (dir / "o").string(), (dir / "e").string());
  const int port = port_from_log(d, 30);
  ASSERT_GT(port, 0) << d.err();
  LineClient c(port);
  ASSERT_TRUE(c.connected());
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(c.next(30).has_value()) << d.err();  // frames flow: stop mid-feed
  expect_clean_stop(d, 20);
  // Every line is complete and frames are whole: the file parses.
  const auto rows = rows_of(res);
  ASSERT_GT(rows.size(), 0u);
  EXPECT_LT(rows.back().frame, 1050);
}

TEST(Daemon, SeveralFeedsAndOneFailureDoesNotStallTheOthers) {
  const std::string a = kMot + "/TUD-Campus", b = kMot + "/TUD-Stadtmitte";
  if (!fs::exists(a) || !fs::exists(b)) GTEST_SKIP() << "shared data not found under " << kMot;
  const fs::path dir = scratch("feeds");
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "server: {port: 0}\nhttp: {port: 0}\n"
                        "feeds:\n"
                        "  - source: {name: campus, uri: " << a << "}\n"
                        "  - source: {name: broken, uri: /nonexistent/cam.avi}\n"
                        "  - source: {name: stadtmitte, uri: " << b << "}\n"
                        "    tracker: {baseline: {max_age: 10}}\n";
  Process d({kBin + "/cuetrackd", "--config", cfg, "--wait-for-clients", "1"}, (dir / "o").string(), (dir / "e").string());
  const int port = port_from_log(d, 30);
  ASSERT_GT(port, 0) << d.err();
  LineClient c(port);
  ASSERT_TRUE(c.connected());
  std::map<std::string, int> frames, ends;
  std::map<std::string, std::vector<std::string>> states;
  long seq = 0;
  while (auto line = c.next(60)) {
    ASSERT_FALSE(cuetrack::validate_message(*line).has_value()) << *line;
    auto j = nlohmann::json::parse(*line);
    ASSERT_EQ(j["seq"].get<long>(), seq++);
    if (j["type"] == "frame") ++frames[j["source"]];
    if (j["type"] == "end") ++ends[j["source"]];
    if (j["type"] == "source_state") states[j["source"]].push_back(j["state"]);
  }  // until the daemon closes the stream on exit
  // The failed feed's state reaches stream clients, with the reason.
  ASSERT_FALSE(states["broken"].empty());
  EXPECT_EQ(states["broken"].back(), "failed");
  EXPECT_EQ(states["campus"].back(), "ended");
  EXPECT_EQ(frames["campus"], 71);
  EXPECT_EQ(frames["stadtmitte"], 179);
  EXPECT_EQ(ends["campus"], 1);
  EXPECT_EQ(ends["stadtmitte"], 1);
  auto rc = d.wait(30);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 1) << "a failed feed makes the exit code non-zero";
  EXPECT_NE(d.err().find("feed 'broken' failed"), std::string::npos) << d.err();
  EXPECT_NE(d.err().find("/nonexistent/cam.avi"), std::string::npos) << d.err();
}

TEST(Daemon, SighupWithBrokenConfigKeepsRunningThenReloadsAGoodOne) {
  const std::string seq = kMot + "/MOT17-04-DPM";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  const fs::path dir = scratch("sighup");
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "source: {name: a, uri: " << seq << ", realtime: true}\nserver: {port: 0}\nhttp: {port: 0}\n";
  Process d({kBin + "/cuetrackd", "--config", cfg}, (dir / "o").string(), (dir / "e").string());
  const int port = port_from_log(d, 30);
  ASSERT_GT(port, 0) << d.err();
  LineClient c(port);
  ASSERT_TRUE(c.connected());
  ASSERT_TRUE(c.next(10).has_value());  // frames flow

  std::ofstream(cfg, std::ios::trunc) << "tracker: {baseline: {max_age: zero}}\n";
  d.signal(SIGHUP);
  EXPECT_TRUE(eventually([&] { return d.err().find("reload refused") != std::string::npos; }, 30)) << d.err();
  EXPECT_NE(d.err().find("tracker.baseline.max_age"), std::string::npos) << d.err();
  // Still streaming feed 'a'.
  bool a_seen = false;
  for (int i = 0; i < 50 && !a_seen; ++i) {
    auto line = c.next(5);
    ASSERT_TRUE(line.has_value()) << "stream stopped after a refused reload";
    a_seen = nlohmann::json::parse(*line)["source"] == "a";
  }
  EXPECT_TRUE(a_seen);

  std::ofstream(cfg, std::ios::trunc) << "source: {name: b, uri: " << seq << ", realtime: true}\nserver: {port: " << port << "}\nhttp: {port: 0}\n";
  d.signal(SIGHUP);
  bool b_seen = false;
  for (int i = 0; i < 400 && !b_seen; ++i) {
    auto line = c.next(5);
    ASSERT_TRUE(line.has_value()) << d.err();
    b_seen = nlohmann::json::parse(*line)["source"] == "b";
  }
  EXPECT_TRUE(b_seen) << d.err();
  expect_clean_stop(d, 20);
}

// A reload that rebinds the stream server while /metrics is being read: the
// HTTP thread's status() and the reload must not race on the server. Under
// ThreadSanitizer (docs/sanitizers.md) the daemon exits non-zero on a race.
TEST(Daemon, ReloadRebindingTheStreamWhileHttpIsPolledIsSafe) {
  const std::string seq = kMot + "/MOT17-04-DPM";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  if (!fs::exists("/usr/bin/curl")) GTEST_SKIP() << "curl not installed";
  const fs::path dir = scratch("rebind");
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "source: {name: a, uri: " << seq << ", realtime: true}\nserver: {port: 0}\nhttp: {port: 0}\n";
  Process d({kBin + "/cuetrackd", "--config", cfg}, (dir / "o").string(), (dir / "e").string());
  ASSERT_GT(port_from_log(d, 30), 0) << d.err();
  const int http_port = http_port_from_log(d);
  ASSERT_GT(http_port, 0) << d.err();
  const std::string url = "http://127.0.0.1:" + std::to_string(http_port) + "/metrics";
  std::atomic<bool> done{false};
  std::atomic<int> answered{0};
  std::thread poller([&] {
    std::string out, e;
    while (!done.load())
      if (testing_util::run({"/usr/bin/curl", "-sf", "--max-time", "10", url}, &out, &e, 20) == 0) ++answered;
  });
  ASSERT_TRUE(eventually([&] { return answered.load() > 0; }, 30));
  // A new client_queue rebinds the stream server; HTTP is unchanged and keeps serving.
  std::ofstream(cfg, std::ios::trunc) << "source: {name: a, uri: " << seq
                                      << ", realtime: true}\nserver: {port: 0, client_queue: 17}\nhttp: {port: 0}\n";
  d.signal(SIGHUP);
  const auto serving = [&] {
    const std::string e = d.err();
    std::size_t n = 0;
    for (auto at = e.find("serving tracks on"); at != std::string::npos; at = e.find("serving tracks on", at + 1)) ++n;
    return n;
  };
  EXPECT_TRUE(eventually([&] { return serving() >= 2; }, 30)) << d.err();
  const int before = answered.load();
  EXPECT_TRUE(eventually([&] { return answered.load() > before + 2; }, 30)) << "HTTP stopped answering after the reload";
  done = true;
  poller.join();
  expect_clean_stop(d, 30);
}

TEST(Daemon, HttpReportsMetricsAndHealthOfItsFeeds) {
  const std::string seq = kMot + "/MOT17-04-DPM";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  const fs::path dir = scratch("http");
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "source: {name: mot4, uri: " << seq << ", realtime: true}\nserver: {port: 0}\nhttp: {port: 0}\n";
  Process d({kBin + "/cuetrackd", "--config", cfg}, (dir / "o").string(), (dir / "e").string());
  ASSERT_GT(port_from_log(d, 30), 0) << d.err();
  const int http_port = http_port_from_log(d);
  ASSERT_GT(http_port, 0) << d.err();
  const std::string base = "http://127.0.0.1:" + std::to_string(http_port);
  std::string out, err;
  EXPECT_TRUE(eventually(
      [&] {
        return testing_util::run({"/usr/bin/curl", "-sf", base + "/metrics"}, &out, &err, 10) == 0 &&
               out.find("source=\"mot4\"") != std::string::npos;
      },
      30))
      << out.substr(0, 2000);
  EXPECT_NE(out.find("cuetrack_stage_latency_seconds_bucket"), std::string::npos);
  // Healthy (200) once the feed is streaming.
  ASSERT_TRUE(eventually([&] { return testing_util::run({"/usr/bin/curl", "-sf", base + "/healthz"}, &out, &err, 10) == 0; }, 30))
      << err;
  ASSERT_EQ(testing_util::run({"/usr/bin/curl", "-sf", base + "/api/sources"}, &out, &err, 10), 0) << err;
  auto j = nlohmann::json::parse(out);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["name"], "mot4");
  // The fps gauge reads the rate since the feed started while its 5 s window
  // fills: non-zero from the first frames on (the sequence plays at 30 fps).
  ASSERT_TRUE(eventually(
      [&] {
        if (testing_util::run({"/usr/bin/curl", "-sf", base + "/api/sources"}, &out, &err, 10) != 0) return false;
        j = nlohmann::json::parse(out);
        return j[0]["frames"].get<long>() >= 10;
      },
      30))
      << out;
  EXPECT_LT(j[0]["frames"].get<long>(), 120) << "the first reading came after the window filled: " << out;
  EXPECT_GT(j[0]["fps"].get<double>(), 0.0) << out;
  EXPECT_LT(j[0]["fps"].get<double>(), 60.0) << out;
  expect_clean_stop(d, 20);
}

TEST(Daemon, PublishesTracksAndEventsToARealMqttBroker) {
  const std::string seq = kMot + "/TUD-Campus";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  if (const std::string why = mosquitto_missing(); !why.empty()) GTEST_SKIP() << why;
  const fs::path dir = scratch("mqtt");
  Broker mq(dir, "cuetrack");
  ASSERT_EQ(mq.error, "");
  const int port = mq.port;
  Process& sub = *mq.sub;
  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << "source: {name: tud, uri: " << seq << "}\nserver: {port: 0}\nhttp: {port: 0}\n"
                     << "mqtt: {enabled: true, port: " << port << ", instance: box1}\n";
  std::string out, err;
  ASSERT_EQ(testing_util::run({kBin + "/cuetrackd", "--config", cfg}, &out, &err, 120), 0) << err;
  eventually(
      [&] {
        const std::string o = sub.out();
        const auto at = o.rfind("cuetrack/box1/availability");
        return at != std::string::npos && o.find("offline", at) != std::string::npos;
      },
      10);
  sub.signal(SIGTERM);
  sub.wait(5);
  std::map<std::string, int> topics;
  std::istringstream lines(sub.out());
  std::string line;
  bool offline = false;
  while (std::getline(lines, line)) {
    const std::string topic = line.substr(0, line.find(' '));
    ++topics[topic];
    if (topic == "cuetrack/box1/availability" && line.find("offline") != std::string::npos) offline = true;
  }
  EXPECT_EQ(topics["cuetrack/box1/tud/tracks"], 71) << sub.out().substr(0, 500);
  EXPECT_GT(topics["cuetrack/box1/tud/events"], 0);
  EXPECT_GT(topics["cuetrack/box1/tud/state"], 0);
  EXPECT_TRUE(offline) << "availability 'offline' after a clean shutdown";
}

// SIGHUP compares each feed's configuration with the running one. First a
// reload that changes only MQTT and log settings: every feed keeps running.
// Then one that changes a feed, removes one and adds one: only those three
// restart, stop and start. The unchanged feed runs through both untouched:
// its results file equals an uninterrupted `cuetrack track` run of the same
// frames, ids included (a restart would start the file and the ids over).
TEST(Daemon, ReloadKeepsUnchangedFeedsRunningWithTheirIds) {
  const std::string s4 = kMot + "/MOT17-04-DPM", s2 = kMot + "/MOT17-02-DPM", s5 = kMot + "/MOT17-05-DPM";
  if (!fs::exists(s4) || !fs::exists(s2) || !fs::exists(s5)) GTEST_SKIP() << "shared data not found under " << kMot;
  const fs::path dir = scratch("reload_diff");
  const std::string cfg = (dir / "c.yaml").string(), steady_res = (dir / "steady.txt").string();
  const std::string steady = "  - source: {name: steady, uri: " + s4 + ", realtime: true}\n    output: {mot_file: " +
                             steady_res + "}\n";
  const std::string head = "server: {port: 0}\nhttp: {enabled: false}\n";
  std::ofstream(cfg) << head << "feeds:\n" << steady
                     << "  - source: {name: tuned, uri: " << s2 << ", realtime: true}\n"
                     << "  - source: {name: gone, uri: " << s2 << ", realtime: true}\n";
  Process d({kBin + "/cuetrackd", "--config", cfg, "--wait-for-clients", "1"}, (dir / "o").string(),
            (dir / "e").string());
  const int port = port_from_log(d, 30);
  ASSERT_GT(port, 0) << d.err();
  LineClient c(port);
  ASSERT_TRUE(c.connected());

  std::map<std::string, int> last_frame, ends, frames;
  std::map<std::string, bool> restarted_at_1;
  nlohmann::json reload;
  // Reads until `done` holds; frames of one feed must increase, except that
  // a restarted feed starts again at frame 1 (recorded).
  auto read_until = [&](auto done, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!done() && std::chrono::steady_clock::now() < deadline) {
      auto line = c.next(10);
      if (!line) return false;
      EXPECT_FALSE(cuetrack::validate_message(*line).has_value()) << *line;
      auto j = nlohmann::json::parse(*line);
      if (j["type"] == "frame") {
        const std::string s = j["source"];
        const int f = j["frame"];
        if (f <= last_frame[s]) {
          EXPECT_EQ(f, 1) << *line;
          restarted_at_1[s] = true;
        }
        last_frame[s] = f;
        ++frames[s];
      } else if (j["type"] == "end") {
        ++ends[j["source"]];
      } else if (j["type"] == "reload") {
        reload = j;
      }
    }
    return done();
  };
  ASSERT_TRUE(read_until([&] { return frames["steady"] >= 30 && frames["gone"] >= 30; }, 30)) << d.err();

  // 1. Only MQTT (disabled, another prefix) and the log level change.
  std::ofstream(cfg, std::ios::trunc) << head << "mqtt: {topic_prefix: elsewhere}\nlog: {level: warn}\nfeeds:\n"
                                      << steady << "  - source: {name: tuned, uri: " << s2 << ", realtime: true}\n"
                                      << "  - source: {name: gone, uri: " << s2 << ", realtime: true}\n";
  d.signal(SIGHUP);
  ASSERT_TRUE(read_until([&] { return !reload.is_null(); }, 30)) << d.err();
  EXPECT_EQ(reload["kept"], nlohmann::json::parse(R"(["steady","tuned","gone"])")) << reload;
  EXPECT_TRUE(reload["restarted"].empty() && reload["started"].empty() && reload["stopped"].empty()) << reload;
  EXPECT_EQ(reload["changed"], nlohmann::json::parse(R"(["mqtt","log"])")) << reload;
  const int steady_at = frames["steady"];
  ASSERT_TRUE(read_until([&] { return frames["steady"] >= steady_at + 15; }, 30)) << d.err();
  EXPECT_TRUE(ends.empty());
  EXPECT_TRUE(restarted_at_1.empty());

  // 2. `tuned` changes, `gone` goes, `added` comes; `steady` as before.
  reload = nullptr;
  std::ofstream(cfg, std::ios::trunc) << head << "mqtt: {topic_prefix: elsewhere}\nlog: {level: info}\nfeeds:\n"
                                      << steady << "  - source: {name: tuned, uri: " << s2 << ", realtime: true}\n"
                                      << "    tracker: {baseline: {max_age: 10}}\n"
                                      << "  - source: {name: added, uri: " << s5 << ", realtime: true}\n";
  d.signal(SIGHUP);
  ASSERT_TRUE(read_until([&] { return !reload.is_null(); }, 30)) << d.err();
  EXPECT_EQ(reload["kept"], nlohmann::json::parse(R"(["steady"])")) << reload;
  EXPECT_EQ(reload["restarted"], nlohmann::json::parse(R"(["tuned"])")) << reload;
  EXPECT_EQ(reload["started"], nlohmann::json::parse(R"(["added"])")) << reload;
  EXPECT_EQ(reload["stopped"], nlohmann::json::parse(R"(["gone"])")) << reload;
  EXPECT_EQ(reload["changed"], nlohmann::json::parse(R"(["log"])")) << reload;
  // The removed feed drained (its end was sent), the changed one ended and
  // starts over, the added one runs.
  EXPECT_EQ(ends["gone"], 1);
  EXPECT_EQ(ends["tuned"], 1);
  EXPECT_EQ(ends.count("steady"), 0u);
  const int gone_frames = frames["gone"], steady_now = frames["steady"];
  ASSERT_TRUE(read_until([&] { return frames["added"] >= 10 && restarted_at_1["tuned"] && frames["steady"] >= steady_now + 15; }, 30))
      << d.err();
  EXPECT_EQ(frames["gone"], gone_frames);
  EXPECT_FALSE(restarted_at_1["steady"]);
  expect_clean_stop(d, 30);

  // The steady feed's results equal an uninterrupted run's first frames.
  const std::string cli_res = (dir / "cli.txt").string(), one = (dir / "one.yaml").string();
  std::ofstream(one) << "source: {uri: " << s4 << "}\n";
  std::string out, err;
  ASSERT_EQ(testing_util::run({kBin + "/cuetrack", "track", s4, "--config", one, "--out", cli_res, "--quiet"}, &out, &err), 0)
      << err;
  const auto daemon_rows = rows_of(steady_res);
  ASSERT_FALSE(daemon_rows.empty());
  const int upto = daemon_rows.back().frame;
  EXPECT_GE(upto, steady_at + 30);
  std::vector<Row> cli_rows;
  for (const Row& r : rows_of(cli_res))
    if (r.frame <= upto) cli_rows.push_back(r);
  expect_same_tracks(daemon_rows, cli_rows);
}

// Many hosts, one broker: two daemons with the same topic_prefix and the
// same source name, told apart by mqtt.instance. A subscriber sees both
// feeds on their own topics, each daemon's availability, and each one's
// last will on its own when it dies (kill -9), the other staying online;
// a reload is announced under the reloading daemon's level only.
TEST(Daemon, TwoDaemonsShareOneBrokerAndKeepTheirOwnTopicsAndLastWill) {
  const std::string seq = kMot + "/MOT17-04-DPM";
  if (!fs::exists(seq)) GTEST_SKIP() << "shared data not found: " << seq;
  if (const std::string why = mosquitto_missing(); !why.empty()) GTEST_SKIP() << why;
  const fs::path dir = scratch("two_daemons");
  Broker mq(dir, "site");
  ASSERT_EQ(mq.error, "");
  const int port = mq.port;
  Process& sub = *mq.sub;
  auto config = [&](const std::string& instance) {
    const std::string cfg = (dir / (instance + ".yaml")).string();
    std::ofstream(cfg) << "source: {name: cam, uri: " << seq << ", realtime: true}\nserver: {port: 0}\n"
                       << "http: {enabled: false}\nmqtt: {enabled: true, port: " << port
                       << ", topic_prefix: site, instance: " << instance << ", keepalive_s: 5}\n";
    return cfg;
  };
  Process a({kBin + "/cuetrackd", "--config", config("host-a")}, (dir / "ao").string(), (dir / "ae").string());
  Process b({kBin + "/cuetrackd", "--config", config("host-b")}, (dir / "bo2").string(), (dir / "be2").string());
  auto count = [&](const std::string& what) {
    const std::string o = sub.out();
    int n = 0;
    for (auto at = o.find(what); at != std::string::npos; at = o.find(what, at + 1)) ++n;
    return n;
  };
  ASSERT_TRUE(eventually([&] { return count("site/host-a/cam/tracks ") >= 10 && count("site/host-b/cam/tracks ") >= 10; }, 30))
      << sub.out().substr(0, 2000) << a.err() << b.err();
  EXPECT_GE(count("site/host-a/availability online"), 1);
  EXPECT_GE(count("site/host-b/availability online"), 1);
  EXPECT_EQ(count("site/cam/"), 0) << "per-source topics carry the instance";

  // A reload of b is announced under b's level only.
  b.signal(SIGHUP);
  EXPECT_TRUE(eventually([&] { return count("site/host-b/reload {") == 1; }, 30)) << b.err();
  EXPECT_EQ(count("site/host-a/reload"), 0);

  // a dies without a clean disconnect: its last will, and only its.
  ::kill(a.pid(), SIGKILL);
  ASSERT_TRUE(a.wait(10).has_value());
  EXPECT_TRUE(eventually([&] { return count("site/host-a/availability offline") == 1; }, 30)) << sub.out().substr(0, 2000);
  EXPECT_EQ(count("site/host-b/availability offline"), 0);
  const int b_frames = count("site/host-b/cam/tracks ");
  EXPECT_TRUE(eventually([&] { return count("site/host-b/cam/tracks ") >= b_frames + 10; }, 30)) << "b goes on";

  expect_clean_stop(b);
  EXPECT_TRUE(eventually([&] { return count("site/host-b/availability offline") == 1; }, 10));
  // A late subscriber finds both availabilities retained, one per daemon.
  std::string out, err;
  ASSERT_EQ(testing_util::run({"/usr/bin/mosquitto_sub", "-h", "127.0.0.1", "-p", std::to_string(port), "-t",
                               "site/+/availability", "-v", "-C", "2", "-W", "10"},
                              &out, &err, 20),
            0)
      << err;
  EXPECT_NE(out.find("site/host-a/availability offline"), std::string::npos) << out;
  EXPECT_NE(out.find("site/host-b/availability offline"), std::string::npos) << out;
}
