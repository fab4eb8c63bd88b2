#include "net/http_server.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <deque>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

// Boost 1.74 asio/awaitable.hpp uses std::exchange without <utility> (C++20).
#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "core/clock.h"
#include "core/error.h"
#include "net/asio_listen.h"
#include "net/http_assets.h"
#include "net/http_endpoints.h"
#include "net/jpeg_encoder.h"
#include "net/viewer_sink.h"

namespace cuetrack {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using boost::system::error_code;
constexpr auto kRequestTimeout = std::chrono::seconds(15);
constexpr std::size_t kHeaderLimit = 16 * 1024;
constexpr std::size_t kBodyLimit = 64 * 1024;
constexpr const char* kServerName = "cuetrack";

// State that outlives the server's Impl: sessions are owned by their pending
// handlers, which the io_context may destroy after the rest of Impl is gone,
// so what their destructors touch lives here.
struct Counters {
  std::atomic<int> connections{0};
  std::atomic<int> all_feed_viewers{0};  // /ws sessions (every feed)
  std::atomic<std::uint64_t> http_requests{0}, clients_rejected{0};
  std::atomic<std::uint64_t> viewers{0}, sent{0}, dropped{0};  // dropped: by a slow viewer's session
};

// A connection slot (http.max_clients), held by the HTTP session and handed
// to the WebSocket session on upgrade.
struct Slot {
  explicit Slot(std::shared_ptr<Counters> c) : counters(std::move(c)) { ++counters->connections; }
  ~Slot() { --counters->connections; }
  Slot(const Slot&) = delete;
  Slot& operator=(const Slot&) = delete;
  std::shared_ptr<Counters> counters;
};

std::string percent_decode(std::string_view s) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out.push_back(char(hex(s[i + 1]) * 16 + hex(s[i + 2])));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

struct HttpSession;
struct WsSession;

}  // namespace

// ---------------------------------------------------------------------------

struct HttpServerImpl {
  // Declared first so it is destroyed last: sockets must die before it.
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  asio::steady_timer accept_retry{io};
  asio::executor_work_guard<asio::io_context::executor_type> work{io.get_executor()};

  HttpConfig config;
  StatusProvider status;
  int bound_port = 0;
  std::shared_ptr<Counters> counters = std::make_shared<Counters>();

  // Feeds: created on demand, never removed (index = position).
  mutable std::mutex feeds_mu;
  std::deque<std::unique_ptr<ViewerSink>> feeds;

  // Viewer frames to JPEG (null when disabled); delivers on the I/O thread. Set
  // before the I/O thread starts, stopped (not reset) before it ends.
  std::unique_ptr<JpegEncoder> encoder;

  // I/O thread only.
  std::vector<std::shared_ptr<WsSession>> viewers;
  std::vector<std::shared_ptr<const std::string>> last_frame_msg, last_end_msg;  // per feed, for late viewers
  std::thread io_thread;

  const Clock& clock;  // the viewer's rate limit and its pipeline rate (hz)

  HttpServerImpl(const HttpConfig& c, StatusProvider s, const Clock& k) : config(c), status(std::move(s)), clock(k) {}

  void do_accept();
  void broadcast(int feed, std::shared_ptr<const std::string> msg, bool is_end);
  void remove_viewer(const std::shared_ptr<WsSession>& s);
  ViewerSink* find_feed(const std::string& name) const {
    std::lock_guard lock(feeds_mu);
    for (auto& f : feeds)
      if (f->name() == name) return f.get();
    return nullptr;
  }
  HttpServer::Stats stats() const {
    HttpServer::Stats s;
    s.http_requests = counters->http_requests;
    s.clients_rejected = counters->clients_rejected;
    s.viewers = counters->viewers;
    s.viewer_frames_encoded = encoder ? encoder->encoded() : 0;
    s.viewer_frames_sent = counters->sent;
    s.viewer_frames_dropped = counters->dropped + (encoder ? encoder->replaced() : 0);
    return s;
  }
};

// The header's pimpl is the core above (named so the sessions can see it).
struct HttpServer::Impl : HttpServerImpl {
  using HttpServerImpl::HttpServerImpl;
};

// ---------------------------------------------------------------------------
// Sessions

namespace {

// A WebSocket viewer: every feed (/ws) or one (/ws/<feed>). Keeps at most
// one unsent message per feed: a newer frame replaces an older one, so a
// slow viewer costs bounded memory and never holds anything up.
struct WsSession : std::enable_shared_from_this<WsSession> {
  WsSession(HttpServerImpl& s, tcp::socket&& sock, std::unique_ptr<Slot> slot, int feed,
            std::shared_ptr<std::atomic<int>> watch)
      : srv(s), ws(std::move(sock)), slot(std::move(slot)), feed(feed), watch(std::move(watch)) {}
  ~WsSession() {
    if (registered) {
      --*watch;
      --slot->counters->viewers;
    }
  }

  HttpServerImpl& srv;  // used by handlers only (they run while the server lives)
  websocket::stream<beast::tcp_stream> ws;
  std::unique_ptr<Slot> slot;
  const int feed;  // -1: every feed
  std::shared_ptr<std::atomic<int>> watch;
  bool registered = false;
  bool closed = false;
  bool writing = false;
  std::vector<std::shared_ptr<const std::string>> pending;  // per feed
  std::size_t next = 0;  // round robin over feeds
  std::shared_ptr<const std::string> current;
  beast::flat_buffer rbuf;

  bool wants(int f) const { return feed < 0 || feed == f; }

  void start(http::request<http::string_body> req) {
    websocket::stream_base::timeout t{};
    t.handshake_timeout = std::chrono::seconds(10);
    t.idle_timeout = std::chrono::seconds(30);
    t.keep_alive_pings = true;
    ws.set_option(t);
    ws.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& r) { r.set(http::field::server, kServerName); }));
    ws.read_message_max(64 * 1024);
    ws.binary(true);
    auto self = shared_from_this();
    auto r = std::make_shared<http::request<http::string_body>>(std::move(req));
    ws.async_accept(*r, [self, r](error_code ec) {
      if (ec) return;  // handshake failed: the session just goes away
      self->on_open();
    });
  }

  void on_open() {
    registered = true;
    ++*watch;
    ++slot->counters->viewers;
    srv.viewers.push_back(shared_from_this());
    // What a late viewer has missed: the latest frame (and end) of each feed.
    for (std::size_t f = 0; f < srv.last_frame_msg.size(); ++f) {
      if (!wants(int(f))) continue;
      if (srv.last_frame_msg[f]) enqueue(int(f), srv.last_frame_msg[f], false);
    }
    for (std::size_t f = 0; f < srv.last_end_msg.size(); ++f)
      if (wants(int(f)) && srv.last_end_msg[f]) ends.push_back(srv.last_end_msg[f]);
    if (!writing) write_next();
    do_read();
  }

  // Client messages are ignored; reading keeps control frames (ping, close) working.
  void do_read() {
    auto self = shared_from_this();
    ws.async_read(rbuf, [self](error_code ec, std::size_t) {
      if (ec) {
        self->srv.remove_viewer(self);
        return;
      }
      self->rbuf.consume(self->rbuf.size());
      self->do_read();
    });
  }

  // End messages are never replaced (they are one per stream end).
  std::deque<std::shared_ptr<const std::string>> ends;

  void enqueue(int f, std::shared_ptr<const std::string> msg, bool is_end) {
    if (closed) return;
    if (is_end) {
      ends.push_back(std::move(msg));
    } else {
      if (pending.size() <= std::size_t(f)) pending.resize(std::size_t(f) + 1);
      if (pending[std::size_t(f)]) ++slot->counters->dropped;
      pending[std::size_t(f)] = std::move(msg);
    }
    if (!writing && registered) write_next();
  }

  void write_next() {
    current.reset();
    bool is_frame = false;
    // Frames first, so an end message follows its feed's last frame.
    for (std::size_t k = 0; k < pending.size() && !current; ++k) {
      std::size_t i = (next + k) % pending.size();
      if (pending[i]) {
        current = std::move(pending[i]);
        pending[i].reset();
        next = i + 1;
        is_frame = true;
      }
    }
    if (!current && !ends.empty()) {
      current = std::move(ends.front());
      ends.pop_front();
    }
    if (!current || closed) {
      writing = false;
      return;
    }
    writing = true;
    auto self = shared_from_this();
    ws.async_write(asio::buffer(*current), [self, is_frame](error_code ec, std::size_t) {
      if (ec) {
        self->writing = false;
        self->srv.remove_viewer(self);
        return;
      }
      if (is_frame) ++self->slot->counters->sent;
      self->write_next();
    });
  }

  void close() {
    closed = true;
    pending.clear();
    ends.clear();
    error_code ignored;
    beast::get_lowest_layer(ws).socket().shutdown(tcp::socket::shutdown_both, ignored);
    beast::get_lowest_layer(ws).socket().close(ignored);
  }
};

template <class Body>
void common_headers(http::response<Body>& res, bool keep_alive) {
  res.set(http::field::server, kServerName);
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(keep_alive);
}

struct HttpSession : std::enable_shared_from_this<HttpSession> {
  HttpSession(HttpServerImpl& s, tcp::socket&& sock, std::unique_ptr<Slot> slot)
      : srv(s), stream(std::move(sock)), slot(std::move(slot)) {}

  HttpServerImpl& srv;
  beast::tcp_stream stream;
  std::unique_ptr<Slot> slot;
  beast::flat_buffer buffer;
  std::optional<http::request_parser<http::string_body>> parser;

  void do_read() {
    parser.emplace();
    parser->header_limit(kHeaderLimit);
    parser->body_limit(kBodyLimit);
    stream.expires_after(kRequestTimeout);
    auto self = shared_from_this();
    http::async_read(stream, buffer, *parser, [self](error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(error_code ec) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == asio::error::operation_aborted ||
        ec == asio::error::connection_reset || ec == asio::error::eof) {
      close();
      return;
    }
    if (ec) {
      // Malformed or oversized request: say why, then close.
      http::status st = http::status::bad_request;
      if (ec == http::error::header_limit) st = http::status::request_header_fields_too_large;
      if (ec == http::error::body_limit) st = http::status::payload_too_large;
      send(text(st, std::string("bad request: ") + ec.message() + "\n", false), false);
      return;
    }
    http::request<http::string_body> req = parser->release();
    ++srv.counters->http_requests;

    std::string_view target(req.target().data(), req.target().size());
    std::string path = percent_decode(target.substr(0, target.find('?')));
    if (websocket::is_upgrade(req) && (path == "/ws" || path.rfind("/ws/", 0) == 0)) {
      upgrade(std::move(req), path);
      return;
    }
    const bool keep = req.keep_alive();
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      auto res = text(http::status::method_not_allowed, "method not allowed (GET or HEAD)\n", keep);
      res.set(http::field::allow, "GET, HEAD");
      send(std::move(res), req.method() == http::verb::head);
      return;
    }
    send(route(path, keep), req.method() == http::verb::head);
  }

  static http::response<http::string_body> text(http::status st, std::string body, bool keep,
                                                const char* type = "text/plain; charset=utf-8") {
    http::response<http::string_body> res{st, 11};
    common_headers(res, keep);
    res.set(http::field::content_type, type);
    res.body() = std::move(body);
    res.prepare_payload();
    return res;
  }

  std::optional<DaemonStatus> read_status(std::string& error) {
    if (!srv.status) {
      error = "status unavailable: no status provider\n";
      return std::nullopt;
    }
    try {
      return srv.status();
    } catch (const std::exception& e) {
      error = std::string("status unavailable: ") + e.what() + "\n";
    } catch (...) {
      error = "status unavailable: unknown error\n";
    }
    return std::nullopt;
  }

  http::response<http::string_body> route(const std::string& path, bool keep) {
    if (path == "/metrics" || path == "/healthz" || path == "/api/sources") {
      std::string error;
      auto st = read_status(error);
      if (!st) return text(http::status::service_unavailable, error, keep);
      try {
        if (path == "/metrics")
          return text(http::status::ok, render_metrics(*st, srv.stats()), keep, "text/plain; version=0.0.4; charset=utf-8");
        if (path == "/healthz") {
          Health h = evaluate_health(*st);
          return h.ok ? text(http::status::ok, "ok\n", keep) : text(http::status::service_unavailable, h.reason + "\n", keep);
        }
        return text(http::status::ok, render_sources_json(*st), keep, "application/json");
      } catch (const std::exception& e) {
        return text(http::status::internal_server_error, std::string("internal error: ") + e.what() + "\n", keep);
      }
    }
    if (path == "/ws" || path.rfind("/ws/", 0) == 0)
      return text(http::status::upgrade_required, "this is a WebSocket endpoint\n", keep);
    if (const HttpAsset* a = find_http_asset(path)) {
      auto res = text(http::status::ok, std::string(a->body), keep);
      res.set(http::field::content_type, std::string(a->content_type));
      return res;
    }
    return text(http::status::not_found, "not found: " + path + "\n", keep);
  }

  void send(http::response<http::string_body>&& res, bool head) {
    const bool eof = res.need_eof();
    auto self = shared_from_this();
    auto done = [self, eof](error_code ec, std::size_t) {
      if (ec || eof) {
        self->close();
        return;
      }
      self->do_read();
    };
    stream.expires_after(kRequestTimeout);
    if (head) {
      auto r = std::make_shared<http::response<http::empty_body>>(std::move(res.base()));
      http::async_write(stream, *r, [r, done](error_code ec, std::size_t n) { done(ec, n); });
    } else {
      auto r = std::make_shared<http::response<http::string_body>>(std::move(res));
      http::async_write(stream, *r, [r, done](error_code ec, std::size_t n) { done(ec, n); });
    }
  }

  void upgrade(http::request<http::string_body> req, const std::string& path) {
    int feed = -1;
    std::shared_ptr<std::atomic<int>> watch;
    if (path == "/ws" || path == "/ws/") {
      watch = std::shared_ptr<std::atomic<int>>(srv.counters, &srv.counters->all_feed_viewers);
    } else {
      ViewerSink* f = srv.find_feed(path.substr(4));
      if (!f) {
        send(text(http::status::not_found, "no such feed: " + path.substr(4) + "\n", req.keep_alive()), false);
        return;
      }
      feed = f->index();
      watch = f->watchers();
    }
    stream.expires_never();
    auto s = std::make_shared<WsSession>(srv, stream.release_socket(), std::move(slot), feed, std::move(watch));
    s->start(std::move(req));
  }

  void close() {
    error_code ignored;
    stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream.socket().close(ignored);
  }
};

}  // namespace

// ---------------------------------------------------------------------------
// Impl

void HttpServerImpl::do_accept() {
  net_detail::accept_loop(acceptor, accept_retry, [this](tcp::socket s) {
    error_code ignored;
    s.set_option(tcp::no_delay(true), ignored);
    if (counters->connections.load() >= config.max_clients) {
      ++counters->clients_rejected;
      auto sock = std::make_shared<tcp::socket>(std::move(s));
      auto res = std::make_shared<std::string>(
          "HTTP/1.1 503 Service Unavailable\r\nServer: cuetrack\r\nContent-Type: text/plain; charset=utf-8\r\n"
          "Connection: close\r\nContent-Length: 18\r\n\r\ntoo many clients\r\n");
      asio::async_write(*sock, asio::buffer(*res), [sock, res](error_code, std::size_t) {
        error_code ignored2;
        sock->shutdown(tcp::socket::shutdown_both, ignored2);
        sock->close(ignored2);
      });
    } else {
      std::make_shared<HttpSession>(*this, std::move(s), std::make_unique<Slot>(counters))->do_read();
    }
  });
}

void HttpServerImpl::remove_viewer(const std::shared_ptr<WsSession>& s) {
  std::erase(viewers, s);
  s->close();
}

void HttpServerImpl::broadcast(int feed, std::shared_ptr<const std::string> msg, bool is_end) {
  auto& keep = is_end ? last_end_msg : last_frame_msg;
  if (keep.size() <= std::size_t(feed)) keep.resize(std::size_t(feed) + 1);
  keep[std::size_t(feed)] = msg;
  if (!is_end && last_end_msg.size() > std::size_t(feed)) last_end_msg[std::size_t(feed)].reset();  // restarted
  for (auto& v : viewers)
    if (v->wants(feed)) v->enqueue(feed, msg, is_end);
}

// ---------------------------------------------------------------------------

void validate(const HttpConfig& c) { validate_options("http", c); }

HttpServer::HttpServer(const HttpConfig& config, StatusProvider status, const Clock& clock)
    : impl_(std::make_unique<Impl>(config, std::move(status), clock)) {
  validate(config);
  Impl& m = *impl_;
  if (!config.enabled) return;

  m.bound_port = net_detail::listen_tcp(m.io, m.acceptor, config.host, config.port, "http");

  m.encoder = std::make_unique<JpegEncoder>(config.jpeg_quality, config.viewer_max_width,
                                            [&m](int feed, std::shared_ptr<const std::string> msg, bool is_end) {
                                              asio::post(m.io, [&m, feed, msg, is_end] { m.broadcast(feed, msg, is_end); });
                                            });
  m.do_accept();
  m.io_thread = std::thread([&m] { net_detail::run_io(m.io); });
}

HttpServer::~HttpServer() {
  Impl& m = *impl_;
  if (m.encoder) m.encoder->stop();  // nothing is posted to the I/O thread after this
  if (m.io_thread.joinable()) {
    asio::post(m.io, [&m] {
      error_code ignored;
      m.acceptor.close(ignored);
      m.accept_retry.cancel();
      auto all = std::move(m.viewers);
      m.viewers.clear();
      for (auto& v : all) v->close();
      // Aborted handlers are destroyed with the io_context, not run.
      m.io.stop();
    });
    m.work.reset();
    m.io_thread.join();
  }
}

int HttpServer::port() const { return impl_->bound_port; }

FrameSink& HttpServer::viewer_sink(const std::string& feed_name) {
  Impl& m = *impl_;
  std::lock_guard lock(m.feeds_mu);
  for (auto& f : m.feeds)
    if (f->name() == feed_name) return *f;
  m.feeds.push_back(std::make_unique<ViewerSink>(
      feed_name, int(m.feeds.size()), m.config.viewer_fps, m.config.viewer_trail, m.clock, m.encoder.get(),
      std::shared_ptr<const std::atomic<int>>(m.counters, &m.counters->all_feed_viewers)));
  return *m.feeds.back();
}

HttpServer::Stats HttpServer::stats() const { return impl_->stats(); }

}  // namespace cuetrack
