// Blocking POSIX client exchanges for the network fuzz targets: connect,
// send the fuzz input, half-close, and read everything the server answers
// until it closes. Plain sockets (no Asio), so the fuzzer's side stays
// independent of the code under test.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>

namespace cuetrack::fuzz {

// Connects to 127.0.0.1:port from a new loopback source address each time
// (127.0.0.2, .3, ... of 127/8): the client half-closes first, so each
// connection leaves a TIME_WAIT entry on its side, and a single source
// address would run out of ephemeral ports after some thousand inputs.
// connect(), finishing a connect that a signal interrupted (libFuzzer's
// -timeout uses SIGALRM): the connection then completes in the background.
inline bool connect_fd(int fd, const sockaddr* a, socklen_t len) {
  if (::connect(fd, a, len) == 0) return true;
  if (errno != EINTR && errno != EINPROGRESS) return false;
  pollfd p{fd, POLLOUT, 0};
  while (::poll(&p, 1, 5000) < 0)
    if (errno != EINTR) return false;
  int err = 0;
  socklen_t n = sizeof err;
  if (::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &n) != 0) return false;
  errno = err;
  return err == 0;
}

inline int connect_tcp(int port) {
  static std::uint32_t next = 0;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  std::uint32_t host;
  do host = 0x7f000002u + (next++ % 0x00fffff0u);
  while ((host & 0xff) == 0 || (host & 0xff) == 0xff);
  sockaddr_in src{};
  src.sin_family = AF_INET;
  src.sin_addr.s_addr = htonl(host);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    return -1;
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (!connect_fd(fd, reinterpret_cast<sockaddr*>(&a), sizeof a)) {
    const int e = errno;
    ::close(fd);
    errno = e;
    return -1;
  }
  return fd;
}

inline int connect_unix(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  if (!connect_fd(fd, reinterpret_cast<sockaddr*>(&a), sizeof a)) {
    const int e = errno;
    ::close(fd);
    errno = e;
    return -1;
  }
  return fd;
}

// Sends `input` (the server may close early: that is an answer too), shuts
// the write side, and collects what the server sends until EOF. nullopt
// when the server neither closes nor answers within `timeout` (a hang).
// The socket is closed with SO_LINGER 0 (an RST when the server has not
// closed yet).
inline std::optional<std::string> exchange(int fd, std::string_view input, std::chrono::milliseconds timeout) {
  std::size_t sent = 0;
  while (sent < input.size()) {
    const ssize_t n = ::send(fd, input.data() + sent, input.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // closed by the server mid-request
    sent += std::size_t(n);
  }
  ::shutdown(fd, SHUT_WR);
  std::string reply;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  bool closed = false;
  while (!closed) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, int(left.count())) <= 0) continue;
    char buf[8192];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n > 0)
      reply.append(buf, std::size_t(n));
    else
      closed = true;  // EOF or reset
  }
  linger l{1, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_LINGER, &l, sizeof l);
  ::close(fd);
  if (!closed) return std::nullopt;
  return reply;
}

}  // namespace cuetrack::fuzz
