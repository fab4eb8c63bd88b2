// The status endpoints' content, checked without networking: the Prometheus
// exposition (parsed line by line), the health rule and the sources JSON.
#include "net/http_endpoints.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "tests/net/http_fake_status.h"

namespace cuetrack {
namespace {

using testing::ParsedMetrics;
using testing::fake_status;
using testing::parse_metrics;

TEST(HttpMetrics, EveryFamilyTypedAndSamplesMatchStatus) {
  DaemonStatus st = fake_status();
  HttpServer::Stats hs;
  hs.viewers = 2;
  hs.viewer_frames_sent = 17;
  const std::string text = render_metrics(st, hs);
  ParsedMetrics m = parse_metrics(text);
  ASSERT_TRUE(m.errors.empty()) << m.errors.front();

  EXPECT_EQ(m.value("cuetrack_frames_total", {{"source", "cam1"}}), 1200);
  EXPECT_EQ(m.value("cuetrack_frames_total", {{"source", "file\"2\\x"}}), 795);
  EXPECT_EQ(m.value("cuetrack_fps", {{"source", "cam1"}}), 24.5);
  EXPECT_EQ(m.value("cuetrack_dropped_frames_total", {{"source", "cam1"}}), 7);
  EXPECT_EQ(m.value("cuetrack_source_reconnects_total", {{"source", "cam1"}}), 3);
  EXPECT_EQ(m.value("cuetrack_source_failures_total", {{"source", "cam1"}}), 4);
  EXPECT_EQ(m.value("cuetrack_source_up", {{"source", "cam1"}}), 1);
  EXPECT_EQ(m.value("cuetrack_source_up", {{"source", "file\"2\\x"}}), 0);
  EXPECT_EQ(m.value("cuetrack_feed_state", {{"source", "cam1"}, {"state", "running"}}), 1);
  EXPECT_EQ(m.value("cuetrack_feed_state", {{"source", "cam1"}, {"state", "failed"}}), 0);
  EXPECT_EQ(m.value("cuetrack_feed_state", {{"source", "file\"2\\x"}, {"state", "ended"}}), 1);
  EXPECT_EQ(m.value("cuetrack_tracks", {{"source", "cam1"}}), 5);
  EXPECT_EQ(m.value("cuetrack_last_frame", {{"source", "cam1"}}), 1200);
  EXPECT_EQ(m.value("cuetrack_last_frame_timestamp_seconds", {{"source", "cam1"}}), 1765680000.5);
  EXPECT_EQ(m.value("cuetrack_source_info", {{"source", "cam1"}, {"kind", "stream"}, {"uri", "rtsp://cam/1"}, {"live", "true"}}), 1);
  EXPECT_EQ(m.value("cuetrack_stream_clients", {}), 3);
  EXPECT_EQ(m.value("cuetrack_stream_messages_published_total", {}), 5000);
  EXPECT_EQ(m.value("cuetrack_stream_messages_dropped_total", {}), 11);
  EXPECT_EQ(m.value("cuetrack_stream_clients_disconnected_slow_total", {}), 2);
  EXPECT_EQ(m.value("cuetrack_uptime_seconds", {}), 3600.25);
  EXPECT_EQ(m.value("cuetrack_viewers", {}), 2);
  EXPECT_EQ(m.value("cuetrack_viewer_frames_sent_total", {}), 17);

  EXPECT_EQ(m.types.at("cuetrack_frames_total"), "counter");
  EXPECT_EQ(m.types.at("cuetrack_fps"), "gauge");
  EXPECT_EQ(m.types.at("cuetrack_stage_latency_seconds"), "histogram");
}

TEST(HttpMetrics, LatencyHistogramIsCumulativeAndMatchesSamples) {
  DaemonStatus st = fake_status();
  ParsedMetrics m = parse_metrics(render_metrics(st, {}));
  ASSERT_TRUE(m.errors.empty()) << m.errors.front();
  // cam1 detection: 10 samples at 3 ms, 2 at 30 ms (fake_status).
  const std::map<std::string, std::string> det{{"source", "cam1"}, {"stage", "detection"}};
  auto bucket = [&](const char* le) {
    auto l = det;
    l["le"] = le;
    return m.value("cuetrack_stage_latency_seconds_bucket", l);
  };
  EXPECT_EQ(bucket("0.001"), 0);
  EXPECT_EQ(bucket("0.0025"), 0);
  EXPECT_EQ(bucket("0.005"), 10);
  EXPECT_EQ(bucket("0.01"), 10);
  EXPECT_EQ(bucket("0.025"), 10);
  EXPECT_EQ(bucket("0.05"), 12);
  EXPECT_EQ(bucket("+Inf"), 12);
  EXPECT_EQ(m.value("cuetrack_stage_latency_seconds_count", det), 12);
  EXPECT_NEAR(m.value("cuetrack_stage_latency_seconds_sum", det), (10 * 3 + 2 * 30) / 1e3, 1e-12);

  // Every (source, stage) series: one bucket per bound plus +Inf, ascending
  // and non-decreasing, +Inf equal to _count.
  std::set<std::string> stages;
  for (const auto& s : m.samples) {
    if (s.name != "cuetrack_stage_latency_seconds_count") continue;
    stages.insert(s.labels.at("stage"));
    std::vector<double> les, counts;
    for (const auto& b : m.samples) {
      if (b.name != "cuetrack_stage_latency_seconds_bucket" || b.labels.at("source") != s.labels.at("source") ||
          b.labels.at("stage") != s.labels.at("stage"))
        continue;
      les.push_back(b.labels.at("le") == "+Inf" ? INFINITY : std::stod(b.labels.at("le")));
      counts.push_back(b.value);
    }
    ASSERT_EQ(les.size(), std::size(kLatencyBounds) + 1);
    for (std::size_t i = 1; i < les.size(); ++i) {
      EXPECT_LT(les[i - 1], les[i]);
      EXPECT_LE(counts[i - 1], counts[i]);
    }
    EXPECT_EQ(counts.back(), s.value);
  }
  EXPECT_EQ(stages, (std::set<std::string>{"capture", "detection", "features", "scoring", "association", "output",
                                           "total"}));
}

// An independent check of the format, where Prometheus' own linter is
// installed (Debian package prometheus): no errors and no lint problems.
TEST(HttpMetrics, PromtoolAcceptsTheExposition) {
  if (std::system("command -v promtool >/dev/null 2>&1") != 0) GTEST_SKIP() << "promtool not installed";
  const std::string path = ::testing::TempDir() + "cuetrack_metrics_" + std::to_string(::getpid()) + ".txt";
  {
    std::ofstream out(path);
    out << render_metrics(fake_status(), {});
  }
  const std::string cmd = "promtool check metrics < " + path + " > " + path + ".out 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(path + ".out");
  std::string report((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::remove(path.c_str());
  std::remove((path + ".out").c_str());
  EXPECT_EQ(rc, 0) << report;
  EXPECT_EQ(report, "");
}

// An independent reading of the format that runs wherever the test suite
// does: the official Python client's parser (Debian package
// python3-prometheus-client, installed by scripts/setup.sh) reads every
// family with its type, and the values and escaped label values come back
// as they were.
TEST(HttpMetrics, PrometheusClientParserReadsTheExposition) {
  if (std::system("/usr/bin/python3 -c 'import prometheus_client' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "python3-prometheus-client not installed";
  const std::string path = ::testing::TempDir() + "cuetrack_metrics_py_" + std::to_string(::getpid()) + ".txt";
  const std::string text = render_metrics(fake_status(), {});
  std::ofstream(path) << text;
  const std::string cmd = "/usr/bin/python3 " CUETRACK_SOURCE_DIR "/tests/net/prometheus_parse.py " + path + " > " +
                          path + ".json 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(path + ".json");
  const std::string out((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::remove(path.c_str());
  std::remove((path + ".json").c_str());
  ASSERT_EQ(rc, 0) << out;
  const auto fams = nlohmann::json::parse(out);
  std::map<std::string, std::string> type_of;
  std::map<std::string, double> frames;
  for (const auto& f : fams) {
    type_of[f["name"]] = f["type"];
    for (const auto& s : f["samples"])
      if (s[0] == "cuetrack_frames_total") frames[s[1]["source"]] = s[2];
  }
  // Every # TYPE line of ours is a family the parser typed the same way.
  std::istringstream lines(text);
  int typed = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("# TYPE ", 0) != 0) continue;
    std::istringstream w(line.substr(7));
    std::string name, type;
    w >> name >> type;
    if (type == "counter" && name.size() > 6 && name.compare(name.size() - 6, 6, "_total") == 0)
      name.resize(name.size() - 6);  // the client names a counter family without its _total
    EXPECT_EQ(type_of[name], type) << name;
    ++typed;
  }
  EXPECT_GT(typed, 5);
  EXPECT_EQ(type_of.size(), std::size_t(typed));
  EXPECT_EQ(frames["cam1"], 1200);
  EXPECT_EQ(frames["file\"2\\x"], 795);  // the escaped label value, read back as it was
}

TEST(HttpMetrics, LabelValuesAreEscaped) {
  EXPECT_EQ(prometheus_escape("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
  const std::string text = render_metrics(fake_status(), {});
  EXPECT_NE(text.find("cuetrack_frames_total{source=\"file\\\"2\\\\x\"} 795\n"), std::string::npos);
}

TEST(HttpHealth, HealthyWhenRunningOrEnded) {
  DaemonStatus st = fake_status();
  Health h = evaluate_health(st);
  EXPECT_TRUE(h.ok) << h.reason;
  st.feeds[1].state = "stopped";
  EXPECT_TRUE(evaluate_health(st).ok);
}

TEST(HttpHealth, UnhealthyNamesEachFeedAndReason) {
  DaemonStatus st = fake_status();
  st.feeds[0].source.state = "reconnecting";
  st.feeds[0].source.last_error = "connection refused";
  st.feeds[1].state = "failed";
  Health h = evaluate_health(st);
  EXPECT_FALSE(h.ok);
  EXPECT_EQ(h.reason, "feed \"cam1\" source is reconnecting: connection refused; feed \"file\"2\\x\" is failed");
  st = fake_status();
  st.feeds[0].state = "starting";
  EXPECT_FALSE(evaluate_health(st).ok);
  EXPECT_EQ(evaluate_health(DaemonStatus{}).reason, "no feeds");
}

TEST(HttpSources, JsonListsEveryFeed) {
  auto j = nlohmann::json::parse(render_sources_json(fake_status()));
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["name"], "cam1");
  EXPECT_EQ(j[0]["kind"], "stream");
  EXPECT_EQ(j[0]["live"], true);
  EXPECT_EQ(j[0]["state"], "running");
  EXPECT_EQ(j[0]["up"], true);
  EXPECT_EQ(j[0]["frames"], 1200);
  EXPECT_EQ(j[0]["dropped"], 7);
  EXPECT_EQ(j[0]["fps"], 24.5);
  EXPECT_EQ(j[0]["tracks"], 5);
  EXPECT_EQ(j[0]["source"]["reconnects"], 3);
  EXPECT_EQ(j[0]["latency"]["detection"]["count"], 12);
  EXPECT_NEAR(j[0]["latency"]["detection"]["p50_ms"].get<double>(), 3.0, 0.06);
  EXPECT_NEAR(j[0]["latency"]["detection"]["max_ms"].get<double>(), 30.0, 1e-9);
  EXPECT_EQ(j[1]["name"], "file\"2\\x");
  EXPECT_EQ(j[1]["state"], "ended");
  EXPECT_EQ(j[1]["up"], false);
  // Invalid UTF-8 in a name is replaced, not a crash.
  DaemonStatus st = fake_status();
  st.feeds[0].name = std::string("bad\xff");
  EXPECT_NO_THROW(nlohmann::json::parse(render_sources_json(st)));
}

}  // namespace
}  // namespace cuetrack
