// The track stream server: serves newline-delimited JSON messages over TCP
// to any number of clients (docs/stream.md), optionally also over a Unix
// domain socket.
//
// The pipeline calls publish() once per message; the server numbers each
// message per client ("seq", from 0 for every client, contiguous unless the
// drop_oldest policy dropped some) and writes it from its own I/O thread.
// What must hold: publish never blocks on the network, and a slow or stalled
// client never slows the publisher or the other clients. Each client has a
// bounded queue; when it is full the configured policy applies.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"

namespace cuetrack {

// The names server.slow_client_policy accepts: "disconnect", "drop_oldest".
std::vector<std::string> slow_client_policies();
struct ServerConfig;
// What is wrong across server's keys (token and host, the Unix path), "" when nothing: the schema's check.
std::string server_config_problem(const ServerConfig& c, const char* key);

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 7878;                  // 0 = ephemeral (tests); see TrackServer::port()
  std::size_t client_queue = 1024;
  // "disconnect": close a client whose queue is full (it sees a clean prefix
  // of the stream, then EOF). "drop_oldest": drop its oldest queued messages
  // (it stays connected and sees a seq gap).
  std::string slow_client_policy = "disconnect";
  int max_clients = 64;
  int send_buffer_bytes = 0;
  // Shared secret. Empty = no authentication, allowed only when `host` is a
  // loopback address (127.0.0.0/8, ::1, "localhost"). When set, a client's
  // first line must be the token, plain or as {"token":"..."}, within
  // auth_timeout_ms; until then it receives nothing. A wrong or missing
  // token gets one error line and is closed (clients_rejected).
  std::string token;
  int auth_timeout_ms = 3000;
  // Same queue, policies, seq, max_clients (shared with TCP) and token. The
  // socket file is created with mode 0660, a stale one (nobody listening) is
  // replaced, and it is removed on shutdown.
  std::string unix_path;

  template <class V>
  void visit(V& v) {
    v.field("host", host,
            "address or name to listen on (localhost only by default; `0.0.0.0` for all interfaces, which requires "
            "`token`)");
    v.field("port", port, closed(0, 65535), "TCP port (0 = any free port, logged at start)");
    v.field("client_queue", client_queue, closed(1, 1e9),
            "messages queued per client before the slow-client policy applies");
    v.field("slow_client_policy", slow_client_policy, Choices{slow_client_policies()},
            "`disconnect` the slow client, or `drop_oldest` of its queued messages");
    v.field("max_clients", max_clients, at_least(1),
            "concurrent clients, TCP and Unix socket together; further connections get one error line and are "
            "closed");
    v.field("send_buffer_bytes", send_buffer_bytes, at_least(0),
            "kernel send buffer per client, SO_SNDBUF (0 = OS default; smaller makes the policy act sooner on a "
            "stalled client)");
    v.field("token", token, "shared token a client must send as its first line; required when `host` is not loopback");
    v.check("token", server_config_problem(*this, "token"));
    v.field("auth_timeout_ms", auth_timeout_ms, at_least(1), "time a client has to send the token");
    v.field("unix_path", unix_path, "also serve the stream on this Unix socket (mode 0660; empty = off)");
    v.check("unix_path", server_config_problem(*this, "unix_path"));
  }
  bool operator==(const ServerConfig&) const = default;
};

// Checks every key without binding. Throws InputError naming the key
// ("server.port: must be in [0, 65535], got 70000", "server.token: required
// when server.host is not a loopback address").
void validate(const ServerConfig& config);

class TrackServer {
 public:
  // Binds and starts listening. Throws InputError naming the config key:
  // server.host / server.port when the address cannot be resolved or bound
  // (with the OS reason), server.slow_client_policy for an unknown policy,
  // server.client_queue / server.max_clients / server.send_buffer_bytes for
  // out-of-range values, server.unix_path when the Unix socket cannot be
  // created (a live server already on it, a non-socket file in the way, a
  // missing directory, a path too long).
  explicit TrackServer(const ServerConfig& config);
  // Closes every connection without draining (call flush() first to deliver
  // what is queued), joins the I/O thread and removes the Unix socket file.
  ~TrackServer();
  TrackServer(const TrackServer&) = delete;
  TrackServer& operator=(const TrackServer&) = delete;

  // The bound port (the real one when config.port was 0).
  int port() const;

  // Queues one message for every connected client. `object_without_seq` is
  // one JSON object "{...}" on a single line (an encoder's output). Thread
  // safe; never blocks on I/O. Throws std::invalid_argument when the text is
  // not brace-delimited or contains a newline.
  void publish(std::string_view object_without_seq);

  // Clients currently connected and being served (rejected ones and those
  // still to send their token excluded).
  std::size_t client_count() const;

  struct Stats {
    std::uint64_t messages_published = 0;         // publish() calls
    std::uint64_t messages_dropped = 0;           // dropped from queues by drop_oldest
    std::uint64_t clients_accepted = 0;           // served (token accepted, if one is set)
    std::uint64_t clients_rejected = 0;           // over max_clients, or wrong/missing token
    std::uint64_t clients_disconnected_slow = 0;  // closed by the disconnect policy
  };
  Stats stats() const;

  // Waits until every connected client's queue has been handed to the
  // kernel, or until `timeout`. Returns true when drained. Used at end of
  // stream, before destruction.
  bool flush(std::chrono::milliseconds timeout);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cuetrack
