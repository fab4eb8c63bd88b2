// Test helpers: run the built binaries as a user would, and talk TCP.
#pragma once

#include <fcntl.h>
#include <netinet/in.h>
#include <arpa/inet.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace testing_util {

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A child process whose stdout and stderr go to files.
class Process {
 public:
  Process(const std::vector<std::string>& argv, const std::string& out_path, const std::string& err_path)
      : out_(out_path), err_(err_path) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Process() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  // Exit code, or -signal; nullopt on timeout.
  std::optional<int> wait(double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      int st = 0;
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return std::nullopt;
  }
  void signal(int sig) { kill(pid_, sig); }
  std::string out() const { return read_file(out_); }
  std::string err() const { return read_file(err_); }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  std::string out_, err_;
};

// Runs to completion; returns the exit code (or -1 on timeout).
inline int run(const std::vector<std::string>& argv, std::string* out = nullptr, std::string* err = nullptr,
               double timeout_s = 120) {
  static int n = 0;
  const std::string base = "/tmp/cuetrack_test_" + std::to_string(getpid()) + "_" + std::to_string(n++);
  Process p(argv, base + ".out", base + ".err");
  auto rc = p.wait(timeout_s);
  if (out) *out = p.out();
  if (err) *err = p.err();
  std::remove((base + ".out").c_str());
  std::remove((base + ".err").c_str());
  return rc.value_or(-1);
}

// A blocking line reader over a TCP connection to 127.0.0.1:port.
class LineClient {
 public:
  explicit LineClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(uint16_t(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~LineClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool connected() const { return fd_ >= 0; }
  // Next line without '\n'; nullopt at EOF or after timeout.
  std::optional<std::string> next(double timeout_s = 30) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (true) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return line;
      }
      const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
      if (left <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, left) <= 0) return std::nullopt;
      char tmp[65536];
      const ssize_t n = ::recv(fd_, tmp, sizeof tmp, 0);
      if (n <= 0) return std::nullopt;
      buf_.append(tmp, std::size_t(n));
    }
  }

 private:
  int fd_ = -1;
  std::string buf_;
};

// Polls `pred` every 20 ms until it holds or `timeout_s` passes (real
// time: the process under test is real); returns whether it held.
template <class Pred>
bool eventually(Pred pred, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

// The port (the first group of `pattern`) a process logged on stderr, or -1
// when it logged none within timeout_s.
inline int port_logged(Process& p, const std::string& pattern, double timeout_s) {
  const std::regex re(pattern);
  std::smatch m;
  std::string err;
  return eventually([&] { return std::regex_search(err = p.err(), m, re); }, timeout_s) ? std::stoi(m[1].str()) : -1;
}

inline constexpr const char* kStreamPortLine = "serving tracks on [^ ]+:([0-9]+)";
inline constexpr const char* kHttpPortLine = "http: metrics, health and viewer on http://[^:]+:([0-9]+)/";

// The stream port a cuetrackd started with `server.port: 0` logged
// ("serving tracks on HOST:PORT"), or -1 after timeout_s.
inline int port_from_log(Process& p, double timeout_s) { return port_logged(p, kStreamPortLine, timeout_s); }

}  // namespace testing_util
