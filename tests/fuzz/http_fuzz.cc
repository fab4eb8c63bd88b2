// Fuzzes the HTTP port's request handling (net/http_server.h): request
// line, headers, query strings, percent-encoded paths, WebSocket upgrades.
// The input is everything one client sends to a real HttpServer on
// loopback (with a fixed DaemonStatus and two viewer feeds) before it
// half-closes.
//
// Contract (docs/http.md): the server answers every connection within 5 s
// and then closes it (no hang); whatever it writes starts with a well-formed
// "HTTP/1.1 NNN" status line whose code is one docs/http.md lists (101
// upgrade, 200, 400 malformed, 404, 405, 413/431 over the limits, 426) --
// never 500 (the status endpoints cannot fail on a valid status) -- and it
// never crashes.
#include <cctype>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "net/http_server.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/fuzz_socket.h"
#include "tests/net/http_fake_status.h"

using namespace cuetrack;

namespace {
HttpServer* g_server = nullptr;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  HttpConfig c;
  c.port = 0;
  c.max_clients = 64;
  g_server = new HttpServer(c, [] { return testing::fake_status(); });  // lives for the whole run
  g_server->viewer_sink("cam1");
  g_server->viewer_sink("file\"2\\x");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const int fd = fuzz::connect_tcp(g_server->port());
  FUZZ_CHECK(fd >= 0, "cannot connect to the HTTP server: %s", std::strerror(errno));
  const auto reply = fuzz::exchange(fd, input, std::chrono::milliseconds(5000));
  FUZZ_CHECK(reply.has_value(), "server hung: no close within 5 s");
  if (reply->empty()) return 0;  // nothing (or only whitespace) was a request
  const std::string_view r = *reply;
  FUZZ_CHECK(r.size() >= 12 && r.substr(0, 9) == "HTTP/1.1 " && std::isdigit((unsigned char)r[9]) &&
                 std::isdigit((unsigned char)r[10]) && std::isdigit((unsigned char)r[11]),
             "malformed status line: %.80s", reply->c_str());
  const std::string_view code = r.substr(9, 3);
  bool documented = false;
  for (const char* c : {"101", "200", "400", "404", "405", "413", "426", "431"}) documented |= code == c;
  FUZZ_CHECK(documented, "undocumented status: %.300s", reply->c_str());
  return 0;
}
