// What the daemon's two Asio servers (the track stream in track_server.cc,
// the HTTP port in http_server.cc) do alike: listen on a configured
// host:port with errors that name the config key, accept without spinning on
// an error, and keep their I/O thread alive through a throwing handler.
// Private to net/: only those .cc files include it (they include Asio anyway).
#pragma once

#include <chrono>
#include <string>
#include <utility>

#include <boost/asio.hpp>

#include "core/error.h"

namespace cuetrack::net_detail {

// Opens, binds and listens `acceptor` on host:port (port 0: any free port)
// and returns the bound port. Throws InputError naming `section`.host (cannot
// resolve, not a local address) or `section`.port (in use, no permission).
inline unsigned short listen_tcp(boost::asio::io_context& io, boost::asio::ip::tcp::acceptor& acceptor,
                                 const std::string& host, int port, const std::string& section) {
  using tcp = boost::asio::ip::tcp;
  const std::string where = host + ":" + std::to_string(port);
  boost::system::error_code ec;
  tcp::resolver resolver(io);
  auto results = resolver.resolve(host, std::to_string(port), tcp::resolver::passive | tcp::resolver::numeric_service, ec);
  if (ec || results.empty())
    throw InputError(section + ".host: cannot resolve \"" + host + "\": " + (ec ? ec.message() : std::string("no address")));
  const tcp::endpoint ep = results.begin()->endpoint();
  acceptor.open(ep.protocol(), ec);
  if (!ec) acceptor.set_option(tcp::acceptor::reuse_address(true), ec);
  if (ec) throw InputError(section + ".host: cannot open a socket for " + where + ": " + ec.message());
  acceptor.bind(ep, ec);
  if (ec) {
    // An address that is not local is the host's fault; anything else (in
    // use, permission) is about the port.
    const char* key = ec == boost::system::errc::address_not_available ? ".host" : ".port";
    throw InputError(section + key + ": cannot listen on " + where + ": " + ec.message());
  }
  acceptor.listen(boost::asio::socket_base::max_listen_connections, ec);
  if (ec) throw InputError(section + ".port: cannot listen on " + where + ": " + ec.message());
  return acceptor.local_endpoint().port();
}

// Accepts connections on `acceptor` until it is closed, handing each socket
// to `on_socket`. An accept error (e.g. EMFILE) retries after 50 ms on
// `retry` instead of spinning on the error. Runs on the I/O thread.
template <class Acceptor, class OnSocket>
void accept_loop(Acceptor& acceptor, boost::asio::steady_timer& retry, OnSocket on_socket) {
  acceptor.async_accept([&acceptor, &retry, on_socket = std::move(on_socket)](boost::system::error_code ec,
                                                                              auto socket) mutable {
    if (ec == boost::asio::error::operation_aborted || !acceptor.is_open()) return;
    if (ec) {
      retry.expires_after(std::chrono::milliseconds(50));
      retry.async_wait([&acceptor, &retry, on_socket = std::move(on_socket)](boost::system::error_code e) mutable {
        if (!e) accept_loop(acceptor, retry, std::move(on_socket));
      });
      return;
    }
    on_socket(std::move(socket));
    accept_loop(acceptor, retry, std::move(on_socket));
  });
}

// The I/O thread's body: runs `io` until it has no work left. Handlers do
// not throw by design; should one (e.g. bad_alloc), it serves on rather than
// take the daemon down.
inline void run_io(boost::asio::io_context& io) {
  for (;;) {
    try {
      io.run();
      return;
    } catch (...) {
    }
  }
}

}  // namespace cuetrack::net_detail
