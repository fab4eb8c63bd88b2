// RTSP through OpenCV's FFmpeg backend against a real GStreamer RTSP server
// on loopback (tests/tools/rtsp_server.py serving vtest.avi): frames flow,
// the server dies, the source reports "reconnecting" and backs off (on a
// fake clock the test advances), the server comes back and frames flow
// again with their numbering continued.
// Skips when GStreamer's RTSP server (or a decoder for vtest.avi) is missing.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "core/error.h"
#include "pipeline/capture/source.h"
#include "tests/support/fake_clock.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;
using Steady = std::chrono::steady_clock;

namespace {

const std::string kPython = "/usr/bin/python3";
const std::string kScript = std::string(CUETRACK_SOURCE_DIR) + "/tests/tools/rtsp_server.py";

int free_tcp_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t n = sizeof a;
  if (s < 0 || ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0 ||
      ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &n) < 0) {
    if (s >= 0) ::close(s);
    return 0;
  }
  ::close(s);
  return ntohs(a.sin_port);
}

// The helper script as a child process; its stdout is read for "READY".
class Child {
 public:
  Child(std::vector<std::string> args, const std::string& log) : log_(log) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) < 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the test
      ::dup2(fds[1], 1);
      const int err = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (err >= 0) ::dup2(err, 2);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    out_ = fds[0];
  }
  ~Child() {
    stop();
    if (out_ >= 0) ::close(out_);
  }
  // Waits for a line starting with `prefix` on stdout; false on timeout or exit.
  bool wait_for_line(const std::string& prefix, int timeout_ms) {
    const auto deadline = Steady::now() + std::chrono::milliseconds(timeout_ms);
    while (Steady::now() < deadline) {
      for (std::size_t nl; (nl = buf_.find('\n')) != std::string::npos;) {
        const std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        if (line.rfind(prefix, 0) == 0) return true;
      }
      pollfd p{out_, POLLIN, 0};
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Steady::now()).count();
      if (::poll(&p, 1, int(std::max<long long>(1, left))) <= 0) continue;
      char b[256];
      const ssize_t n = ::read(out_, b, sizeof b);
      if (n <= 0) return false;  // exited
      buf_.append(b, std::size_t(n));
    }
    return false;
  }
  // Exit status after waiting at most timeout_ms (-1 if still running, then killed).
  int wait_exit(int timeout_ms) {
    const auto deadline = Steady::now() + std::chrono::milliseconds(timeout_ms);
    while (pid_ > 0) {
      int st = 0;
      const pid_t r = ::waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      if (Steady::now() >= deadline) {
        stop();
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 150; ++i) {
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  std::string log() const {
    std::ifstream f(log_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  std::string buf_;
  std::string log_;
};

std::string log_path(const std::string& what) {
  return (std::filesystem::temp_directory_path() / ("cuetrack_rtsp_" + what + "_" + std::to_string(::getpid()) + ".log"))
      .string();
}

// Empty when the server can run here, else why not.
std::string check_server() {
  if (::access(kPython.c_str(), X_OK) != 0) return kPython + " not found";
  if (!std::filesystem::exists(kScript)) return kScript + " not found";
  Child c({kPython, kScript, "--check", "--file", CUETRACK_VTEST}, log_path("check"));
  const int rc = c.wait_exit(30000);
  if (rc == 0) return {};
  return "GStreamer RTSP server not usable (rtsp_server.py --check exit " + std::to_string(rc) + "): " + c.log();
}

const std::string& server_unavailable() {
  static const std::string why = check_server();  // once per binary
  return why;
}

std::unique_ptr<Child> start_server(int port) {
  auto c = std::make_unique<Child>(
      std::vector<std::string>{kPython, kScript, "--port", std::to_string(port), "--file", CUETRACK_VTEST},
      log_path("server"));
  if (!c->wait_for_line("READY", 15000)) {
    ADD_FAILURE() << "RTSP server did not start on port " << port << ": " << c->log();
    return nullptr;
  }
  return c;
}

bool wait_until(const std::function<bool()>& cond, int timeout_ms) {
  const auto deadline = Steady::now() + std::chrono::milliseconds(timeout_ms);
  while (Steady::now() < deadline) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return cond();
}

SourceConfig stream_config(int port) {
  SourceConfig cfg;
  cfg.uri = "rtsp://127.0.0.1:" + std::to_string(port) + "/vtest";
  cfg.reconnect_initial_ms = 100;
  cfg.reconnect_max_ms = 400;
  cfg.read_timeout_ms = 2000;
  cfg.open_timeout_ms = 5000;
  return cfg;
}

// Reads on its own thread as the pipeline does, recording frame numbers.
struct Reader {
  explicit Reader(FrameSource& s) : src(s), thread([this] { run(); }) {}
  ~Reader() { stop(); }
  void stop() {
    src.interrupt();
    if (thread.joinable()) thread.join();
  }
  void run() {
    FramePacket p;
    while (src.read(p)) {
      std::lock_guard lk(mu);
      frames.push_back(p.frame);
      sizes_ok = sizes_ok && p.width == 768 && p.height == 576 && !p.image.empty();
      if (!p.image.empty()) {
        cv::Scalar mean, sd;
        cv::meanStdDev(p.image, mean, sd);
        textured = textured && sd[0] > 10;  // a street scene, not a blank frame
      }
    }
  }
  std::size_t count() {
    std::lock_guard lk(mu);
    return frames.size();
  }
  FrameSource& src;
  std::mutex mu;
  std::vector<int> frames;
  bool sizes_ok = true, textured = true;
  std::thread thread;
};

}  // namespace

TEST(Rtsp, ReconnectsAfterTheServerRestarts) {
  if (const std::string& why = server_unavailable(); !why.empty()) GTEST_SKIP() << why;
  const int port = free_tcp_port();
  ASSERT_GT(port, 0);
  auto server = start_server(port);
  ASSERT_TRUE(server);

  testing_util::FakeClock clock;  // the reconnect backoff's: the test passes each wait
  auto src = open_source(stream_config(port), clock);
  ASSERT_TRUE(src->live());
  EXPECT_EQ(src->health().state, "streaming");
  EXPECT_NEAR(src->fps(), 10, 0.5);
  EXPECT_NE(src->describe().find("rtsp://127.0.0.1:" + std::to_string(port)), std::string::npos);

  Reader reader(*src);
  ASSERT_TRUE(wait_until([&] { return reader.count() >= 5; }, 10000)) << "no frames from the server";

  server->stop();  // the feed dies: the source waits its first backoff (100 ms) to re-open
  const auto first = clock.next_wakeup();
  ASSERT_TRUE(first) << "the source never waited to re-open; state " << src->health().state;
  EXPECT_EQ(*first - clock.now(), std::chrono::milliseconds(100));
  const SourceHealth lost = src->health();
  EXPECT_EQ(lost.state, "reconnecting");
  EXPECT_GE(lost.failures, 1u);
  EXPECT_NE(lost.last_error.find("rtsp://127.0.0.1"), std::string::npos) << lost.last_error;
  const std::size_t before = reader.count();
  clock.advance_to(*first);  // a re-open while the server is down fails: the next wait is twice as long
  const auto second = clock.next_wakeup();
  ASSERT_TRUE(second) << "state " << src->health().state;
  EXPECT_EQ(*second - clock.now(), std::chrono::milliseconds(200));
  EXPECT_EQ(src->health().failures, lost.failures + 1);
  EXPECT_EQ(reader.count(), before);

  server = start_server(port);
  ASSERT_TRUE(server);
  clock.advance_to(*second);  // the next re-open finds it
  ASSERT_TRUE(wait_until([&] { return reader.count() >= before + 5; }, 15000)) << "no frames after the restart";
  const SourceHealth back = src->health();
  EXPECT_EQ(back.state, "streaming");
  EXPECT_GE(back.reconnects, 1u);
  EXPECT_GE(back.failures, lost.failures);

  reader.stop();
  std::lock_guard lk(reader.mu);
  for (std::size_t i = 0; i < reader.frames.size(); ++i) ASSERT_EQ(reader.frames[i], int(i) + 1);
  EXPECT_TRUE(reader.sizes_ok);
  EXPECT_TRUE(reader.textured);
  EXPECT_EQ(src->health().state, "ended");
}

TEST(Rtsp, ServerDownAtStart) {
  if (const std::string& why = server_unavailable(); !why.empty()) GTEST_SKIP() << why;
  const int port = free_tcp_port();
  ASSERT_GT(port, 0);
  SourceConfig cfg = stream_config(port);
  // Reconnect off: the caller gets an InputError naming the URL.
  cfg.reconnect = false;
  const std::string m = message_of([&] { open_source(cfg); });
  EXPECT_NE(m.find(cfg.uri), std::string::npos) << m;
  // Reconnect on: the source waits for the server.
  cfg.reconnect = true;
  auto src = open_source(cfg);
  EXPECT_EQ(src->health().state, "reconnecting");
  auto server = start_server(port);
  ASSERT_TRUE(server);
  FramePacket p;
  ASSERT_TRUE(src->read(p));
  EXPECT_EQ(p.frame, 1);
  EXPECT_EQ(p.width, 768);
  EXPECT_EQ(src->health().state, "streaming");
  EXPECT_EQ(src->health().reconnects, 1u);
}
