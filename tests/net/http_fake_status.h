// A fixed DaemonStatus for the HTTP tests, and a small parser of the
// Prometheus text format that reports any line it cannot read.
#pragma once

#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "net/status.h"

namespace cuetrack::testing {

inline DaemonStatus fake_status() {
  DaemonStatus st;
  FeedStatus a;
  a.name = "cam1";
  a.uri = "rtsp://cam/1";
  a.kind = "stream";
  a.live = true;
  a.state = "running";
  a.source.state = "streaming";
  a.source.reconnects = 3;
  a.source.failures = 4;
  a.frames = 1200;
  a.dropped = 7;
  a.fps = 24.5;
  a.tracks = 5;
  a.last_frame = 1200;
  a.last_frame_unix_ns = 1765680000500000000;
  for (int i = 0; i < 10; ++i) a.latency.stage[1].add(3.0);
  for (int i = 0; i < 2; ++i) a.latency.stage[1].add(30.0);
  a.latency.total.add(40.0);
  FeedStatus b;
  b.name = "file\"2\\x";
  b.uri = "/data/x.avi";
  b.kind = "video";
  b.state = "ended";
  b.source.state = "ended";
  b.frames = 795;
  b.last_frame = 795;
  st.feeds = {a, b};
  st.stream_clients = 3;
  st.stream.messages_published = 5000;
  st.stream.messages_dropped = 11;
  st.stream.clients_accepted = 9;
  st.stream.clients_disconnected_slow = 2;
  st.uptime_s = 3600.25;
  return st;
}

struct MetricSample {
  std::string name;
  std::map<std::string, std::string> labels;
  double value = 0;
};

struct ParsedMetrics {
  std::vector<MetricSample> samples;
  std::map<std::string, std::string> types;  // family -> type
  std::vector<std::string> errors;
  // The value of the one sample with exactly these labels; NaN when absent.
  double value(const std::string& name, const std::map<std::string, std::string>& labels) const {
    for (const auto& s : samples)
      if (s.name == name && s.labels == labels) return s.value;
    return std::nan("");
  }
};

// Text format 0.0.4: `# HELP name text`, `# TYPE name type`, and
// `name{k="v",...} value` with \\, \" and \n escapes in label values. Checks
// that every sample belongs to a family TYPE'd before it.
inline ParsedMetrics parse_metrics(const std::string& text) {
  ParsedMetrics m;
  std::istringstream in(text);
  std::string line;
  int no = 0;
  auto fail = [&](const std::string& why) { m.errors.push_back("line " + std::to_string(no) + ": " + why + ": " + line); };
  while (std::getline(in, line)) {
    ++no;
    if (line.empty()) continue;
    if (line[0] == '#') {
      std::istringstream ls(line);
      std::string hash, kind, name, type;
      ls >> hash >> kind >> name;
      if (kind == "TYPE") {
        ls >> type;
        if (type != "counter" && type != "gauge" && type != "histogram") fail("bad type");
        if (m.types.count(name)) fail("family typed twice");
        m.types[name] = type;
      } else if (kind != "HELP") {
        fail("unknown comment");
      }
      continue;
    }
    MetricSample s;
    std::size_t i = 0;
    while (i < line.size() && (std::isalnum(static_cast<unsigned char>(line[i])) || line[i] == '_' || line[i] == ':')) ++i;
    s.name = line.substr(0, i);
    if (s.name.empty()) {
      fail("no name");
      continue;
    }
    bool ok = true;
    if (i < line.size() && line[i] == '{') {
      ++i;
      while (ok && i < line.size() && line[i] != '}') {
        std::size_t eq = line.find('=', i);
        if (eq == std::string::npos || eq + 1 >= line.size() || line[eq + 1] != '"') {
          ok = false;
          break;
        }
        std::string key = line.substr(i, eq - i), val;
        std::size_t j = eq + 2;
        for (; j < line.size() && line[j] != '"'; ++j) {
          if (line[j] == '\\' && j + 1 < line.size()) {
            ++j;
            val += line[j] == 'n' ? '\n' : line[j];
          } else {
            val += line[j];
          }
        }
        if (j >= line.size()) {
          ok = false;
          break;
        }
        s.labels[key] = val;
        i = j + 1;
        if (i < line.size() && line[i] == ',') ++i;
      }
      if (!ok || i >= line.size()) {
        fail("bad labels");
        continue;
      }
      ++i;  // '}'
    }
    if (i >= line.size() || line[i] != ' ') {
      fail("no value");
      continue;
    }
    std::string v = line.substr(i + 1);
    char* end = nullptr;
    if (v == "+Inf") s.value = INFINITY;
    else s.value = std::strtod(v.c_str(), &end);
    if (v != "+Inf" && (end == v.c_str() || *end != '\0')) {
      fail("bad value");
      continue;
    }
    std::string family = s.name;
    for (const char* suffix : {"_bucket", "_sum", "_count"}) {
      const std::string sf = suffix;
      if (!m.types.count(family) && family.size() > sf.size() && family.ends_with(sf)) {
        std::string base = family.substr(0, family.size() - sf.size());
        if (m.types.count(base) && m.types[base] == "histogram") family = base;
      }
    }
    if (!m.types.count(family)) fail("sample before its # TYPE");
    m.samples.push_back(std::move(s));
  }
  return m;
}

}  // namespace cuetrack::testing
