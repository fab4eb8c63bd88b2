// Loopback HTTP and WebSocket clients for the HTTP server tests (Boost.Beast,
// independent of the server's code). Every operation is bounded in time: a
// broken server fails a test instead of hanging it.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "tests/support/sanitizer.h"

namespace cuetrack::testing {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

struct HttpReply {
  int status = 0;  // 0: no reply (connection or timeout failure)
  std::string body;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string error;
};

inline HttpReply http_request(int port, const std::string& target, http::verb method = http::verb::get,
                              std::chrono::milliseconds timeout = std::chrono::milliseconds(3000 * testing_util::kSanitizerSlowdown)) {
  asio::io_context io;
  beast::tcp_stream stream(io);
  HttpReply out;
  http::request<http::empty_body> req{method, target, 11};
  req.set(http::field::host, "127.0.0.1");
  req.keep_alive(false);
  http::response<http::string_body> res;
  beast::flat_buffer buf;
  stream.expires_after(timeout);
  tcp::endpoint ep(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port));
  stream.async_connect(ep, [&](beast::error_code ec) {
    if (ec) {
      out.error = "connect: " + ec.message();
      return;
    }
    http::async_write(stream, req, [&](beast::error_code ec2, std::size_t) {
      if (ec2) {
        out.error = "write: " + ec2.message();
        return;
      }
      auto parser = std::make_shared<http::response_parser<http::string_body>>();
      parser->body_limit(64 * 1024 * 1024);
      if (method == http::verb::head) parser->skip(true);
      http::async_read(stream, buf, *parser, [&, parser](beast::error_code ec3, std::size_t) {
        if (ec3) {
          out.error = "read: " + ec3.message();
          return;
        }
        res = parser->release();
        out.status = static_cast<int>(res.result_int());
        out.body = res.body();
        for (const auto& f : res) {
          std::string name(f.name_string());
          for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
          out.headers[name] = std::string(f.value());
        }
      });
    });
  });
  io.run();
  return out;
}

// A viewer message: the JSON and the JPEG bytes after it.
struct ViewerMessage {
  std::string json;
  std::string jpeg;
};

inline std::optional<ViewerMessage> split_viewer_message(const std::string& m) {
  if (m.size() < 4) return std::nullopt;
  const std::uint32_t n = (std::uint32_t(std::uint8_t(m[0])) << 24) | (std::uint32_t(std::uint8_t(m[1])) << 16) |
                          (std::uint32_t(std::uint8_t(m[2])) << 8) | std::uint32_t(std::uint8_t(m[3]));
  if (4 + std::size_t(n) > m.size()) return std::nullopt;
  return ViewerMessage{m.substr(4, n), m.substr(4 + n)};
}

class WsClient {
 public:
  // rcvbuf > 0 shrinks the kernel receive buffer (a viewer that stops reading
  // then stalls the server's writes quickly).
  explicit WsClient(int port, const std::string& target = "/ws", int rcvbuf = 0) : ws_(io_) {
    auto& sock = beast::get_lowest_layer(ws_).socket();
    beast::error_code ec;
    sock.open(tcp::v4(), ec);
    if (rcvbuf > 0) sock.set_option(asio::socket_base::receive_buffer_size(rcvbuf), ec);
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(3 * testing_util::kSanitizerSlowdown));
    tcp::endpoint ep(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port));
    beast::get_lowest_layer(ws_).async_connect(ep, [&](beast::error_code e) {
      if (e) {
        error_ = "connect: " + e.message();
        return;
      }
      ws_.async_handshake(res_, "127.0.0.1:" + std::to_string(port), target, [&](beast::error_code e2) {
        if (e2) {
          error_ = "handshake: " + e2.message();
          return;
        }
        open_ = true;
      });
    });
    io_.run();
    beast::get_lowest_layer(ws_).expires_never();
  }
  bool open() const { return open_; }
  const std::string& error() const { return error_; }
  int handshake_status() const { return static_cast<int>(res_.result_int()); }

  // The next message; nullopt on close, error or timeout (the client is then
  // unusable).
  std::optional<std::string> read(std::chrono::milliseconds timeout = std::chrono::milliseconds(3000 * testing_util::kSanitizerSlowdown)) {
    if (!open_) return std::nullopt;
    std::optional<std::string> out;
    bool done = false;
    buf_.clear();
    ws_.async_read(buf_, [&](beast::error_code ec, std::size_t) {
      done = true;
      if (ec) {
        error_ = "read: " + ec.message();
        open_ = false;
        return;
      }
      out = beast::buffers_to_string(buf_.data());
    });
    io_.restart();
    io_.run_for(timeout);
    if (!done) {
      error_ = "read: timeout";
      open_ = false;
      beast::get_lowest_layer(ws_).cancel();
      io_.restart();
      io_.run_for(std::chrono::milliseconds(500));
    }
    return out;
  }

  std::optional<ViewerMessage> read_viewer(std::chrono::milliseconds timeout = std::chrono::milliseconds(3000 * testing_util::kSanitizerSlowdown)) {
    auto m = read(timeout);
    if (!m) return std::nullopt;
    return split_viewer_message(*m);
  }

  void close_socket() {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
    open_ = false;
  }

 private:
  asio::io_context io_;
  websocket::stream<beast::tcp_stream> ws_;
  websocket::response_type res_;
  beast::flat_buffer buf_;
  bool open_ = false;
  std::string error_;
};

}  // namespace cuetrack::testing
