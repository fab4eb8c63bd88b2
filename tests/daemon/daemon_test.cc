// daemon/daemon: the Daemon in this process on det-only MOTChallenge
// sequences written by the test: every feed runs to its end and a stream
// client sees all of their frames, a failed feed leaves the others running
// (status()) and sets the exit code, stop ends the run, and a bad config is
// refused naming the key. The binaries as a user runs them:
// tests/integration/.
#include "daemon/daemon.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/net/test_client.h"
#include "tests/support/fake_clock.h"
#include "tests/support/input_error.h"
#include "tests/support/mot_sequence.h"

using namespace cuetrack;
namespace fs = std::filesystem;

namespace {

using testing_util::write_mot_sequence;

fs::path scratch(const std::string& name) { return testing_util::scratch_dir("daemon_test", name); }

std::string write_config(const fs::path& dir, const std::string& feeds) {
  const std::string path = (dir / "cuetrackd.yaml").string();
  std::ofstream(path) << "server: {port: 0}\nhttp: {enabled: false}\nstate: {dir: none}\n"
                      << "log: {level: warn}\nfeeds:\n"
                      << feeds;
  return path;
}

const FeedStatus* feed(const DaemonStatus& s, const std::string& name) {
  for (const FeedStatus& f : s.feeds)
    if (f.name == name) return &f;
  return nullptr;
}

// Polls the daemon's status every 5 ms until `pred` holds for it (false after 30 s).
template <class Pred>
bool status_until(const Daemon& d, Pred pred) {
  for (int i = 0; i < 6000; ++i) {
    if (pred(d.status())) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(Daemon, RunsEveryFeedToItsEndAndAClientSeesAllOfThem) {
  const fs::path dir = scratch("two");
  write_mot_sequence(dir / "a", 40, 25, false);
  write_mot_sequence(dir / "b", 25, 25, false);
  Daemon::Options o;
  o.config_path = write_config(dir, "  - source: {name: a, uri: " + (dir / "a").string() + "}\n" +
                                        "  - source: {name: b, uri: " + (dir / "b").string() + "}\n");
  o.wait_for_clients = 1;  // the feeds wait for the client
  Daemon d(o);
  EXPECT_EQ(d.http_port(), 0);  // http.enabled: false
  cuetrack::testing::TestClient c(d.stream_port());
  ASSERT_TRUE(c.connected());
  std::atomic<bool> stop{false}, reload{false};
  int rc = -1;
  std::thread run([&] { rc = d.run(stop, reload); });
  std::map<std::string, int> frames, last, ends;
  while (ends.size() < 2) {
    auto line = c.read_line(std::chrono::seconds(30));
    if (!line) break;
    const auto j = nlohmann::json::parse(*line);
    const std::string src = j.value("source", "");
    if (j["type"] == "frame") {
      ++frames[src];
      last[src] = j["frame"];
    }
    if (j["type"] == "end") ends[src] = j["frames"];
  }
  run.join();
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(frames, (std::map<std::string, int>{{"a", 40}, {"b", 25}}));
  EXPECT_EQ(last, (std::map<std::string, int>{{"a", 40}, {"b", 25}}));
  EXPECT_EQ(ends, (std::map<std::string, int>{{"a", 40}, {"b", 25}}));
}

TEST(Daemon, AFailedFeedLeavesTheOthersRunningAndSetsTheExitCode) {
  const fs::path dir = scratch("failed");
  write_mot_sequence(dir / "good", 50, 25, false);  // paced: two seconds running beside the failed one
  Daemon::Options o;
  o.config_path = write_config(dir, "  - source: {name: good, uri: " + (dir / "good").string() + ", realtime: true}\n" +
                                        "  - source: {name: gone, uri: " + (dir / "gone.avi").string() + "}\n");
  Daemon d(o);
  std::atomic<bool> stop{false}, reload{false};
  int rc = -1;
  std::thread run([&] { rc = d.run(stop, reload); });
  FeedStatus good, gone;
  EXPECT_TRUE(status_until(d, [&](const DaemonStatus& s) {
    const FeedStatus *a = feed(s, "good"), *b = feed(s, "gone");
    if (!a || !b) return false;
    good = *a, gone = *b;
    return gone.state == "failed" && good.state == "running" && good.frames > 0;
  })) << "good: " << good.state << ", gone: " << gone.state;
  run.join();
  EXPECT_EQ(rc, 1);  // one feed failed; the other ended
}

TEST(Daemon, StopEndsARunningFeed) {
  const fs::path dir = scratch("stop");
  write_mot_sequence(dir / "a", 3000, 25, false);  // realtime: two minutes at 25 fps
  Daemon::Options o;
  o.config_path = write_config(dir, "  - source: {name: a, uri: " + (dir / "a").string() + ", realtime: true}\n");
  Daemon d(o);
  std::atomic<bool> stop{false}, reload{false};
  int rc = -1;
  std::thread run([&] { rc = d.run(stop, reload); });
  std::uint64_t seen = 0;
  EXPECT_TRUE(status_until(d, [&](const DaemonStatus& s) {
    const FeedStatus* f = feed(s, "a");
    seen = f ? f->frames : 0;
    return f && f->state == "running" && f->frames >= 3;
  }));
  stop = true;
  run.join();
  EXPECT_EQ(rc, 0);
  EXPECT_GE(seen, 3u);
  EXPECT_LT(seen, 3000u);
  EXPECT_TRUE(d.status().feeds.empty());  // every feed drained and gone
}

TEST(Daemon, ABadConfigIsRefusedNamingTheKey) {
  const fs::path dir = scratch("bad");
  write_mot_sequence(dir / "a", 5, 25, false);
  Daemon::Options o;
  o.config_path = write_config(dir, "  - source: {name: a, uri: " + (dir / "a").string() + "}\n" +
                                        "    tracker: {baseline: {max_age: 0}}\n");
  const std::string msg = cuetrack::testing::message_of([&] { Daemon d(o); });
  EXPECT_NE(msg.find("tracker.baseline.max_age"), std::string::npos) << msg;
}

// The daemon's own loop, its uptime and its fps gauges run on its clock: a
// fake one moves them exactly, however long the feeds took in real time.
TEST(Daemon, FpsAndUptimeRunOnTheDaemonsClock) {
  const fs::path dir = scratch("clock");
  write_mot_sequence(dir / "a", 30, 25, false);
  write_mot_sequence(dir / "long", 3000, 25, false);  // realtime: keeps the daemon running
  testing_util::FakeClock clock;
  const auto t0 = clock.now();
  Daemon::Options o;
  o.clock = &clock;
  o.config_path = write_config(dir, "  - source: {name: a, uri: " + (dir / "a").string() + "}\n" +
                                        "  - source: {name: long, uri: " + (dir / "long").string() + ", realtime: true}\n");
  Daemon d(o);
  std::atomic<bool> stop{false}, reload{false};
  int rc = -1;
  std::thread run([&] { rc = d.run(stop, reload); });
  ASSERT_TRUE(status_until(d, [&](const DaemonStatus& s) {
    const FeedStatus* f = feed(s, "a");
    return f && f->state == "ended" && f->frames == 30;
  }));
  const auto wake = clock.next_wakeup();
  ASSERT_TRUE(wake.has_value());
  EXPECT_EQ(*wake - t0, std::chrono::milliseconds(100)) << "the main loop waits on the daemon's clock";
  EXPECT_EQ(feed(d.status(), "a")->fps, 0) << "no time has passed: no rate yet";
  EXPECT_EQ(d.status().uptime_s, 0);
  clock.advance(std::chrono::seconds(2));
  const DaemonStatus s = d.status();
  EXPECT_DOUBLE_EQ(s.uptime_s, 2.0);
  EXPECT_DOUBLE_EQ(feed(s, "a")->fps, 15.0) << "30 frames over the 2 s the clock moved";
  stop = true;
  clock.advance(std::chrono::milliseconds(100));
  run.join();
  EXPECT_EQ(rc, 0);
}

}  // namespace
