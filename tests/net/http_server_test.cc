// The HTTP server on loopback with real clients: status endpoints against a
// fake StatusProvider, errors (404, 405, bad config, port in use, too many
// clients) and the viewer WebSocket (frames after consume(), rate limit,
// nothing encoded without viewers, a stalled viewer never blocking consume()).
#include "net/http_server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "tests/net/http_fake_status.h"
#include "tests/net/http_test_client.h"
#include "tests/support/input_error.h"
#include "tests/support/fake_clock.h"

namespace cuetrack {
namespace {

using namespace std::chrono_literals;
using testing::HttpReply;
using testing::WsClient;
using testing::fake_status;
using testing::http_request;
using cuetrack::testing::message_of;
using testing::parse_metrics;
namespace http = testing::http;

HttpConfig test_config() {
  HttpConfig c;
  c.port = 0;
  c.viewer_fps = 60;
  return c;
}

// Polls `pred` every millisecond for up to `timeout`.
template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout = 3000ms * testing_util::kSanitizerSlowdown) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

FramePacket packet(int frame, int w = 320, int h = 240, bool pixels = true) {
  FramePacket p;
  p.source = "cam1";
  p.frame = frame;
  p.capture_unix_ns = 1765680000000000000 + std::int64_t(frame) * 40000000;
  p.width = w;
  p.height = h;
  if (pixels) {
    p.image = cv::Mat(h, w, CV_8UC3, cv::Scalar(30, 60, 90));
    cv::rectangle(p.image, cv::Rect(10 + frame % 50, 20, 40, 80), cv::Scalar(255, 255, 255), cv::FILLED);
  }
  TrackOutput t;
  t.id = 7;
  t.box = Box{10.0 + frame % 50, 20, 40, 80};
  t.score = 0.9;
  p.tracks.push_back(t);
  p.stage_ms = {0.5, 3.0, 1.0, 0.2, 0.1, 0.05};
  return p;
}

TEST(HttpServer, MetricsFromTheStatusProvider) {
  std::atomic<int> calls{0};
  HttpServer srv(test_config(), [&] {
    ++calls;
    return fake_status();
  });
  ASSERT_GT(srv.port(), 0);
  HttpReply r = http_request(srv.port(), "/metrics");
  ASSERT_EQ(r.status, 200) << r.error;
  EXPECT_EQ(r.headers["content-type"], "text/plain; version=0.0.4; charset=utf-8");
  auto m = parse_metrics(r.body);
  ASSERT_TRUE(m.errors.empty()) << m.errors.front();
  EXPECT_EQ(m.value("cuetrack_frames_total", {{"source", "cam1"}}), 1200);
  EXPECT_EQ(m.value("cuetrack_stage_latency_seconds_count", {{"source", "cam1"}, {"stage", "detection"}}), 12);
  EXPECT_EQ(m.value("cuetrack_http_requests_total", {}), 1);  // this request, counted before rendering
  EXPECT_EQ(calls.load(), 1);
  // A query string does not change the route.
  EXPECT_EQ(http_request(srv.port(), "/metrics?x=1").status, 200);
}

TEST(HttpServer, HealthzOkAndUnhealthy) {
  std::atomic<bool> healthy{true};
  HttpServer srv(test_config(), [&] {
    DaemonStatus st = fake_status();
    if (!healthy) {
      st.feeds[0].state = "reconnecting";
      st.feeds[0].source.last_error = "timeout";
    }
    return st;
  });
  HttpReply ok = http_request(srv.port(), "/healthz");
  EXPECT_EQ(ok.status, 200) << ok.error;
  EXPECT_EQ(ok.body, "ok\n");
  healthy = false;
  HttpReply bad = http_request(srv.port(), "/healthz");
  EXPECT_EQ(bad.status, 503);
  EXPECT_EQ(bad.body, "feed \"cam1\" is reconnecting: timeout\n");
}

TEST(HttpServer, StatusProviderFailureIs503NotACrash) {
  HttpServer srv(test_config(), []() -> DaemonStatus { throw std::runtime_error("daemon is shutting down"); });
  HttpReply r = http_request(srv.port(), "/healthz");
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(r.body, "status unavailable: daemon is shutting down\n");
  HttpServer none(test_config(), nullptr);
  EXPECT_EQ(http_request(none.port(), "/metrics").status, 503);
}

TEST(HttpServer, ApiSourcesJson) {
  HttpServer srv(test_config(), [] { return fake_status(); });
  HttpReply r = http_request(srv.port(), "/api/sources");
  ASSERT_EQ(r.status, 200) << r.error;
  EXPECT_EQ(r.headers["content-type"], "application/json");
  auto j = nlohmann::json::parse(r.body);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["name"], "cam1");
  EXPECT_EQ(j[0]["frames"], 1200);
  EXPECT_EQ(j[1]["state"], "ended");
}

TEST(HttpServer, ViewerPageAndAssetsAreEmbedded) {
  HttpServer srv(test_config(), [] { return fake_status(); });
  HttpReply page = http_request(srv.port(), "/");
  ASSERT_EQ(page.status, 200) << page.error;
  EXPECT_EQ(page.headers["content-type"], "text/html; charset=utf-8");
  EXPECT_NE(page.body.find("<script src=\"/viewer.js\">"), std::string::npos);
  HttpReply js = http_request(srv.port(), "/viewer.js");
  EXPECT_EQ(js.status, 200);
  EXPECT_EQ(js.headers["content-type"], "text/javascript; charset=utf-8");
  EXPECT_NE(js.body.find("new WebSocket"), std::string::npos);
  EXPECT_EQ(http_request(srv.port(), "/viewer.css").status, 200);
  HttpReply head = http_request(srv.port(), "/", http::verb::head);
  EXPECT_EQ(head.status, 200);
  EXPECT_EQ(head.headers["content-length"], std::to_string(page.body.size()));
  EXPECT_TRUE(head.body.empty());
}

TEST(HttpServer, UnknownPathsAndMethods) {
  HttpServer srv(test_config(), [] { return fake_status(); });
  HttpReply nf = http_request(srv.port(), "/nope");
  EXPECT_EQ(nf.status, 404);
  EXPECT_EQ(nf.body, "not found: /nope\n");
  EXPECT_EQ(http_request(srv.port(), "/metrics/extra").status, 404);
  HttpReply post = http_request(srv.port(), "/metrics", http::verb::post);
  EXPECT_EQ(post.status, 405);
  EXPECT_EQ(post.headers["allow"], "GET, HEAD");
  EXPECT_EQ(http_request(srv.port(), "/ws").status, 426);  // not an upgrade
  WsClient unknown(srv.port(), "/ws/nosuchfeed");
  EXPECT_FALSE(unknown.open());
  EXPECT_EQ(unknown.handshake_status(), 404);
}

TEST(HttpServer, MalformedRequestGets400AndServerKeepsServing) {
  HttpServer srv(test_config(), [] { return fake_status(); });
  {
    testing::asio::io_context io;
    testing::tcp::socket s(io);
    s.connect({testing::asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(srv.port())});
    std::string junk = "THIS IS NOT HTTP\r\n\r\n";
    testing::asio::write(s, testing::asio::buffer(junk));
    std::string reply;
    testing::beast::error_code ec;
    char buf[512];
    s.non_blocking(false);
    struct timeval tv{3, 0};
    ::setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    for (;;) {
      std::size_t n = s.read_some(testing::asio::buffer(buf), ec);
      if (ec || n == 0) break;
      reply.append(buf, n);
    }
    EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << reply;
  }
  EXPECT_EQ(http_request(srv.port(), "/healthz").status, 200);
}

TEST(HttpServer, TooManyClientsGet503) {
  HttpConfig c = test_config();
  c.max_clients = 1;
  HttpServer srv(c, [] { return fake_status(); });
  WsClient hold(srv.port());  // holds the one slot
  ASSERT_TRUE(hold.open()) << hold.error();
  HttpReply r = http_request(srv.port(), "/healthz");
  EXPECT_EQ(r.status, 503);
  EXPECT_EQ(r.body, "too many clients\r\n");
  EXPECT_EQ(srv.stats().clients_rejected, 1u);
  hold.close_socket();
  EXPECT_TRUE(wait_until([&] { return http_request(srv.port(), "/healthz").status == 200; }));
}

TEST(HttpServer, ConfigErrorsNameTheKey) {
  // The defaults with one change: the error starts with its key.
  auto expect_key = [](const std::function<void(HttpConfig&)>& edit, const std::string& key) {
    HttpConfig c;
    edit(c);
    const std::string m = message_of([&] { validate(c); });
    EXPECT_EQ(m.rfind(key + ":", 0), 0u) << m;
  };
  EXPECT_NO_THROW(validate(HttpConfig{}));
  expect_key([](HttpConfig& c) { c.port = 70000; }, "http.port");
  expect_key([](HttpConfig& c) { c.viewer_fps = 0; }, "http.viewer_fps");
  expect_key([](HttpConfig& c) { c.jpeg_quality = 101; }, "http.jpeg_quality");
  expect_key([](HttpConfig& c) { c.max_clients = 0; }, "http.max_clients");
  expect_key([](HttpConfig& c) { c.host = ""; }, "http.host");
  expect_key([](HttpConfig& c) { c.viewer_max_width = 5; }, "http.viewer_max_width");
  expect_key([](HttpConfig& c) { c.viewer_trail = -1; }, "http.viewer_trail");

  HttpServer first(test_config(), nullptr);
  HttpConfig same = test_config();
  same.port = first.port();
  const std::string in_use = message_of([&] { HttpServer second(same, nullptr); });
  EXPECT_EQ(in_use.rfind("http.port: cannot listen on 127.0.0.1:", 0), 0u) << in_use;
  HttpConfig bad_host = test_config();
  bad_host.host = "no.such.host.invalid";
  EXPECT_THROW(HttpServer(bad_host, nullptr), InputError);
}

TEST(HttpServer, DisabledBindsNothingAndSinksAcceptFrames) {
  HttpConfig c = test_config();
  c.enabled = false;
  HttpServer srv(c, nullptr);
  EXPECT_EQ(srv.port(), 0);
  FrameSink& sink = srv.viewer_sink("cam1");
  sink.consume(packet(1));
  sink.finish("cam1", 1, 1, {});
  EXPECT_EQ(srv.stats().viewer_frames_encoded, 0u);
}

TEST(HttpViewer, WebSocketDeliversFramesAfterConsume) {
  testing_util::FakeClock clock;  // the rate limit's: each frame comes 20 ms after the last on it
  HttpServer srv(test_config(), [] { return fake_status(); }, clock);
  FrameSink& sink = srv.viewer_sink("cam1");
  EXPECT_EQ(&sink, &srv.viewer_sink("cam1"));
  WsClient ws(srv.port(), "/ws");
  ASSERT_TRUE(ws.open()) << ws.error();
  ASSERT_TRUE(wait_until([&] { return srv.stats().viewers == 1; }));

  int got_frame = 0;
  for (int f = 1; f <= 3; ++f) {
    sink.consume(packet(f));
    auto m = ws.read_viewer();
    ASSERT_TRUE(m) << ws.error();
    auto j = nlohmann::json::parse(m->json);
    EXPECT_EQ(j["type"], "frame");
    EXPECT_EQ(j["source"], "cam1");
    got_frame = j["frame"];
    EXPECT_EQ(got_frame, f);
    EXPECT_EQ(j["width"], 320);
    EXPECT_EQ(j["height"], 240);
    ASSERT_EQ(j["tracks"].size(), 1u);
    EXPECT_EQ(j["tracks"][0]["id"], 7);
    EXPECT_NEAR(j["latency_ms"]["total"].get<double>(), 4.85, 1e-9);
    // The trail of id 7: one foot point per frame so far.
    ASSERT_EQ(j["trails"]["7"].size(), std::size_t(f));
    EXPECT_NEAR(j["trails"]["7"].back()[0].get<double>(), 10 + f % 50 + 20, 0.05);
    EXPECT_NEAR(j["trails"]["7"].back()[1].get<double>(), 100, 0.05);
    std::vector<unsigned char> bytes(m->jpeg.begin(), m->jpeg.end());
    cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << "not a JPEG";
    EXPECT_EQ(img.cols, 320);
    EXPECT_EQ(img.rows, 240);
    clock.advance(20ms);  // > 1/60 s: the next frame passes the rate limit
  }
  EXPECT_EQ(srv.stats().viewer_frames_encoded, 3u);
  EXPECT_TRUE(wait_until([&] { return srv.stats().viewer_frames_sent == 3; }));

  // End of stream reaches the viewer after the last frame.
  sink.finish("cam1", 3, 3, {});
  auto end = ws.read_viewer();
  ASSERT_TRUE(end) << ws.error();
  auto j = nlohmann::json::parse(end->json);
  EXPECT_EQ(j["type"], "end");
  EXPECT_EQ(j["frames"], 3);
  EXPECT_TRUE(end->jpeg.empty());
}

TEST(HttpViewer, PixelLessFramesLargeFramesAndPerFeedSockets) {
  HttpConfig c = test_config();
  c.viewer_max_width = 160;
  HttpServer srv(c, [] { return fake_status(); });
  FrameSink& cam = srv.viewer_sink("cam1");
  FrameSink& det = srv.viewer_sink("dets only");
  WsClient only_det(srv.port(), "/ws/dets%20only");
  ASSERT_TRUE(only_det.open()) << only_det.error();
  WsClient only_cam(srv.port(), "/ws/cam1");
  ASSERT_TRUE(only_cam.open()) << only_cam.error();
  ASSERT_TRUE(wait_until([&] { return srv.stats().viewers == 2; }));

  FramePacket d = packet(5, 1920, 1080, false);
  d.source = "dets only";
  det.consume(d);
  cam.consume(packet(9));
  auto m = only_det.read_viewer();
  ASSERT_TRUE(m) << only_det.error();
  auto j = nlohmann::json::parse(m->json);
  EXPECT_EQ(j["source"], "dets only");
  EXPECT_EQ(j["frame"], 5);
  EXPECT_EQ(j["width"], 1920);
  EXPECT_TRUE(m->jpeg.empty());
  // The cam1 viewer gets cam1's frame, scaled down to viewer_max_width.
  auto mc = only_cam.read_viewer();
  ASSERT_TRUE(mc) << only_cam.error();
  EXPECT_EQ(nlohmann::json::parse(mc->json)["source"], "cam1");
  std::vector<unsigned char> bytes(mc->jpeg.begin(), mc->jpeg.end());
  cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 160);
  EXPECT_EQ(img.rows, 120);
  // The dets-only viewer saw nothing of cam1.
  EXPECT_FALSE(only_det.read_viewer(300ms));
}

TEST(HttpViewer, NothingEncodedWithoutViewersAndLateViewerGetsLatest) {
  // Frames 20 ms apart on the rate limit's clock (> 1/60 s): each would pass it, were anyone watching.
  testing_util::FakeClock clock;
  HttpServer srv(test_config(), [] { return fake_status(); }, clock);
  FrameSink& sink = srv.viewer_sink("cam1");
  for (int f = 1; f <= 20; ++f) {
    sink.consume(packet(f));
    clock.advance(20ms);
  }
  std::this_thread::sleep_for(50ms);  // real time for the encoder thread, were it handed anything
  EXPECT_EQ(srv.stats().viewer_frames_encoded, 0u);

  WsClient ws(srv.port());
  ASSERT_TRUE(ws.open());
  ASSERT_TRUE(wait_until([&] { return srv.stats().viewers == 1; }));
  sink.consume(packet(21));
  auto m = ws.read_viewer();
  ASSERT_TRUE(m) << ws.error();
  EXPECT_EQ(nlohmann::json::parse(m->json)["frame"], 21);
  // A viewer connecting later first gets the latest frame already encoded.
  WsClient late(srv.port());
  ASSERT_TRUE(late.open());
  auto l = late.read_viewer();
  ASSERT_TRUE(l) << late.error();
  EXPECT_EQ(nlohmann::json::parse(l->json)["frame"], 21);
  // Viewers leaving: encoding stops again.
  ws.close_socket();
  late.close_socket();
  ASSERT_TRUE(wait_until([&] { return srv.stats().viewers == 0; }));
  const auto encoded = srv.stats().viewer_frames_encoded;
  for (int f = 22; f <= 30; ++f) {
    clock.advance(20ms);
    sink.consume(packet(f));
  }
  std::this_thread::sleep_for(50ms);  // real time for the encoder thread, as above
  EXPECT_EQ(srv.stats().viewer_frames_encoded, encoded);
}

TEST(HttpViewer, RateLimitedToViewerFps) {
  HttpConfig c = test_config();
  c.viewer_fps = 5;
  testing_util::FakeClock clock;  // the rate limit's clock: frames come 5 ms apart on it, exactly
  HttpServer srv(c, [] { return fake_status(); }, clock);
  FrameSink& sink = srv.viewer_sink("cam1");
  WsClient ws(srv.port());
  ASSERT_TRUE(ws.open());
  ASSERT_TRUE(wait_until([&] { return srv.stats().viewers == 1; }));
  // 201 frames over 1 s of the clock (200 a second): the viewer gets one
  // every 200 ms, the first at once: frames 1, 41, 81, 121, 161 and 201.
  // After each of those the test lets the encoder take it, so none is
  // replaced by a later one (a slow encoder's drop is another test).
  std::uint64_t handed = 0;
  for (int f = 1; f <= 201; ++f) {
    sink.consume(packet(f));
    if ((f - 1) % 40 == 0) {
      ++handed;
      ASSERT_TRUE(wait_until([&] { return srv.stats().viewer_frames_encoded == handed; })) << "frame " << f;
    }
    clock.advance(5ms);
  }
  EXPECT_EQ(srv.stats().viewer_frames_encoded, 6u);
  EXPECT_EQ(srv.stats().viewer_frames_dropped, 0u);
  for (int k = 0; k < 6; ++k) {
    auto m = ws.read_viewer();
    ASSERT_TRUE(m) << ws.error();
    const auto j = nlohmann::json::parse(m->json);
    EXPECT_EQ(j["frame"].get<int>(), 1 + 40 * k);
    // The pipeline rate (200 a second on the clock), not the viewer rate (5).
    if (k > 0) {
      EXPECT_DOUBLE_EQ(j["hz"].get<double>(), 200.0) << "frame " << j["frame"];
    }
  }
}

TEST(HttpViewer, StalledViewerNeverBlocksConsumeNorOtherViewers) {
  // The rate limit's clock moves 10 ms a frame: every other frame (60 of them) is handed to the
  // encoder, however slow this build runs.
  testing_util::FakeClock clock;
  HttpServer srv(test_config(), [] { return fake_status(); }, clock);
  FrameSink& sink = srv.viewer_sink("cam1");
  WsClient stalled(srv.port(), "/ws", 4096);  // connects, then never reads
  ASSERT_TRUE(stalled.open()) << stalled.error();
  WsClient fast(srv.port(), "/ws");
  ASSERT_TRUE(fast.open()) << fast.error();
  ASSERT_TRUE(wait_until([&] { return srv.stats().viewers == 2; }));

  // Noisy 640x480 frames: ~100+ kB JPEGs, so the stalled socket fills at once.
  cv::Mat noise(480, 640, CV_8UC3);
  cv::randu(noise, cv::Scalar::all(0), cv::Scalar::all(255));
  std::atomic<bool> done{false};
  std::atomic<int> fast_frames{0};
  std::thread reader([&] {
    while (!done) {
      auto m = fast.read_viewer(500ms * testing_util::kSanitizerSlowdown);  // a timeout closes the client
      if (m) ++fast_frames;
      else if (!fast.open()) break;
    }
  });
  std::chrono::steady_clock::duration worst{}, in_consume{};
  for (int f = 1; f <= 120; ++f) {
    FramePacket p = packet(f, 640, 480);
    p.image = noise.clone();
    const auto a = std::chrono::steady_clock::now();
    sink.consume(p);
    const auto took = std::chrono::steady_clock::now() - a;
    worst = std::max(worst, took);
    in_consume += took;
    clock.advance(10ms);
    std::this_thread::sleep_for(10ms);  // real time for the encoder and the sockets
  }
  std::this_thread::sleep_for(200ms);
  done = true;
  reader.join();
  // consume() only copies the frame: far below a frame period, even on a
  // loaded machine (blocking on the stalled viewer would take seconds).
  // Sanitizer builds run this code several times slower (tests/support/sanitizer.h).
  const int slow = testing_util::kSanitizerSlowdown;
  EXPECT_LT(worst, 200ms * slow) << std::chrono::duration<double, std::milli>(worst).count() << " ms";
  EXPECT_LT(in_consume / 120, 20ms * slow) << std::chrono::duration<double, std::milli>(in_consume / 120).count() << " ms";
  const auto st = srv.stats();
  EXPECT_GT(st.viewer_frames_encoded, 20u);
  EXPECT_GT(st.viewer_frames_dropped, 0u);  // the stalled viewer's frames were replaced
  EXPECT_GT(fast_frames.load(), 20);        // the other viewer kept receiving
}

}  // namespace
}  // namespace cuetrack
