// run_watch against the real server and against a scripted fake server.
#include <gtest/gtest.h>

#include <future>
#include <sstream>
#include <thread>

#include "net/messages.h"
#include "net/track_server.h"
#include "net/watch.h"
#include "tests/net/test_client.h"

namespace cuetrack {
namespace {

using cuetrack::testing::wait_until;
using namespace std::chrono_literals;

struct WatchResult {
  int rc = -1;
  std::string out, err;
};

std::future<WatchResult> start_watch(const std::string& addr, long max_messages = -1,
                                     const std::string& token = "") {
  return std::async(std::launch::async, [addr, max_messages, token] {
    std::ostringstream out, err;
    WatchResult r;
    r.rc = run_watch(addr, out, err, max_messages, token);
    r.out = out.str();
    r.err = err.str();
    return r;
  });
}

WatchResult finish(std::future<WatchResult>& f) {
  if (f.wait_for(5s) != std::future_status::ready) {
    ADD_FAILURE() << "run_watch did not return";
    std::abort();  // a detached hang would outlive the test; fail loudly
  }
  return f.get();
}

// A one-shot scripted server: accepts one connection on 127.0.0.1, sends
// `script`, then closes.
class FakeServer {
 public:
  explicit FakeServer(std::string script) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::listen(fd_, 1);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this, script = std::move(script)] {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 5000) <= 0) return;
      int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0) return;
      ::send(c, script.data(), script.size(), MSG_NOSIGNAL);
      ::shutdown(c, SHUT_WR);
      char tmp[256];
      while (::recv(c, tmp, sizeof tmp, 0) > 0) {
      }
      ::close(c);
    });
  }
  ~FakeServer() {
    thread_.join();
    ::close(fd_);
  }
  int port() const { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
  std::thread thread_;
};

TEST(Watch, PrintsMessagesFromTheServer) {
  ServerConfig cfg;
  cfg.port = 0;
  TrackServer server(cfg);
  auto f = start_watch("127.0.0.1:" + std::to_string(server.port()));
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));

  FramePacket p;
  p.source = "vtest";
  p.frame = 13;
  p.stage_ms = {0.4, 3.1, 0.8, 0.1, 0.05, 0.05};
  for (int id : {1, 2, 3, 7, 9}) p.tracks.push_back({id, Box{1, 2, 3, 4}, 0.9, TrackState::Tracked});
  server.publish(encode_frame_message(p));
  server.publish(encode_track_end("vtest", 13, TrackEnd{3, 2, 12, 11}));
  server.publish(encode_end_of_stream("vtest", 13));
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(r.out,
            "frame 13  tracks 5  latency 4.5 ms  ids 1 2 3 7 9\n"
            "track 3 ended (frames 2-12, 11 frames)\n"
            "end of stream (vtest, 13 frames)\n");
}

TEST(Watch, StopsAfterMaxMessages) {
  ServerConfig cfg;
  cfg.port = 0;
  TrackServer server(cfg);
  auto f = start_watch("127.0.0.1:" + std::to_string(server.port()), 2);
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  for (int i = 1; i <= 4; ++i) server.publish(encode_track_end("v", i + 1, TrackEnd{i, 1, i, i}));
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 0);
  EXPECT_EQ(r.out, "track 1 ended (frames 1-1, 1 frame)\ntrack 2 ended (frames 1-2, 2 frames)\n");
}

TEST(Watch, ReportsGapsAndSchemaViolations) {
  std::string script = insert_seq(encode_track_end("v", 5, TrackEnd{4, 1, 4, 4}), 0) + "\n" +
                       insert_seq(encode_track_end("v", 6, TrackEnd{5, 2, 5, 4}), 3) + "\n" +
                       R"({"seq":4,"type":"track_end","source":"v","frame":6,"id":-1})" + "\n" +
                       "garbage\n" + insert_seq(encode_end_of_stream("v", 9), 5) + "\n";
  FakeServer fake(script);
  auto f = start_watch("127.0.0.1:" + std::to_string(fake.port()));
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("seq gap: expected 1, got 3 (2 messages missed)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("warning: message 3: id"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("warning: message 4: not valid JSON"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("track 4 ended (frames 1-4, 4 frames)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("end of stream (v, 9 frames)\n"), std::string::npos) << r.out;
}

TEST(Watch, ServerClosingIsACleanEnd) {
  FakeServer fake(insert_seq(encode_track_end("v", 5, TrackEnd{4, 1, 4, 4}), 0) + "\n{\"seq\":1,\"ty");
  auto f = start_watch("127.0.0.1:" + std::to_string(fake.port()));
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("connection closed by server after 1 messages"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("middle of a message"), std::string::npos) << r.err;
}

TEST(Watch, ServerFullIsAnError) {
  ServerConfig cfg;
  cfg.port = 0;
  cfg.max_clients = 1;
  TrackServer server(cfg);
  cuetrack::testing::TestClient first(server.port());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  auto f = start_watch("127.0.0.1:" + std::to_string(server.port()));
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("server error: too many clients"), std::string::npos) << r.err;
}

// The daemon's other two ways in: a token (server.token), and the Unix socket
// (server.unix_path), here together.
TEST(Watch, SendsTheTokenOverTheUnixSocket) {
  ServerConfig cfg;
  cfg.port = 0;
  cfg.token = "s3cret";
  cfg.unix_path = ::testing::TempDir() + "watch_test_" + std::to_string(::getpid()) + ".sock";
  TrackServer server(cfg);
  auto f = start_watch("unix:" + cfg.unix_path, -1, "s3cret");
  // Authenticated clients are the ones counted as connected and fed.
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  server.publish(encode_track_end("v", 3, TrackEnd{1, 1, 2, 2}));
  server.publish(encode_end_of_stream("v", 3));
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_EQ(r.out, "track 1 ended (frames 1-2, 2 frames)\nend of stream (v, 3 frames)\n");
}

TEST(Watch, AWrongTokenIsAnError) {
  ServerConfig cfg;
  cfg.port = 0;
  cfg.token = "s3cret";
  TrackServer server(cfg);
  auto f = start_watch("127.0.0.1:" + std::to_string(server.port()), -1, "guess");
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("server error: authentication failed"), std::string::npos) << r.err;
  std::ostringstream out, err;
  EXPECT_EQ(run_watch("127.0.0.1:" + std::to_string(server.port()), out, err, -1, "two\nlines"), 1);
  EXPECT_EQ(err.str(), "the token must be a single line\n");
}

TEST(Watch, UnixSocketErrors) {
  std::ostringstream out, err;
  EXPECT_EQ(run_watch("unix:", out, err), 1);
  EXPECT_NE(err.str().find("malformed address 'unix:'"), std::string::npos) << err.str();
  std::ostringstream out2, err2;
  const std::string missing = "unix:" + ::testing::TempDir() + "no_such_watch.sock";
  EXPECT_EQ(run_watch(missing, out2, err2), 1);
  EXPECT_EQ(err2.str().rfind("cannot connect to " + missing + ": ", 0), 0u) << err2.str();
}

TEST(Watch, ConnectionRefused) {
  // A port that was just free: bind an ephemeral one, then release it.
  int port;
  {
    ServerConfig cfg;
    cfg.port = 0;
    TrackServer probe(cfg);
    port = probe.port();
  }
  std::ostringstream out, err;
  std::string addr = "127.0.0.1:" + std::to_string(port);
  EXPECT_EQ(run_watch(addr, out, err), 1);
  EXPECT_EQ(err.str().rfind("cannot connect to " + addr + ": ", 0), 0u) << err.str();
  EXPECT_EQ(out.str(), "");
}

TEST(Watch, MalformedAddress) {
  for (const char* addr : {"", "7878", "localhost", "host:", "host:abc", "host:0", "host:65536",
                           "host:123456", "::1:7878", "[::1]7878", "[]:7878"}) {
    std::ostringstream out, err;
    EXPECT_EQ(run_watch(addr, out, err), 1) << addr;
    EXPECT_NE(err.str().find("malformed address"), std::string::npos) << addr << ": " << err.str();
  }
}

// Found with tests/fuzz/watch_fuzz (corpus/watch_fuzz/type_number.txt,
// huge_frame.txt): a non-string "type" let json::type_error escape run_watch
// (std::terminate in `cuetrack watch`), and a float where an integer belongs
// ("frame":1e300) was converted to long: undefined behaviour (UBSan). Both
// are now warnings, and the summary shows "?" for the bad member.
TEST(Watch, MembersOfTheWrongKindAreWarningsNotCrashes) {
  FakeServer fake(std::string(R"({"seq":0,"type":1})") + "\n" +
                  R"({"seq":1,"type":"frame","source":"v","frame":1e300,"latency_ms":{"total":1},"tracks":[{"id":2.5},{"id":7}]})" +
                  "\n" + R"({"seq":2,"type":"track_end","id":1e300,"first_frame":"a","last_frame":3,"length":1})" +
                  "\n" + R"({"seq":3,"type":"end","source":"v","frames":-1e300})" + "\n");
  auto f = start_watch("127.0.0.1:" + std::to_string(fake.port()));
  WatchResult r = finish(f);
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("warning: message 1: type: expected a string"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("warning: message 2: frame: expected an integer"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("frame ?  tracks 2  latency 1.0 ms  ids 7\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("track ? ended (frames ?-3, 1 frame)\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("end of stream (v, ? frames)\n"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace cuetrack
