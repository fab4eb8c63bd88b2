// Fuzzes `cuetrack watch` reading a daemon's stream (net/watch.h): a fake
// daemon on loopback sends the input as its whole stream and closes; the real
// run_watch connects, splits lines, validates each (validate_message),
// tracks seq gaps and prints its summaries.
//
// Contract: run_watch returns 0 or 1 and never throws, crashes or hits UB,
// whatever the daemon sends (members of the wrong type, huge numbers,
// invalid UTF-8, unterminated lines). A stream without a newline is zero
// messages and a clean close (0).
#include <sys/socket.h>
#include <netinet/in.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>

#include "net/watch.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;

namespace {
int g_listen = -1;
int g_port = 0;

// One connection: send the whole stream, FIN, then wait for the watcher to
// close first (it keeps the TIME_WAIT entry; loopback reuses those).
void serve(std::string stream) {
  // EINTR: libFuzzer's -timeout is a SIGALRM, which any thread may take.
  int fd;
  do fd = ::accept(g_listen, nullptr, nullptr);
  while (fd < 0 && errno == EINTR);
  if (fd < 0) std::abort();
  std::size_t sent = 0;
  while (sent < stream.size()) {
    const ssize_t n = ::send(fd, stream.data() + sent, stream.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the watcher stopped reading (an "end" or "error" message)
    sent += std::size_t(n);
  }
  ::shutdown(fd, SHUT_WR);
  char buf[256];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n == 0 || (n < 0 && errno != EINTR)) break;
  }
  ::close(fd);
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  g_listen = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  if (::bind(g_listen, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(g_listen, 8) != 0 ||
      ::getsockname(g_listen, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    std::abort();
  g_port = ntohs(a.sin_port);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string stream(reinterpret_cast<const char*>(data), size);
  std::thread daemon(serve, stream);
  std::ostringstream out, err;
  int rc = -1;
  try {
    rc = run_watch("127.0.0.1:" + std::to_string(g_port), out, err);
  } catch (const std::exception& e) {
    fuzz::unexpected_exception(e.what());
  }
  daemon.join();
  FUZZ_CHECK(rc == 0 || rc == 1, "run_watch returned %d", rc);
  if (stream.find('\n') == std::string::npos)
    FUZZ_CHECK(rc == 0 && out.str().find("after 0 messages") != std::string::npos,
               "a stream without a line is not a clean close: %s", err.str().c_str());
  return 0;
}
