// Load: 64 TCP clients on loopback read the real
// cuetrackd's stream for a bounded time while a paced source feeds it at a
// known rate. Every client that keeps up receives every message (contiguous
// seq from 0, every frame exactly once); a deliberately stalled client (it
// connects and never reads) is handled per the declared slow-client policy
// while the other clients' rate and the pipeline's Hz stay within 5%; the
// daemon's resident memory stays flat after warm-up.
//
// Pace: a synthetic MOTChallenge sequence (detections only, 30 fps, 40
// people a frame, written by the test) with `realtime: true`. The source
// sleeps to an absolute schedule, so the expected rate is known however busy
// the machine is; the work per frame is well under a millisecond (a few
// under sanitizers), far under the frame period.
//
// Phases (times from the first frame): warm-up 2 s, phase A 4 s (64
// readers), phase B 7 s (64 readers + the stalled client), then SIGTERM.
// Rates are measured per client as frame messages received in the window
// per second of the window, the pipeline's Hz from /metrics
// (cuetrack_frames_total over the window), RSS from /proc/PID/status every
// 200 ms.
#include <gtest/gtest.h>

#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <numeric>

#include <nlohmann/json.hpp>

#include "net/messages.h"
#include "tests/integration/process.h"
#include "tests/net/http_test_client.h"

namespace fs = std::filesystem;
using testing_util::Process;
using Clock = std::chrono::steady_clock;

namespace {

const std::string kBin = CUETRACK_BIN_DIR;
constexpr int kReaders = 64;

double secs_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// A connected, non-reading-yet TCP socket to 127.0.0.1:port; rcvbuf > 0 sets
// SO_RCVBUF before connecting (the stalled client keeps its window small).
int connect_to(int port, int rcvbuf = 0) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// One client's view of the stream. Lines are checked cheaply (the server
// writes `{"seq":N,"type":"T"` first, docs/stream.md); the first messages of
// every client also go through the full schema check.
struct Reader {
  int fd = -1;
  std::string buf;
  long next_seq = 0;
  long messages = 0;
  long first_gap_at = -1;  // seq expected when the first jump was seen
  long gap_size = 0;       // total messages missed (seq jumps)
  int last_frame = 0;
  std::vector<double> frame_times;  // receive time of each frame message, s since t0
  std::string error;                // first protocol violation
  std::string partial;              // bytes after the last newline at EOF
  bool eof = false;

  void on_line(const std::string& line, double now) {
    if (!error.empty()) return;
    if (messages < 5)
      if (auto err = cuetrack::validate_message(line)) {
        error = "schema: " + *err + " in " + line.substr(0, 200);
        return;
      }
    static const std::string kSeq = "{\"seq\":";
    if (line.compare(0, kSeq.size(), kSeq) != 0) {
      error = "line does not start with seq: " + line.substr(0, 80);
      return;
    }
    char* end = nullptr;
    const long seq = std::strtol(line.c_str() + kSeq.size(), &end, 10);
    if (seq != next_seq) {
      if (seq < next_seq) {
        error = "seq " + std::to_string(seq) + " after " + std::to_string(next_seq - 1);
        return;
      }
      if (first_gap_at < 0) first_gap_at = next_seq;
      gap_size += seq - next_seq;
    }
    next_seq = seq + 1;
    ++messages;
    if (std::string_view(end).starts_with(",\"type\":\"frame\"")) {
      const auto at = line.find("\"frame\":", std::size_t(end - line.c_str()) + 15);
      const int f = at == std::string::npos ? -1 : std::atoi(line.c_str() + at + 8);
      if (!frame_times.empty() && f != last_frame + 1 && gap_size == 0) {
        error = "frame " + std::to_string(f) + " after frame " + std::to_string(last_frame);
        return;
      }
      last_frame = f;
      frame_times.push_back(now);
    }
  }
  // Reads what is there; false at EOF or error.
  bool pump(double now) {
    char tmp[65536];
    const ssize_t n = ::recv(fd, tmp, sizeof tmp, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
      eof = true;
      partial = buf;
      return false;
    }
    if (n < 0) return true;
    buf.append(tmp, std::size_t(n));
    std::size_t start = 0, nl;
    while ((nl = buf.find('\n', start)) != std::string::npos) {
      on_line(buf.substr(start, nl - start), now);
      start = nl + 1;
    }
    buf.erase(0, start);
    return true;
  }
  int frames_in(double t0, double t1) const {
    return int(std::count_if(frame_times.begin(), frame_times.end(), [&](double t) { return t >= t0 && t < t1; }));
  }
};

long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

// A value of a /metrics sample, e.g. metric("cuetrack_frames_total{source=\"load\"}").
double metric(const std::string& text, const std::string& name) {
  const auto at = text.find("\n" + name + " ");
  if (at == std::string::npos) return -1;
  return std::atof(text.c_str() + at + name.size() + 2);
}

struct Window {
  double t0 = 0, t1 = 0;            // s since base
  double frames0 = 0, frames1 = 0;  // cuetrack_frames_total at t0, t1
  double hz() const { return (frames1 - frames0) / (t1 - t0); }
};

void run_load(const std::string& policy) {
  // A synthetic MOTChallenge sequence without images, 30 fps: 40 people
  // walking, so each frame message carries ~40 tracks (~4 KB, like
  // MOT17-04) and the run needs no shared data.
  const fs::path dir = fs::temp_directory_path() / ("cuetrack_load_" + std::to_string(getpid()) + "_" + policy);
  fs::remove_all(dir);
  fs::create_directories(dir / "seq" / "det");
  const double nominal_hz = 30;
  {
    std::ofstream(dir / "seq" / "seqinfo.ini") << "[Sequence]\nname=load\nimDir=img1\nframeRate=30\nseqLength=1800\n"
                                                  "imWidth=1920\nimHeight=1080\nimExt=.jpg\n";
    std::ofstream det(dir / "seq" / "det" / "det.txt");
    for (int f = 1; f <= 1800; ++f)
      for (int k = 0; k < 40; ++k) {
        const double x = 20 + (k % 10) * 180 + 40 * std::sin(f * 0.01 + k), y = 80 + (k / 10) * 240 + (f % 200) * 0.3;
        det << f << ",-1," << x << "," << y << ",40,100,0.9,-1,-1,-1\n";
      }
  }
  const std::string name = "load";
  const std::string source = "source: {name: load, uri: " + (dir / "seq").string() + ", realtime: true}\n";
  const double kWarmup = 2, kPhaseA = 4, kPhaseB = 7;
  // The queue holds 3 s of stream: a reader the scheduler delays for a
  // moment is not cut off, the stalled one hits the policy within phase B.
  const int queue = int(3 * nominal_hz);

  const std::string cfg = (dir / "c.yaml").string();
  std::ofstream(cfg) << source << "server: {host: 127.0.0.1, port: 0, max_clients: " << kReaders + 8
                     << ", client_queue: " << queue << ", slow_client_policy: " << policy
                     << ", send_buffer_bytes: 16384}\nhttp: {port: 0}\n";
  Process d({kBin + "/cuetrackd", "--config", cfg, "--wait-for-clients", std::to_string(kReaders)},
            (dir / "o").string(), (dir / "e").string());
  ASSERT_TRUE(d.started());
  const int port = testing_util::port_from_log(d, 30);
  ASSERT_GT(port, 0) << d.err();
  const int http_port = testing_util::port_logged(d, testing_util::kHttpPortLine, 30);
  ASSERT_GT(http_port, 0) << d.err();
  auto frames_total = [&] {
    auto r = cuetrack::testing::http_request(http_port, "/metrics");
    return r.status == 200 ? metric("\n" + r.body, "cuetrack_frames_total{source=\"" + name + "\"}") : -1.0;
  };
  auto metrics = [&] { return "\n" + cuetrack::testing::http_request(http_port, "/metrics").body; };

  std::vector<Reader> readers(kReaders + 1);  // the last one is the stalled client
  for (int i = 0; i < kReaders; ++i) {
    readers[i].fd = connect_to(port);
    ASSERT_GE(readers[i].fd, 0) << "client " << i;
  }
  Reader& stalled = readers[kReaders];

  // One thread reads every reader (and the stalled client once it may read).
  std::atomic<bool> stop{false}, stalled_reads{false};
  std::atomic<int> open_readers{kReaders};
  std::mutex mu;  // guards readers while the main thread looks at them
  // Times are seconds since `base`; `first` is when the first message came.
  const Clock::time_point base = Clock::now();
  std::atomic<double> first{-1};
  std::thread io([&] {
    std::vector<pollfd> pfds;
    std::vector<int> idx;
    while (!stop.load()) {
      pfds.clear();
      idx.clear();
      {
        std::lock_guard lk(mu);
        for (int i = 0; i <= kReaders; ++i) {
          if (readers[i].fd < 0 || readers[i].eof) continue;
          if (i == kReaders && !stalled_reads.load()) continue;
          pfds.push_back({readers[i].fd, POLLIN, 0});
          idx.push_back(i);
        }
      }
      if (pfds.empty()) break;
      if (::poll(pfds.data(), pfds.size(), 100) <= 0) continue;
      std::lock_guard lk(mu);
      const double now = secs_since(base);
      if (first.load() < 0) first = now;
      for (std::size_t k = 0; k < pfds.size(); ++k)
        if (pfds[k].revents & (POLLIN | POLLHUP | POLLERR))
          if (!readers[idx[k]].pump(now) && idx[k] < kReaders) --open_readers;
    }
  });
  struct Joiner {
    std::thread& t;
    std::atomic<bool>& stop;
    ~Joiner() {
      stop = true;
      if (t.joinable()) t.join();
    }
  } joiner{io, stop};

  // RSS sampled every 200 ms until `until` s after the first message.
  std::vector<std::pair<double, long>> rss;
  auto sample_until = [&](pid_t pid, double until) {
    while (secs_since(base) < first.load() + until) {
      rss.emplace_back(secs_since(base), rss_kib(pid));
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  };
  const auto wait_start = Clock::now();
  while (first.load() < 0 && secs_since(wait_start) < 30) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_GE(first.load(), 0) << "no frame within 30 s of 64 clients connecting\n" << d.err();
  const pid_t pid = d.pid();
  ASSERT_GT(pid, 0);

  sample_until(pid, kWarmup);
  Window a, b;
  a.t0 = secs_since(base), a.frames0 = frames_total();
  sample_until(pid, kWarmup + kPhaseA);
  a.t1 = secs_since(base), a.frames1 = frames_total();

  // Phase B: the stalled client connects and never reads.
  const int stalled_fd = connect_to(port, 4096);
  ASSERT_GE(stalled_fd, 0);
  {
    std::lock_guard lk(mu);
    stalled.fd = stalled_fd;
  }
  b.t0 = secs_since(base), b.frames0 = frames_total();
  sample_until(pid, kWarmup + kPhaseA + kPhaseB);
  b.t1 = secs_since(base), b.frames1 = frames_total();
  const std::string m_end = metrics();

  // Now the stalled client reads what it was given; then the daemon stops
  // (it flushes every queue before closing) and every reader sees EOF.
  stalled_reads = true;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  d.signal(SIGTERM);
  auto rc = d.wait(30);
  ASSERT_TRUE(rc.has_value()) << "daemon did not exit on SIGTERM";
  EXPECT_EQ(*rc, 0) << d.err();
  const auto eof_wait = Clock::now();
  while (open_readers.load() > 0 && secs_since(eof_wait) < 15) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  stop = true;
  io.join();

  // --- Every reader kept up and got every message.
  const int frames_done = readers[0].last_frame;
  std::printf("[ load ] policy %s, nominal %.1f Hz, %d readers, %d frames each\n", policy.c_str(), nominal_hz,
              kReaders, frames_done);
  EXPECT_GT(frames_done, int(0.8 * nominal_hz * (kWarmup + kPhaseA + kPhaseB)));
  double min_ra = 1e9, max_ra = 0, min_rb = 1e9, max_rb = 0, worst_change = 0;
  for (int i = 0; i < kReaders; ++i) {
    const Reader& r = readers[i];
    ASSERT_EQ(r.error, "") << "client " << i;
    EXPECT_TRUE(r.eof) << "client " << i << " still open after the daemon exited";
    EXPECT_EQ(r.gap_size, 0) << "client " << i << " missed messages";
    EXPECT_EQ(r.partial, "") << "client " << i << " got a partial line";
    EXPECT_EQ(r.last_frame, frames_done) << "client " << i;
    EXPECT_EQ(long(r.frame_times.size()), long(frames_done)) << "client " << i;
    const double ra = r.frames_in(a.t0, a.t1) / (a.t1 - a.t0), rb = r.frames_in(b.t0, b.t1) / (b.t1 - b.t0);
    min_ra = std::min(min_ra, ra), max_ra = std::max(max_ra, ra);
    min_rb = std::min(min_rb, rb), max_rb = std::max(max_rb, rb);
    worst_change = std::max(worst_change, std::abs(rb - ra) / ra);
    EXPECT_NEAR(ra, nominal_hz, 0.05 * nominal_hz) << "client " << i << " phase A";
    EXPECT_NEAR(rb, nominal_hz, 0.05 * nominal_hz) << "client " << i << " phase B (stalled client connected)";
    EXPECT_LE(std::abs(rb - ra), 0.05 * ra) << "client " << i;
  }
  std::printf("[ load ] client rate Hz: phase A %.2f..%.2f, phase B (stalled client) %.2f..%.2f, worst change %.1f%%\n",
              min_ra, max_ra, min_rb, max_rb, 100 * worst_change);
  std::printf("[ load ] pipeline Hz (/metrics frames_total): phase A %.2f, phase B %.2f\n", a.hz(), b.hz());
  EXPECT_NEAR(a.hz(), nominal_hz, 0.05 * nominal_hz);
  EXPECT_NEAR(b.hz(), nominal_hz, 0.05 * nominal_hz);
  EXPECT_LE(std::abs(b.hz() - a.hz()), 0.05 * a.hz());

  // --- The stalled client, per the declared policy.
  EXPECT_EQ(stalled.error, "");
  EXPECT_EQ(stalled.first_gap_at < 0 ? 0 : 1, policy == "drop_oldest" ? 1 : 0);
  std::printf("[ load ] stalled client: %ld messages received, %ld missed (seq gaps), %s\n", stalled.messages,
              stalled.gap_size, stalled.eof ? "closed" : "open");
  if (policy == "disconnect") {
    // A clean gap-free prefix of the stream (maybe ending in a partial
    // line), then EOF, long before the end.
    EXPECT_EQ(metric(m_end, "cuetrack_stream_clients_disconnected_slow_total"), 1) << m_end;
    EXPECT_EQ(metric(m_end, "cuetrack_stream_messages_dropped_total"), 0);
    EXPECT_EQ(metric(m_end, "cuetrack_stream_clients"), kReaders);
    EXPECT_TRUE(stalled.eof);
    EXPECT_TRUE(stalled.messages > 0 || !stalled.partial.empty()) << "it got the start of the stream";
    EXPECT_LT(stalled.last_frame, frames_done - int(nominal_hz));
  } else {
    // Still connected at the end of phase B, with the newest messages and
    // a seq jump for what it missed.
    EXPECT_EQ(metric(m_end, "cuetrack_stream_clients_disconnected_slow_total"), 0) << m_end;
    EXPECT_GT(metric(m_end, "cuetrack_stream_messages_dropped_total"), 0);
    EXPECT_EQ(metric(m_end, "cuetrack_stream_clients"), kReaders + 1);
    EXPECT_GT(stalled.gap_size, 0);
    EXPECT_EQ(stalled.last_frame, frames_done) << "it got the newest messages after it started reading";
  }

  // --- Resident memory after warm-up. Bound: the growth from the first to
  // the last second of the post-warm-up samples is under 4 MiB, while about
  // nominal_hz * 11 s * 65 clients messages (tens of MB) go through.
  std::vector<long> after;
  for (const auto& [t, kib] : rss)
    if (t >= first.load() + kWarmup && kib > 0) after.push_back(kib);
  ASSERT_GE(after.size(), 20u);
  auto mean = [](auto b, auto e) { return double(std::accumulate(b, e, 0L)) / double(e - b); };
  const double rss0 = mean(after.begin(), after.begin() + 5), rss1 = mean(after.end() - 5, after.end());
  const long lo = *std::min_element(after.begin(), after.end()), hi = *std::max_element(after.begin(), after.end());
  std::printf("[ load ] daemon RSS after warm-up: %.1f MiB -> %.1f MiB (min %.1f, max %.1f, %zu samples)\n",
              rss0 / 1024, rss1 / 1024, lo / 1024.0, hi / 1024.0, after.size());
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // Sanitizers keep freed memory in quarantine and grow shadow memory: RSS
  // says nothing about leaks there (ASan's leak checker does).
  (void)rss0, (void)rss1;
#else
  EXPECT_LT(rss1 - rss0, 4 * 1024) << "RSS grew by " << (rss1 - rss0) / 1024 << " MiB after warm-up";
#endif
  for (auto& r : readers)
    if (r.fd >= 0) ::close(r.fd);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace

TEST(Load, SixtyFourClientsAndAStalledOneDisconnected) { run_load("disconnect"); }
TEST(Load, SixtyFourClientsAndAStalledOneDropOldest) { run_load("drop_oldest"); }
