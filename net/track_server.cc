#include "net/track_server.h"

#include <algorithm>
#include <array>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

// Boost 1.74 asio/awaitable.hpp uses std::exchange without <utility> (C++20).
#include <utility>
#include <boost/asio.hpp>

#include "core/error.h"
#include "net/messages.h"

namespace cuetrack {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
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

struct Client {
  explicit Client(tcp::socket s) : socket(std::move(s)) {}
  tcp::socket socket;
  // Guarded by Impl::mu.
  std::deque<Entry> queue;  // not yet handed to the socket
  std::uint64_t next_seq = 0;
  bool writing = false;  // a write is scheduled or in flight
  bool closed = false;   // removed from the client set; ignore further work
  // I/O thread only.
  std::vector<Entry> inflight;
  std::vector<asio::const_buffer> buffers;
  std::array<char, 4096> discard{};  // client input is read and thrown away
};

}  // namespace

struct TrackServer::Impl {
  // Declared first so it is destroyed last: sockets must die before it.
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  asio::steady_timer accept_retry{io};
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
    acceptor.async_accept([this](error_code ec, tcp::socket s) {
      if (ec == asio::error::operation_aborted || !acceptor.is_open()) return;
      if (ec) {
        // E.g. EMFILE: retry later instead of spinning on the error.
        accept_retry.expires_after(std::chrono::milliseconds(50));
        accept_retry.async_wait([this](error_code e) {
          if (!e) do_accept();
        });
        return;
      }
      on_accept(std::move(s));
      do_accept();
    });
  }

  void on_accept(tcp::socket s) {
    error_code ignored;
    s.set_option(tcp::no_delay(true), ignored);
    if (config.send_buffer_bytes > 0)
      s.set_option(asio::socket_base::send_buffer_size(config.send_buffer_bytes), ignored);
    std::unique_lock lock(mu);
    if (clients.size() >= static_cast<std::size_t>(config.max_clients)) {
      ++stats.clients_rejected;
      lock.unlock();
      reject(std::move(s));
      return;
    }
    auto c = std::make_shared<Client>(std::move(s));
    clients.push_back(c);
    ++stats.clients_accepted;
    lock.unlock();
    start_read(c);
  }

  // One error line, then close. The socket lives in the handler.
  void reject(tcp::socket s) {
    auto sock = std::make_shared<tcp::socket>(std::move(s));
    auto line = std::make_shared<std::string>(
        insert_seq(encode_error("too many clients (max " + std::to_string(config.max_clients) + ")"), 0) +
        "\n");
    asio::async_write(*sock, asio::buffer(*line), [sock, line](error_code, std::size_t) {
      error_code ignored;
      sock->shutdown(tcp::socket::shutdown_both, ignored);
      sock->close(ignored);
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
      c.socket.shutdown(tcp::socket::shutdown_both, ignored);
      c.socket.close(ignored);
    }
  }

  bool drained_locked() const {
    return std::all_of(clients.begin(), clients.end(),
                       [](const auto& c) { return c->queue.empty() && !c->writing; });
  }
};

void validate(const ServerConfig& config) {
  if (config.slow_client_policy != "drop_oldest" && config.slow_client_policy != "disconnect")
    throw InputError("server.slow_client_policy: unknown policy \"" + config.slow_client_policy +
                     "\" (expected \"disconnect\" or \"drop_oldest\")");
  if (config.port < 0 || config.port > 65535)
    throw InputError("server.port: " + std::to_string(config.port) + " is not a port (0..65535)");
  if (config.client_queue < 1) throw InputError("server.client_queue: must be >= 1");
  if (config.max_clients < 1) throw InputError("server.max_clients: must be >= 1");
  if (config.send_buffer_bytes < 0) throw InputError("server.send_buffer_bytes: must be >= 0");
}

TrackServer::TrackServer(const ServerConfig& config) : impl_(std::make_unique<Impl>(config)) {
  Impl& m = *impl_;
  validate(config);
  m.drop_oldest = config.slow_client_policy == "drop_oldest";

  std::string where = config.host + ":" + std::to_string(config.port);
  error_code ec;
  tcp::resolver resolver(m.io);
  auto results = resolver.resolve(config.host, std::to_string(config.port),
                                  tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || results.empty())
    throw InputError("server.host: cannot resolve \"" + config.host + "\": " +
                     (ec ? ec.message() : std::string("no address")));
  tcp::endpoint ep = results.begin()->endpoint();
  m.acceptor.open(ep.protocol(), ec);
  if (!ec) m.acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
  if (ec) throw InputError("server.host: cannot open a socket for " + where + ": " + ec.message());
  m.acceptor.bind(ep, ec);
  if (ec) {
    // An address that is not local is the host's fault; anything else (in
    // use, permission) is about the port.
    const char* key = ec == boost::system::errc::address_not_available ? "server.host" : "server.port";
    throw InputError(std::string(key) + ": cannot listen on " + where + ": " + ec.message());
  }
  m.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw InputError("server.port: cannot listen on " + where + ": " + ec.message());
  m.bound_port = m.acceptor.local_endpoint().port();

  m.do_accept();
  m.thread = std::thread([&m] {
    // Handlers do not throw by design; should one (e.g. bad_alloc), keep
    // serving rather than take the daemon down.
    for (;;) {
      try {
        m.io.run();
        return;
      } catch (...) {
      }
    }
  });
}

TrackServer::~TrackServer() {
  Impl& m = *impl_;
  asio::post(m.io, [&m] {
    error_code ignored;
    m.acceptor.close(ignored);
    m.accept_retry.cancel();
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
  return impl_->clients.size();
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
