#include "net/watch.h"

#include <cstdio>
#include <istream>
#include <optional>
#include <ostream>

// Boost 1.74 asio/awaitable.hpp uses std::exchange without <utility> (C++20).
#include <utility>
#include <boost/asio.hpp>
#include <sys/un.h>
#include <nlohmann/json.hpp>

#include "net/messages.h"

namespace cuetrack {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using boost::system::error_code;
using nlohmann::json;

constexpr auto kConnectTimeout = std::chrono::seconds(5);
// A longer line is not a track stream; refuse it rather than grow forever.
constexpr std::size_t kMaxLine = 16u << 20;

struct HostPort {
  std::string host;
  std::string port;
};

// "host:port", "[v6]:port", ":port". The port must be 1..65535.
std::optional<HostPort> parse_host_port(const std::string& s) {
  HostPort hp;
  std::string rest;
  if (!s.empty() && s[0] == '[') {
    auto close = s.find(']');
    if (close == std::string::npos || close + 1 >= s.size() || s[close + 1] != ':') return std::nullopt;
    hp.host = s.substr(1, close - 1);
    rest = s.substr(close + 2);
    if (hp.host.empty()) return std::nullopt;
  } else {
    auto colon = s.rfind(':');
    if (colon == std::string::npos) return std::nullopt;
    hp.host = s.substr(0, colon);
    rest = s.substr(colon + 1);
    if (hp.host.find(':') != std::string::npos) return std::nullopt;  // bare IPv6 needs [...]
    if (hp.host.empty()) hp.host = "127.0.0.1";
  }
  if (rest.empty() || rest.size() > 5 || rest.find_first_not_of("0123456789") != std::string::npos)
    return std::nullopt;
  int port = std::stoi(rest);
  if (port < 1 || port > 65535) return std::nullopt;
  hp.port = std::to_string(port);
  return hp;
}

// Resolves and connects within kConnectTimeout; returns the error, if any.
error_code connect_with_timeout(asio::io_context& io, tcp::socket& sock, const HostPort& hp) {
  tcp::resolver resolver(io);
  error_code ec;
  auto endpoints = resolver.resolve(hp.host, hp.port, tcp::resolver::numeric_service, ec);
  if (ec) return ec;
  error_code result = asio::error::timed_out;
  bool done = false;
  asio::async_connect(sock, endpoints, [&](error_code e, const tcp::endpoint&) {
    result = e;
    done = true;
  });
  io.run_for(kConnectTimeout);
  if (!done) {
    error_code ignored;
    sock.close(ignored);
    io.restart();
    io.run();  // lets the aborted handler complete before `result` goes out of scope
    return asio::error::timed_out;
  }
  io.restart();
  return result;
}

// An integer member as the summary prints it; "?" when absent or not an
// integer (validate_message has already warned). Never get<long>() on a
// number of unknown kind: a float such as 1e300 converted to long is UB.
std::string int_text(const json& m, const char* key) {
  auto it = m.find(key);
  return it != m.end() && it->is_number_integer() ? it->dump() : "?";
}

std::string fmt_ms(double ms) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", ms);
  return buf;
}

// Reads and prints the stream until it ends (see run_watch).
template <class Socket>
int watch_stream(Socket& sock, const std::string& address, std::ostream& out, std::ostream& err,
                 long max_messages) {
  asio::streambuf buf(kMaxLine);
  std::istream in(&buf);
  std::string line;
  long count = 0;
  std::uint64_t expected_seq = 0;
  bool have_seq = false;
  while (max_messages < 0 || count < max_messages) {
    error_code ec;
    asio::read_until(sock, buf, '\n', ec);
    if (ec == asio::error::eof) {
      // An unterminated last line (a slow client cut off mid-message) is not
      // a message; say so rather than parse half of it.
      if (buf.size() > 0) err << "warning: connection closed in the middle of a message\n";
      out << "connection closed by server after " << count << " messages\n";
      out.flush();
      return 0;
    }
    if (ec == asio::error::not_found) {
      err << "line " << count + 1 << " is longer than " << (kMaxLine >> 20) << " MiB; not a track stream\n";
      return 1;
    }
    if (ec) {
      err << "connection to " << address << " lost: " << ec.message() << "\n";
      return 1;
    }
    std::getline(in, line);
    ++count;
    if (!line.empty() && line.back() == '\r') line.pop_back();

    if (auto violation = validate_message(line)) {
      err << "warning: message " << count << ": " << *violation << "\n";
    }
    json m = json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (m.is_discarded() || !m.is_object()) continue;

    // Seq: contiguous from 0 unless the server dropped messages for us.
    auto seq = m.find("seq");
    if (seq != m.end() && seq->is_number_unsigned()) {
      std::uint64_t s = seq->get<std::uint64_t>();
      if (!have_seq && s != 0) {
        err << "warning: seq gap: stream starts at seq " << s << ", expected 0\n";
      } else if (have_seq && s > expected_seq) {
        err << "warning: seq gap: expected " << expected_seq << ", got " << s << " ("
            << s - expected_seq << " messages missed)\n";
      } else if (have_seq && s < expected_seq) {
        err << "warning: seq went backwards: expected " << expected_seq << ", got " << s << "\n";
      }
      have_seq = true;
      expected_seq = s + 1;
    }

    // Summaries read only members of the right kind (int_text, is_string
    // checks), so a partially invalid message (already warned about) neither
    // throws nor converts out of range.
    auto type_it = m.find("type");
    const std::string type = type_it != m.end() && type_it->is_string() ? type_it->get<std::string>() : "";
    try {
      if (type == "frame") {
        const json& tracks = m.contains("tracks") && m["tracks"].is_array() ? m["tracks"] : json::array();
        double total = 0;
        if (m.contains("latency_ms") && m["latency_ms"].is_object())
          total = m["latency_ms"].value("total", 0.0);
        out << "frame " << int_text(m, "frame") << "  tracks " << tracks.size() << "  latency "
            << fmt_ms(total) << " ms  ids";
        for (const json& t : tracks)
          if (t.is_object() && t.contains("id") && t["id"].is_number_integer()) out << ' ' << t["id"].dump();
        out << "\n";
      } else if (type == "track_end") {
        const std::string length = int_text(m, "length");
        out << "track " << int_text(m, "id") << " ended (frames " << int_text(m, "first_frame") << "-"
            << int_text(m, "last_frame") << ", " << length << (length == "1" ? " frame)\n" : " frames)\n");
      } else if (type == "end") {
        out << "end of stream (" << m.value("source", std::string()) << ", " << int_text(m, "frames")
            << " frames)\n";
        out.flush();
        return 0;
      } else if (type == "error") {
        err << "server error: " << m.value("message", std::string()) << "\n";
        return 1;
      }
    } catch (const json::exception&) {
      // A member of the wrong type; validate_message has already said which.
    }
    out.flush();
  }
  return 0;
}

}  // namespace

int run_watch(const std::string& address, std::ostream& out, std::ostream& err, long max_messages,
              const std::string& token) {
  if (token.find_first_of("\r\n") != std::string::npos) {
    err << "the token must be a single line\n";
    return 1;
  }
  asio::io_context io;
  const std::string line = token.empty() ? std::string() : token + "\n";
  if (address.rfind("unix:", 0) == 0) {
    const std::string path = address.substr(5);
    if (path.empty() || path.size() >= sizeof(sockaddr_un::sun_path)) {
      err << "malformed address '" << address << "': expected unix:PATH (e.g. unix:/run/cuetrack/stream.sock)\n";
      return 1;
    }
    asio::local::stream_protocol::socket sock(io);
    error_code ec;
    sock.connect(asio::local::stream_protocol::endpoint(path), ec);
    if (!ec && !line.empty()) asio::write(sock, asio::buffer(line), ec);
    if (ec) {
      err << "cannot connect to " << address << ": " << ec.message() << "\n";
      return 1;
    }
    return watch_stream(sock, address, out, err, max_messages);
  }
  auto hp = parse_host_port(address);
  if (!hp) {
    err << "malformed address '" << address
        << "': expected HOST:PORT (e.g. 127.0.0.1:7878) or unix:PATH\n";
    return 1;
  }
  tcp::socket sock(io);
  error_code ec = connect_with_timeout(io, sock, *hp);
  if (!ec && !line.empty()) asio::write(sock, asio::buffer(line), ec);
  if (ec) {
    err << "cannot connect to " << address << ": " << ec.message() << "\n";
    return 1;
  }
  return watch_stream(sock, address, out, err, max_messages);
}

}  // namespace cuetrack
