// TrackServer against real TCP clients on 127.0.0.1 (ephemeral ports).
#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "net/messages.h"
#include "net/track_server.h"
#include "tests/net/test_client.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

using cuetrack::testing::TestClient;
using cuetrack::testing::message_of;
using cuetrack::testing::wait_until;
using nlohmann::json;
using namespace std::chrono_literals;

ServerConfig test_config() {
  ServerConfig c;
  c.port = 0;
  return c;
}

std::string test_message(int n, std::size_t pad = 0) {
  return R"({"type":"test","n":)" + std::to_string(n) + R"(,"pad":")" + std::string(pad, 'x') + "\"}";
}

// seq and n of one received line; (-1,-1) when it does not parse.
std::pair<long, long> seq_n(const std::string& line) {
  json m = json::parse(line, nullptr, false);
  if (!m.is_object() || !m.contains("seq") || !m.contains("n")) return {-1, -1};
  return {m["seq"].get<long>(), m["n"].get<long>()};
}

TEST(TrackServer, EveryClientGetsEveryMessageWithContiguousSeq) {
  TrackServer server(test_config());
  ASSERT_GT(server.port(), 0);
  std::vector<std::unique_ptr<TestClient>> clients;
  for (int i = 0; i < 3; ++i) {
    clients.push_back(std::make_unique<TestClient>(server.port()));
    ASSERT_TRUE(clients.back()->connected());
  }
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 3; }));
  const int n = 300;
  for (int i = 0; i < n; ++i) server.publish(test_message(i, 100));
  for (auto& c : clients) {
    for (int i = 0; i < n; ++i) {
      auto line = c->read_line();
      ASSERT_TRUE(line) << "message " << i;
      // Exactly the published object with "seq" first.
      EXPECT_EQ(*line, insert_seq(test_message(i, 100), i));
    }
  }
  EXPECT_TRUE(server.flush(1s));
  auto s = server.stats();
  EXPECT_EQ(s.messages_published, static_cast<std::uint64_t>(n));
  EXPECT_EQ(s.clients_accepted, 3u);
  EXPECT_EQ(s.messages_dropped, 0u);
}

TEST(TrackServer, LateClientStartsAtSeqZeroWithLaterMessages) {
  TrackServer server(test_config());
  TestClient early(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  for (int i = 0; i < 10; ++i) server.publish(test_message(i));
  TestClient late(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));
  for (int i = 10; i < 20; ++i) server.publish(test_message(i));
  for (int i = 0; i < 20; ++i) {
    auto line = early.read_line();
    ASSERT_TRUE(line);
    EXPECT_EQ(seq_n(*line), std::make_pair(long(i), long(i)));
  }
  for (int i = 0; i < 10; ++i) {
    auto line = late.read_line();
    ASSERT_TRUE(line);
    EXPECT_EQ(seq_n(*line), std::make_pair(long(i), long(i + 10)));
  }
  EXPECT_FALSE(late.read_line(50ms)) << "late client must not get earlier messages";
}

TEST(TrackServer, EmptyObjectGetsSeqWithoutComma) {
  TrackServer server(test_config());
  TestClient c(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  server.publish("{}");
  server.publish(R"({"a":1})");
  EXPECT_EQ(c.read_line(), std::optional<std::string>(R"({"seq":0})"));
  EXPECT_EQ(c.read_line(), std::optional<std::string>(R"({"seq":1,"a":1})"));
}

// One stalled client (never reads, tiny buffers) and one fast client. The
// publisher is paced by the fast client only (it stays <= 4 messages ahead
// of it, below the queue of 8), so the fast client can never trip the
// policy; the stalled one must.
struct StallRun {
  std::vector<long> fast_seqs;
  double max_publish_ms = 0;
  bool paced_ok = true;
};

StallRun run_with_stalled_client(TrackServer& server, TestClient& fast, int n, std::size_t pad) {
  StallRun run;
  std::atomic<int> received{0};
  std::thread reader([&] {
    for (int i = 0; i < n; ++i) {
      auto line = fast.read_line(5s);
      if (!line) break;
      run.fast_seqs.push_back(seq_n(*line).first);
      received.store(i + 1);
    }
  });
  for (int i = 0; i < n; ++i) {
    if (!wait_until([&] { return received.load() >= i - 4; }, 5s)) {
      run.paced_ok = false;
      break;
    }
    auto t0 = std::chrono::steady_clock::now();
    server.publish(test_message(i, pad));
    double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    run.max_publish_ms = std::max(run.max_publish_ms, ms);
  }
  reader.join();
  return run;
}

// A server with an 8-message client queue and 4 KB send buffers under the
// slow-client `policy`, a client that never reads (with tiny buffers) and a
// fast one.
struct StalledAndFast {
  explicit StalledAndFast(const std::string& policy) : server(config(policy)), stalled(server.port(), 4096), fast(server.port()) {}
  static ServerConfig config(const std::string& policy) {
    ServerConfig cfg = test_config();
    cfg.client_queue = 8;
    cfg.send_buffer_bytes = 4096;
    cfg.slow_client_policy = policy;
    return cfg;
  }
  TrackServer server;
  TestClient stalled;
  TestClient fast;
};

// The fast client got all n messages in order, and publish never blocked (use under ASSERT_NO_FATAL_FAILURE).
void expect_fast_client_unaffected(const StallRun& run, int n) {
  ASSERT_TRUE(run.paced_ok) << "fast client stopped receiving";
  ASSERT_EQ(run.fast_seqs.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) ASSERT_EQ(run.fast_seqs[i], i);
  EXPECT_LT(run.max_publish_ms, 250.0) << "publish blocked";
}

TEST(TrackServer, StalledClientIsDisconnectedFastClientUnaffected) {
  StalledAndFast t("disconnect");
  TrackServer& server = t.server;
  TestClient& stalled = t.stalled;
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));

  const int n = 400;  // 400 x 2 KB: far beyond what the stalled path can buffer
  ASSERT_NO_FATAL_FAILURE(expect_fast_client_unaffected(run_with_stalled_client(server, t.fast, n, 2000), n));

  ASSERT_TRUE(wait_until([&] { return server.stats().clients_disconnected_slow == 1; }));
  EXPECT_EQ(server.client_count(), 1u);
  // The stalled client sees a clean, contiguous prefix of the stream, then EOF.
  long k = 0;
  while (auto line = stalled.read_line(2s)) {
    ASSERT_EQ(seq_n(*line).first, k) << *line;
    ++k;
  }
  EXPECT_TRUE(stalled.at_eof());
  EXPECT_GT(k, 0);
  EXPECT_LT(k, n);
  EXPECT_EQ(server.stats().messages_dropped, 0u);
  EXPECT_TRUE(server.flush(1s));
}

TEST(TrackServer, StalledClientSeesGapsWithDropOldest) {
  StalledAndFast t("drop_oldest");
  TrackServer& server = t.server;
  TestClient& stalled = t.stalled;
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));

  const int n = 400;
  ASSERT_NO_FATAL_FAILURE(expect_fast_client_unaffected(run_with_stalled_client(server, t.fast, n, 2000), n));
  EXPECT_EQ(server.client_count(), 2u) << "drop_oldest keeps the client";
  EXPECT_FALSE(server.flush(20ms)) << "the stalled client's queue cannot drain";

  // Now it reads: a prefix from seq 0, at least one gap, and the newest
  // messages (the oldest were dropped), ending with the last one published.
  std::vector<long> seqs;
  while (seqs.empty() || seqs.back() != n - 1) {
    auto line = stalled.read_line(2s);
    ASSERT_TRUE(line) << "after " << seqs.size() << " messages";
    auto [seq, num] = seq_n(*line);
    ASSERT_EQ(seq, num) << "seq numbers the messages published since connect";
    seqs.push_back(seq);
  }
  EXPECT_EQ(seqs.front(), 0);
  int gaps = 0;
  for (std::size_t i = 1; i < seqs.size(); ++i) {
    ASSERT_GT(seqs[i], seqs[i - 1]);
    gaps += seqs[i] != seqs[i - 1] + 1;
  }
  EXPECT_GE(gaps, 1);
  EXPECT_TRUE(server.flush(2s));
  auto s = server.stats();
  // Every message for the stalled client was either delivered or dropped.
  EXPECT_EQ(s.messages_dropped, static_cast<std::uint64_t>(n) - seqs.size());
  EXPECT_EQ(s.clients_disconnected_slow, 0u);
}

TEST(TrackServer, MaxClientsEnforced) {
  ServerConfig cfg = test_config();
  cfg.max_clients = 2;
  TrackServer server(cfg);
  auto a = std::make_unique<TestClient>(server.port());
  TestClient b(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));
  TestClient extra(server.port());
  auto line = extra.read_line();
  ASSERT_TRUE(line);
  EXPECT_EQ(validate_message(*line), std::nullopt) << *line;
  json m = json::parse(*line);
  EXPECT_EQ(m["type"], "error");
  EXPECT_NE(m["message"].get<std::string>().find("too many clients"), std::string::npos);
  EXPECT_FALSE(extra.read_line(1s));
  EXPECT_TRUE(extra.at_eof());
  EXPECT_EQ(server.stats().clients_rejected, 1u);
  EXPECT_EQ(server.client_count(), 2u);

  // A slot frees when a client leaves (not counted as slow).
  a.reset();
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  TestClient c(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));
  server.publish(test_message(0));
  EXPECT_EQ(seq_n(c.read_line().value_or("")).first, 0);
  EXPECT_EQ(seq_n(b.read_line().value_or("")).first, 0);
  EXPECT_EQ(server.stats().clients_disconnected_slow, 0u);
  EXPECT_EQ(server.stats().clients_accepted, 3u);
}

TEST(TrackServer, ClientInputIsIgnored) {
  TrackServer server(test_config());
  TestClient c(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  ASSERT_TRUE(c.send_text(std::string(200000, 'z') + "\nhello\n"));
  for (int i = 0; i < 5; ++i) server.publish(test_message(i));
  for (int i = 0; i < 5; ++i) EXPECT_EQ(seq_n(c.read_line().value_or("")).first, i);
  EXPECT_EQ(server.client_count(), 1u);
}

TEST(TrackServer, BindFailureNamesThePort) {
  TrackServer first(test_config());
  ServerConfig cfg = test_config();
  cfg.port = first.port();
  const std::string what = message_of([&] { TrackServer second(cfg); });
  EXPECT_NE(what.find("server.port"), std::string::npos) << what;
  EXPECT_NE(what.find(std::to_string(first.port())), std::string::npos) << what;
  EXPECT_NE(what.find("in use"), std::string::npos) << what;
}

TEST(TrackServer, BadConfigNamesTheKey) {
  // test_config() with the changes `edit` makes: the server refuses it, its error starting with the key.
  auto expect_key = [](const std::function<void(ServerConfig&)>& edit, const std::string& key) {
    ServerConfig cfg = test_config();
    edit(cfg);
    const std::string m = message_of([&] { TrackServer s(cfg); });
    EXPECT_EQ(m.rfind(key + ":", 0), 0u) << m;
  };
  expect_key([](ServerConfig& c) { c.slow_client_policy = "block"; }, "server.slow_client_policy");
  // TEST-NET-1: a valid address that is not local, and no token for a non-loopback bind.
  expect_key([](ServerConfig& c) { c.host = "192.0.2.1"; }, "server.token");
  expect_key(
      [](ServerConfig& c) {
        c.host = "192.0.2.1";
        c.token = "secret";
      },
      "server.host");
  expect_key([](ServerConfig& c) { c.auth_timeout_ms = 0; }, "server.auth_timeout_ms");
  expect_key([](ServerConfig& c) { c.port = 70000; }, "server.port");
  expect_key([](ServerConfig& c) { c.client_queue = 0; }, "server.client_queue");
  expect_key([](ServerConfig& c) { c.max_clients = 0; }, "server.max_clients");
}

// --- shared token -----------------------------------------------------------

ServerConfig token_config(const std::string& token, int timeout_ms = 3000) {
  ServerConfig c = test_config();
  c.token = token;
  c.auth_timeout_ms = timeout_ms;
  return c;
}

void expect_error_then_eof(TestClient& c, const std::string& what) {
  auto line = c.read_line();
  ASSERT_TRUE(line) << "no error line";
  EXPECT_EQ(validate_message(*line), std::nullopt) << *line;
  json m = json::parse(*line);
  EXPECT_EQ(m["type"], "error");
  EXPECT_EQ(m["seq"], 0);
  EXPECT_NE(m["message"].get<std::string>().find(what), std::string::npos) << *line;
  EXPECT_FALSE(c.read_line(2s));
  EXPECT_TRUE(c.at_eof());
}

TEST(TrackServerToken, RightTokenStreamsPlainOrJson) {
  TrackServer server(token_config("s3cr\"et"));
  TestClient plain(server.port());
  TestClient as_json(server.port());
  TestClient silent(server.port());  // connected, has not authenticated yet
  ASSERT_TRUE(plain.send_text("s3cr\"et\r\n"));
  ASSERT_TRUE(as_json.send_text(R"({"token":"s3cr\"et"})" "\n"));
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));
  for (int i = 0; i < 5; ++i) server.publish(test_message(i));
  for (auto* c : {&plain, &as_json})
    for (int i = 0; i < 5; ++i) EXPECT_EQ(seq_n(c->read_line().value_or("")), std::make_pair(long(i), long(i)));
  // Until it authenticates a client receives nothing.
  EXPECT_FALSE(silent.read_line(100ms));
  EXPECT_FALSE(silent.at_eof());
  EXPECT_EQ(server.stats().clients_accepted, 2u);
  EXPECT_EQ(server.stats().clients_rejected, 0u);
  // Later input of an authenticated client is discarded as before.
  ASSERT_TRUE(plain.send_text("more\n"));
  server.publish(test_message(5));
  EXPECT_EQ(seq_n(plain.read_line().value_or("")).first, 5);
}

TEST(TrackServerToken, WrongTokenGetsErrorAndIsClosed) {
  TrackServer server(token_config("secret"));
  for (const std::string bad : {"secreT\n", "secret2\n", "\n", R"({"token":7})" "\n", R"({"tok":"secret"})" "\n"}) {
    TestClient c(server.port());
    ASSERT_TRUE(c.send_text(bad));
    expect_error_then_eof(c, "invalid token");
  }
  // A first line longer than any token is refused without waiting for '\n'.
  TestClient huge(server.port());
  ASSERT_TRUE(huge.send_text(std::string(10000, 's')));
  expect_error_then_eof(huge, "invalid token");
  EXPECT_TRUE(wait_until([&] { return server.stats().clients_rejected == 6; }));
  EXPECT_EQ(server.stats().clients_accepted, 0u);
  EXPECT_EQ(server.client_count(), 0u);
  server.publish(test_message(0));
  EXPECT_EQ(server.stats().messages_dropped, 0u);
}

TEST(TrackServerToken, NoTokenWithinTimeoutIsClosed) {
  TrackServer server(token_config("secret", 150));
  TestClient c(server.port());
  auto t0 = std::chrono::steady_clock::now();
  server.publish(test_message(0));  // not delivered: not authenticated
  expect_error_then_eof(c, "no token within 150 ms");
  auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(took, 100ms);
  EXPECT_LT(took, 2s);
  EXPECT_EQ(server.stats().clients_rejected, 1u);
  EXPECT_EQ(server.stats().clients_accepted, 0u);
}

TEST(TrackServerToken, LoopbackBindNeedsNoToken) {
  for (const char* host : {"127.0.0.1", "localhost", "::1", "127.3.4.5"}) {
    ServerConfig c = test_config();
    c.host = host;
    EXPECT_NO_THROW(validate(c)) << host;
  }
  for (const char* host : {"0.0.0.0", "::", "192.0.2.1", "example.com"}) {
    ServerConfig c = test_config();
    c.host = host;
    const std::string m = message_of([&] { validate(c); });
    EXPECT_EQ(m.rfind("server.token: required when server.host is not a loopback address", 0), 0u) << host << ": " << m;
    c.token = "t";
    EXPECT_NO_THROW(validate(c)) << host;
  }
  // Without a token the first line is ordinary (discarded) input.
  TrackServer server(test_config());
  TestClient c(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  ASSERT_TRUE(c.send_text("whatever\n"));
  server.publish(test_message(0));
  EXPECT_EQ(seq_n(c.read_line().value_or("")).first, 0);
}

TEST(TrackServer, PublishRejectsNonObjects) {
  TrackServer server(test_config());
  EXPECT_THROW(server.publish("not json"), std::invalid_argument);
  EXPECT_THROW(server.publish("{\"a\":1}\n{\"b\":2}"), std::invalid_argument);
  EXPECT_THROW(server.publish(""), std::invalid_argument);
  server.publish(test_message(1));  // no clients: fine
  EXPECT_EQ(server.stats().messages_published, 1u);
  EXPECT_TRUE(server.flush(10ms));
}

TEST(TrackServer, DestructionWithStalledClientIsPrompt) {
  ServerConfig cfg = test_config();
  cfg.client_queue = 4;
  cfg.send_buffer_bytes = 4096;
  cfg.slow_client_policy = "drop_oldest";
  auto t0 = std::chrono::steady_clock::now();
  {
    TrackServer server(cfg);
    TestClient stalled(server.port(), 4096);
    ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
    for (int i = 0; i < 100; ++i) server.publish(test_message(i, 4000));
    EXPECT_FALSE(server.flush(10ms));
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
}

}  // namespace
}  // namespace cuetrack
