// Fuzzes what the track server reads from a client: the token handshake
// (net/track_server.h, server.token). The input is everything one client
// sends on the Unix socket of a real TrackServer before it half-closes.
//
// Contract (docs/stream.md): the first line, up to 4096 bytes, is the
// token, plain or as {"token":"..."}, surrounding whitespace ignored. The
// right token gets the stream (here: nothing, then EOF when the client
// leaves); a wrong one, or a first line longer than 4096 bytes, gets exactly
// one valid {"seq":0,"type":"error",...} line and EOF; a client that leaves
// before sending a line gets nothing. The server must answer every client
// within 3 s (no hang) and never crash. The oracle below restates the
// documented rule independently of the server's code.
#include <stdlib.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "net/messages.h"
#include "net/track_server.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/fuzz/fuzz_socket.h"

using namespace cuetrack;

namespace {

const std::string kToken = "s3cret-token";
constexpr std::size_t kMaxAuthLine = 4096;  // documented limit of the first line
TrackServer* g_server = nullptr;
std::string g_path;

enum class Expect { Nothing, Accepted, Rejected };

Expect expected(std::string_view input) {
  const auto nl = input.find('\n');
  if (nl == std::string_view::npos) return input.size() >= kMaxAuthLine ? Expect::Rejected : Expect::Nothing;
  if (nl + 1 > kMaxAuthLine) return Expect::Rejected;
  std::string_view line = input.substr(0, nl + 1);
  const auto first = line.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return Expect::Rejected;  // an empty token
  line = line.substr(first, line.find_last_not_of(" \t\r\n") - first + 1);
  std::string token(line);
  if (line.front() == '{') {
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object()) token = j.contains("token") && j["token"].is_string() ? j["token"].get<std::string>() : "";
  }
  return token == kToken ? Expect::Accepted : Expect::Rejected;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  char dir[] = "/tmp/cuetrack_server_fuzz.XXXXXX";
  if (!mkdtemp(dir)) std::abort();
  g_path = std::string(dir) + "/stream.sock";
  static std::string s_dir = dir;
  std::atexit([] {  // the server is never destroyed (it would remove the file)
    unlink(g_path.c_str());
    rmdir(s_dir.c_str());
  });
  ServerConfig c;
  c.port = 0;
  c.token = kToken;
  c.auth_timeout_ms = 3000;
  c.unix_path = g_path;
  g_server = new TrackServer(c);  // lives for the whole run
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const Expect want = expected(input);
  const auto before = g_server->stats();
  const int fd = fuzz::connect_unix(g_path);
  FUZZ_CHECK(fd >= 0, "cannot connect to the server's Unix socket: %s", std::strerror(errno));
  const auto reply = fuzz::exchange(fd, input, std::chrono::milliseconds(3000));
  FUZZ_CHECK(reply.has_value(), "server hung: no answer and no close within 3 s");
  const auto after = g_server->stats();
  switch (want) {
    case Expect::Nothing:
    case Expect::Accepted:
      FUZZ_CHECK(reply->empty(), "expected no reply, got: %s", reply->c_str());
      if (want == Expect::Accepted)
        FUZZ_CHECK(after.clients_accepted == before.clients_accepted + 1, "right token not accepted");
      else
        FUZZ_CHECK(after.clients_accepted == before.clients_accepted, "accepted without a token line");
      break;
    case Expect::Rejected: {
      FUZZ_CHECK(!reply->empty() && reply->back() == '\n' && reply->find('\n') == reply->size() - 1,
                 "expected one error line, got: %s", reply->c_str());
      const auto verdict = validate_message(*reply);
      FUZZ_CHECK(!verdict, "invalid error line (%s): %s", verdict->c_str(), reply->c_str());
      const auto m = nlohmann::json::parse(*reply);
      FUZZ_CHECK(m["type"] == "error" && m["seq"] == 0, "not an error line: %s", reply->c_str());
      FUZZ_CHECK(after.clients_accepted == before.clients_accepted, "wrong token accepted");
      break;
    }
  }
  return 0;
}
