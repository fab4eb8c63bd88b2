#include "net/track_server.h"

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <array>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

// Boost 1.74 asio/awaitable.hpp uses std::exchange without <utility> (C++20).
#include <utility>
#include <boost/asio.hpp>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "net/asio_listen.h"
#include "net/messages.h"

namespace cuetrack {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using unix_stream = asio::local::stream_protocol;
// Every client socket (TCP or Unix) is held as a generic stream socket, so
// one code path serves both.
using stream_socket = asio::generic::stream_protocol::socket;
using boost::system::error_code;

// Messages taken from a client's queue into one gather write. Bounds the
// buffer vector; a batch is written with a single async_write.
constexpr std::size_t kWriteBatch = 64;

// A queued message: the per-client prefix `{"seq":N,` and the shared body,
// which is the object text without its opening brace, plus '\n'. The body is
// encoded once and shared by every client.
struct Entry {
  std::string prefix;
  std::shared_ptr<const std::string> body;
};

// Longest first line accepted while waiting for the token.
constexpr std::size_t kMaxAuthLine = 4096;

struct Client {
  Client(stream_socket s, bool authed_) : socket(std::move(s)), auth_timer(socket.get_executor()), authed(authed_) {}
  stream_socket socket;
  asio::steady_timer auth_timer;  // I/O thread only
  asio::streambuf auth_buf{kMaxAuthLine};
  // Guarded by Impl::mu.
  bool authed;  // false until the token was accepted: gets no messages
  std::deque<Entry> queue;  // not yet handed to the socket
  std::uint64_t next_seq = 0;
  bool writing = false;  // a write is scheduled or in flight
  bool closed = false;   // removed from the client set; ignore further work
  // I/O thread only.
  std::vector<Entry> inflight;
  std::vector<asio::const_buffer> buffers;
  std::array<char, 4096> discard{};  // client input is read and thrown away
};

// Equal strings, in time that depends only on the lengths (not on where the
// first difference is).
bool constant_time_equal(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned char>(x ^ y);
  }
  volatile unsigned char result = diff;
  return result == 0;
}

// The token a client sent as its first line: {"token":"..."} or the bare
// token. Surrounding whitespace (and the \r of \r\n) is ignored.
std::string token_from_line(std::string line) {
  auto first = line.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return {};
  auto last = line.find_last_not_of(" \t\r\n");
  line = line.substr(first, last - first + 1);
  if (line.front() == '{') {
    auto j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_object()) {
      auto it = j.find("token");
      if (it != j.end() && it->is_string()) return it->get<std::string>();
      return {};
    }
  }
  return line;
}

bool is_loopback_host(const std::string& host) {
  if (host == "localhost") return true;
  error_code ec;
  auto addr = asio::ip::make_address(host, ec);
  if (ec) return false;
  if (addr.is_v6() && addr.to_v6().is_v4_mapped())
    return asio::ip::make_address_v4(asio::ip::v4_mapped, addr.to_v6()).is_loopback();
  return addr.is_loopback();
}

// Unix socket files created by live TrackServers of this process, by
// (device, inode). A new server on the same path (config reload: the new
// server is built before the old one is destroyed) takes the path over: the
// old server keeps its existing clients, new ones reach the new server, and
// the old one does not remove the new file on shutdown.
std::mutex g_unix_mu;
std::set<std::pair<dev_t, ino_t>> g_unix_files;

}  // namespace

struct TrackServer::Impl {
  // Declared first so it is destroyed last: sockets must die before it.
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  asio::steady_timer accept_retry{io};
  unix_stream::acceptor unix_acceptor{io};
  asio::steady_timer unix_accept_retry{io};
  // The socket file we created (device, inode), removed on shutdown only if
  // it is still ours.
  bool unix_created = false;
  dev_t unix_dev = 0;
  ino_t unix_ino = 0;
  asio::executor_work_guard<asio::io_context::executor_type> work{io.get_executor()};

  ServerConfig config;
  bool drop_oldest = false;
  int bound_port = 0;

  mutable std::mutex mu;
  std::condition_variable drained_cv;
  std::vector<std::shared_ptr<Client>> clients;  // guarded by mu
  Stats stats;                                   // guarded by mu

  std::thread thread;

  explicit Impl(const ServerConfig& c) : config(c) {}

  // --- I/O thread ------------------------------------------------------------

  void do_accept() {
    net_detail::accept_loop(acceptor, accept_retry, [this](tcp::socket s) { on_accept(std::move(s)); });
  }

  void do_accept_unix() {
    net_detail::accept_loop(unix_acceptor, unix_accept_retry,
                            [this](unix_stream::socket s) { on_accept_stream(stream_socket(std::move(s))); });
  }

  // Creates, secures and listens on config.unix_path (I/O thread not yet
  // running). Throws InputError naming server.unix_path.
  void open_unix(const std::string& path) {
    auto fail = [&](const std::string& why) {
      throw InputError("server.unix_path: cannot listen on " + path + ": " + why);
    };
    struct stat st {};
    if (::lstat(path.c_str(), &st) == 0) {
      if (!S_ISSOCK(st.st_mode)) fail("exists and is not a socket (not removed)");
      bool ours;
      {
        std::lock_guard lock(g_unix_mu);
        ours = g_unix_files.count({st.st_dev, st.st_ino}) != 0;
      }
      // Another process's socket: live if someone accepts on it, stale
      // otherwise. One of ours is taken over (see g_unix_files).
      if (!ours) {
        int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        if (fd < 0) fail(std::strerror(errno));
        sockaddr_un a{};
        a.sun_family = AF_UNIX;
        std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
        int r = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
        int err = errno;
        ::close(fd);
        if (r == 0) fail("another process is serving on it");
        if (err != ECONNREFUSED && err != ENOENT) fail(std::strerror(err));
      }
      if (::unlink(path.c_str()) != 0 && errno != ENOENT)
        fail(std::string("cannot remove the old socket: ") + std::strerror(errno));
    }
    error_code ec;
    unix_stream::endpoint ep(path);
    unix_acceptor.open(ep.protocol(), ec);
    if (!ec) unix_acceptor.bind(ep, ec);
    if (ec) fail(ec.message());
    unix_created = true;
    if (::lstat(path.c_str(), &st) == 0) {
      unix_dev = st.st_dev;
      unix_ino = st.st_ino;
      std::lock_guard lock(g_unix_mu);
      g_unix_files.insert({unix_dev, unix_ino});
    }
    // Mode before listen: until listen() nobody can connect, so there is no
    // window with looser permissions.
    if (::chmod(path.c_str(), 0660) != 0) fail(std::string("chmod 0660: ") + std::strerror(errno));
    unix_acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec) fail(ec.message());
  }

  void remove_unix_file() {
    if (!unix_created) return;
    unix_created = false;
    {
      std::lock_guard lock(g_unix_mu);
      g_unix_files.erase({unix_dev, unix_ino});
    }
    struct stat st {};
    if (::lstat(config.unix_path.c_str(), &st) == 0 && st.st_dev == unix_dev && st.st_ino == unix_ino)
      ::unlink(config.unix_path.c_str());
  }

  ~Impl() { remove_unix_file(); }

  void on_accept(tcp::socket s) {
    error_code ignored;
    s.set_option(tcp::no_delay(true), ignored);
    on_accept_stream(stream_socket(std::move(s)));
  }

  // Both transports: limits, authentication, then serving.
  void on_accept_stream(stream_socket s) {
    error_code ignored;
    if (config.send_buffer_bytes > 0)
      s.set_option(asio::socket_base::send_buffer_size(config.send_buffer_bytes), ignored);
    bool need_token = !config.token.empty();
    std::unique_lock lock(mu);
    // Clients still authenticating count toward max_clients, so a flood of
    // silent connections cannot grow without bound.
    if (clients.size() >= static_cast<std::size_t>(config.max_clients)) {
      ++stats.clients_rejected;
      lock.unlock();
      reject(std::move(s), "too many clients (max " + std::to_string(config.max_clients) + ")");
      return;
    }
    auto c = std::make_shared<Client>(std::move(s), !need_token);
    clients.push_back(c);
    if (!need_token) ++stats.clients_accepted;
    lock.unlock();
    if (need_token)
      start_auth(c);
    else
      start_read(c);
  }

  // One error line, then close. The socket lives in the handler.
  void reject(stream_socket s, const std::string& message) {
    auto sock = std::make_shared<stream_socket>(std::move(s));
    auto line = std::make_shared<std::string>(insert_seq(encode_error(message), 0) + "\n");
    asio::async_write(*sock, asio::buffer(*line), [sock, line](error_code, std::size_t) {
      error_code ignored;
      sock->shutdown(stream_socket::shutdown_both, ignored);
      sock->close(ignored);
    });
  }

  // Waits for the first line (the token) or the deadline, whichever first.
  void start_auth(const std::shared_ptr<Client>& c) {
    c->auth_timer.expires_after(std::chrono::milliseconds(config.auth_timeout_ms));
    c->auth_timer.async_wait([this, c](error_code ec) {
      if (ec) return;  // cancelled: the line came first
      fail_auth(c, "authentication required: no token within " + std::to_string(config.auth_timeout_ms) +
                       " ms");
    });
    asio::async_read_until(c->socket, c->auth_buf, '\n', [this, c](error_code ec, std::size_t n) {
      {
        std::lock_guard lock(mu);
        if (c->closed) return;  // timed out meanwhile (the timer is the linger timer now)
      }
      c->auth_timer.cancel();
      if (ec == asio::error::not_found) {  // line longer than kMaxAuthLine
        fail_auth(c, "authentication failed: invalid token");
        return;
      }
      if (ec) {  // went away before sending a line
        {
          std::lock_guard lock(mu);
          if (!c->closed) ++stats.clients_rejected;
        }
        drop(c);
        return;
      }
      std::string line(asio::buffers_begin(c->auth_buf.data()), asio::buffers_begin(c->auth_buf.data()) + n);
      c->auth_buf.consume(c->auth_buf.size());  // anything after the line is input too: discarded
      if (!constant_time_equal(token_from_line(std::move(line)), config.token)) {
        fail_auth(c, "authentication failed: invalid token");
        return;
      }
      {
        std::lock_guard lock(mu);
        if (c->closed) return;
        c->authed = true;
        ++stats.clients_accepted;
      }
      start_read(c);
    });
  }

  // Removes an unauthenticated client and sends it one error line.
  void fail_auth(const std::shared_ptr<Client>& c, const std::string& message) {
    {
      std::lock_guard lock(mu);
      if (c->closed) return;
      c->closed = true;
      std::erase(clients, c);
      ++stats.clients_rejected;
    }
    c->auth_timer.cancel();
    error_code ignored;
    c->socket.cancel(ignored);  // the pending read completes as aborted
    auto line = std::make_shared<std::string>(insert_seq(encode_error(message), 0) + "\n");
    asio::async_write(c->socket, asio::buffer(*line), [this, c, line](error_code ec, std::size_t) {
      if (ec) {
        close_socket(*c);
        return;
      }
      // Lingering close: closing with unread input would reset the
      // connection and could destroy the error line in flight. Send FIN,
      // read what the client still sends until its EOF, at most 1 s.
      error_code ignored;
      c->socket.shutdown(stream_socket::shutdown_send, ignored);
      c->auth_timer.expires_after(std::chrono::seconds(1));
      c->auth_timer.async_wait([c](error_code e) {
        if (!e) close_socket(*c);
      });
      linger_read(c);
    });
  }

  void linger_read(const std::shared_ptr<Client>& c) {
    c->socket.async_read_some(asio::buffer(c->discard), [this, c](error_code ec, std::size_t) {
      if (ec) {
        c->auth_timer.cancel();
        close_socket(*c);
        return;
      }
      linger_read(c);
    });
  }

  void start_read(const std::shared_ptr<Client>& c) {
    c->socket.async_read_some(asio::buffer(c->discard), [this, c](error_code ec, std::size_t) {
      if (ec) {
        drop(c);
        return;
      }
      start_read(c);
    });
  }

  void start_write(const std::shared_ptr<Client>& c) {
    {
      std::lock_guard lock(mu);
      if (c->closed || c->queue.empty()) {
        c->writing = false;
        drained_cv.notify_all();
        return;
      }
      std::size_t n = std::min(kWriteBatch, c->queue.size());
      c->inflight.clear();
      for (std::size_t i = 0; i < n; ++i) {
        c->inflight.push_back(std::move(c->queue.front()));
        c->queue.pop_front();
      }
    }
    c->buffers.clear();
    for (const Entry& e : c->inflight) {
      c->buffers.push_back(asio::buffer(e.prefix));
      c->buffers.push_back(asio::buffer(*e.body));
    }
    asio::async_write(c->socket, c->buffers, [this, c](error_code ec, std::size_t) {
      c->inflight.clear();
      if (ec) {
        {
          std::lock_guard lock(mu);
          c->writing = false;
        }
        drop(c);
        return;
      }
      start_write(c);
    });
  }

  // The client went away (EOF, reset, write error): forget it and close.
  void drop(const std::shared_ptr<Client>& c) {
    {
      std::lock_guard lock(mu);
      if (!c->closed) {
        c->closed = true;
        c->queue.clear();
        std::erase(clients, c);
      }
      drained_cv.notify_all();
    }
    close_socket(*c);
  }

  static void close_socket(Client& c) {
    error_code ignored;
    if (c.socket.is_open()) {
      c.socket.shutdown(stream_socket::shutdown_both, ignored);
      c.socket.close(ignored);
    }
  }

  bool drained_locked() const {
    return std::all_of(clients.begin(), clients.end(),
                       [](const auto& c) { return c->queue.empty() && !c->writing; });
  }
};

std::vector<std::string> slow_client_policies() { return {"disconnect", "drop_oldest"}; }

std::string server_config_problem(const ServerConfig& c, const char* key) {
  const std::string k = key;
  if (k == "token") {
    if (c.token.empty() && !is_loopback_host(c.host))
      return "required when server.host is not a loopback address (host is \"" + c.host + "\")";
    if (c.token.find_first_of("\r\n") != std::string::npos) return "must not contain a line break";
  }
  if (k == "unix_path") {
    if (c.unix_path.size() >= sizeof(sockaddr_un::sun_path))
      return "longer than " + std::to_string(sizeof(sockaddr_un::sun_path) - 1) + " bytes: " + c.unix_path;
    if (c.unix_path.find('\0') != std::string::npos) return "must not contain a NUL byte";
  }
  return "";
}

void validate(const ServerConfig& config) { validate_options("server", config); }

TrackServer::TrackServer(const ServerConfig& config) : impl_(std::make_unique<Impl>(config)) {
  Impl& m = *impl_;
  validate(config);
  m.drop_oldest = config.slow_client_policy == "drop_oldest";

  m.bound_port = net_detail::listen_tcp(m.io, m.acceptor, config.host, config.port, "server");
  if (!config.unix_path.empty()) m.open_unix(config.unix_path);

  m.do_accept();
  if (m.unix_acceptor.is_open()) m.do_accept_unix();
  m.thread = std::thread([&m] { net_detail::run_io(m.io); });
}

TrackServer::~TrackServer() {
  Impl& m = *impl_;
  asio::post(m.io, [&m] {
    error_code ignored;
    m.acceptor.close(ignored);
    m.accept_retry.cancel();
    m.unix_acceptor.close(ignored);
    m.unix_accept_retry.cancel();
    std::vector<std::shared_ptr<Client>> all;
    {
      std::lock_guard lock(m.mu);
      all.swap(m.clients);
      for (auto& c : all) c->closed = true;
    }
    for (auto& c : all) Impl::close_socket(*c);
    // Aborted handlers are destroyed with the io_context, not run.
    m.io.stop();
  });
  m.work.reset();
  if (m.thread.joinable()) m.thread.join();
  m.remove_unix_file();
}

int TrackServer::port() const { return impl_->bound_port; }

void TrackServer::publish(std::string_view object) {
  // Same framing rules as insert_seq; the body is built once for all clients.
  if (object.size() < 2 || object.front() != '{' || object.back() != '}')
    throw std::invalid_argument("TrackServer::publish: message must be a JSON object \"{...}\"");
  if (object.find('\n') != std::string_view::npos)
    throw std::invalid_argument("TrackServer::publish: message must not contain a newline");
  bool empty_object = object[object.find_first_not_of(" \t\r", 1)] == '}';
  auto body = std::make_shared<std::string>(object.substr(1));
  body->push_back('\n');

  Impl& m = *impl_;
  std::vector<std::shared_ptr<Client>> to_start, to_close;
  {
    std::lock_guard lock(m.mu);
    ++m.stats.messages_published;
    for (auto& c : m.clients) {
      if (!c->authed) continue;  // nothing until the token was accepted
      if (c->queue.size() >= m.config.client_queue) {
        if (!m.drop_oldest) {
          c->closed = true;
          c->queue.clear();
          ++m.stats.clients_disconnected_slow;
          to_close.push_back(c);
          continue;
        }
        c->queue.pop_front();
        ++m.stats.messages_dropped;
      }
      std::string prefix = "{\"seq\":" + std::to_string(c->next_seq++);
      if (!empty_object) prefix += ',';
      c->queue.push_back(Entry{std::move(prefix), body});
      if (!c->writing) {
        c->writing = true;
        to_start.push_back(c);
      }
    }
    if (!to_close.empty())
      std::erase_if(m.clients, [](const auto& c) { return c->closed; });
  }
  for (auto& c : to_start) asio::post(m.io, [&m, c] { m.start_write(c); });
  for (auto& c : to_close) asio::post(m.io, [c] { Impl::close_socket(*c); });
  if (!to_close.empty()) m.drained_cv.notify_all();
}

std::size_t TrackServer::client_count() const {
  std::lock_guard lock(impl_->mu);
  return static_cast<std::size_t>(
      std::count_if(impl_->clients.begin(), impl_->clients.end(), [](const auto& c) { return c->authed; }));
}

TrackServer::Stats TrackServer::stats() const {
  std::lock_guard lock(impl_->mu);
  return impl_->stats;
}

bool TrackServer::flush(std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  std::unique_lock lock(m.mu);
  return m.drained_cv.wait_for(lock, timeout, [&m] { return m.drained_locked(); });
}

}  // namespace cuetrack
