// TrackServer's Unix domain socket (server.unix_path) against real blocking
// AF_UNIX clients. Socket files live in a per-test directory under /tmp.
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "net/messages.h"
#include "net/track_server.h"
#include "tests/net/test_client.h"
#include "tests/support/input_error.h"

namespace cuetrack {
namespace {

namespace fs = std::filesystem;
using cuetrack::testing::TestClient;
using cuetrack::testing::message_of;
using cuetrack::testing::wait_until;
using nlohmann::json;
using namespace std::chrono_literals;

class UnixSocketTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/cuetrack-unix-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    path_ = dir_ + "/stream.sock";
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  ServerConfig config() const {
    ServerConfig c;
    c.port = 0;
    c.unix_path = path_;
    return c;
  }
  std::string dir_, path_;
};

std::string test_message(int n, std::size_t pad = 0) {
  return R"({"type":"test","n":)" + std::to_string(n) + R"(,"pad":")" + std::string(pad, 'x') + "\"}";
}

long seq_of(const std::optional<std::string>& line) {
  if (!line) return -1;
  json m = json::parse(*line, nullptr, false);
  return m.is_object() && m.contains("seq") ? m["seq"].get<long>() : -1;
}

TEST_F(UnixSocketTest, ServesTheSameStreamAsTcp) {
  {
    TrackServer server(config());
    struct stat st {};
    ASSERT_EQ(::lstat(path_.c_str(), &st), 0);
    EXPECT_TRUE(S_ISSOCK(st.st_mode));
    EXPECT_EQ(st.st_mode & 0777, 0660u);

    TestClient u(path_);
    ASSERT_TRUE(u.connected());
    TestClient t(server.port());
    ASSERT_TRUE(t.connected());
    ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));
    for (int i = 0; i < 200; ++i) server.publish(test_message(i, 50));
    for (int i = 0; i < 200; ++i) {
      EXPECT_EQ(u.read_line(), insert_seq(test_message(i, 50), i)) << i;
      EXPECT_EQ(t.read_line(), insert_seq(test_message(i, 50), i)) << i;
    }
    EXPECT_TRUE(server.flush(1s));
    EXPECT_EQ(server.stats().clients_accepted, 2u);
    // A Unix client leaving frees its slot like a TCP one.
    ASSERT_TRUE(u.send_text("ignored input\n"));
  }
  // Removed on shutdown.
  EXPECT_FALSE(fs::exists(fs::symlink_status(path_)));
}

TEST_F(UnixSocketTest, StaleSocketFileIsReplaced) {
  // A socket file nobody listens on (a crashed daemon's leftover).
  int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path_.c_str(), sizeof a.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ::close(fd);
  ASSERT_TRUE(fs::exists(fs::symlink_status(path_)));

  TrackServer server(config());
  TestClient u(path_);
  ASSERT_TRUE(u.connected());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  server.publish(test_message(0));
  EXPECT_EQ(seq_of(u.read_line()), 0);
}

TEST_F(UnixSocketTest, LiveSocketOrOtherFileIsNotTakenOver) {
  auto expect_unix_error = [&](const std::string& what) {
    const std::string msg = message_of([&] { TrackServer s(config()); });
    EXPECT_EQ(msg.rfind("server.unix_path:", 0), 0u) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  };
  {
    // Someone else listening on the path (not a TrackServer of ours).
    int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path_.c_str(), sizeof a.sun_path - 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    ASSERT_EQ(::listen(fd, 4), 0);
    expect_unix_error("another process is serving on it");
    EXPECT_TRUE(fs::exists(fs::symlink_status(path_)));  // untouched
    ::close(fd);
    fs::remove(path_);
  }
  {
    std::ofstream(path_) << "precious";
  }
  expect_unix_error("not a socket");
  std::ifstream in(path_);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");
}

// Config reload builds the new server before destroying the old one: the
// new one takes the path over, the old one keeps its clients and does not
// remove the new file.
TEST_F(UnixSocketTest, NewServerInThisProcessTakesThePathOver) {
  auto old_server = std::make_unique<TrackServer>(config());
  TestClient old_client(path_);
  ASSERT_TRUE(wait_until([&] { return old_server->client_count() == 1; }));
  TrackServer new_server(config());
  TestClient new_client(path_);
  ASSERT_TRUE(wait_until([&] { return new_server.client_count() == 1; }));
  EXPECT_EQ(old_server->client_count(), 1u);
  old_server->publish(test_message(0));
  EXPECT_EQ(seq_of(old_client.read_line()), 0);
  old_server.reset();
  EXPECT_TRUE(fs::exists(fs::symlink_status(path_)));
  new_server.publish(test_message(1));
  EXPECT_EQ(seq_of(new_client.read_line()), 0);
  TestClient later(path_);
  EXPECT_TRUE(later.connected());
  ASSERT_TRUE(wait_until([&] { return new_server.client_count() == 2; }));
}

TEST_F(UnixSocketTest, BadPathsNameTheKey) {
  auto expect_key = [](ServerConfig c) {
    const std::string m = message_of([&] { TrackServer s(c); });
    EXPECT_EQ(m.rfind("server.unix_path:", 0), 0u) << c.unix_path << ": " << m;
  };
  ServerConfig c = config();
  c.unix_path = dir_ + "/missing/dir/stream.sock";
  expect_key(c);
  c.unix_path = "/tmp/" + std::string(200, 'x');
  expect_key(c);
  EXPECT_THROW(validate(c), InputError);
}

TEST_F(UnixSocketTest, TokenAndMaxClientsApplyAcrossTransports) {
  ServerConfig c = config();
  c.token = "tok";
  c.max_clients = 2;
  TrackServer server(c);
  TestClient good(path_);
  ASSERT_TRUE(good.send_text("tok\n"));
  TestClient bad(path_);
  ASSERT_TRUE(bad.send_text("nope\n"));
  auto err = bad.read_line();
  ASSERT_TRUE(err);
  EXPECT_EQ(json::parse(*err)["type"], "error");
  EXPECT_FALSE(bad.read_line(2s));
  EXPECT_TRUE(bad.at_eof());
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  TestClient tcp(server.port());
  ASSERT_TRUE(tcp.send_text("tok\n"));
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 2; }));
  // Third client over either transport: server full.
  TestClient extra(path_);
  auto full = extra.read_line();
  ASSERT_TRUE(full);
  EXPECT_NE(full->find("too many clients"), std::string::npos) << *full;
  server.publish(test_message(0));
  EXPECT_EQ(seq_of(good.read_line()), 0);
  EXPECT_EQ(seq_of(tcp.read_line()), 0);
  EXPECT_EQ(server.stats().clients_rejected, 2u);
}

TEST_F(UnixSocketTest, SlowUnixClientIsDisconnected) {
  ServerConfig c = config();
  c.client_queue = 8;
  c.send_buffer_bytes = 4096;
  TrackServer server(c);
  TestClient stalled(path_);
  ASSERT_TRUE(wait_until([&] { return server.client_count() == 1; }));
  for (int i = 0; i < 2000 && server.client_count() == 1; ++i) server.publish(test_message(i, 4000));
  EXPECT_TRUE(wait_until([&] { return server.client_count() == 0; }));
  EXPECT_EQ(server.stats().clients_disconnected_slow, 1u);
}

}  // namespace
}  // namespace cuetrack
