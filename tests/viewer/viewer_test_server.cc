// Serves the live viewer with synthetic feeds for the browser test
// (tests/viewer/run.sh): "synthetic" has pixels (three coloured walkers on a
// gradient), "detections-only" has none. Prints "PORT <n>" on stdout once
// listening, then runs until stdin reaches EOF or --seconds have passed.
//
//   viewer_test_server [--port N] [--seconds S] [--fps F]
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <string>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "net/http_server.h"

namespace {

using namespace cuetrack;
using Steady = std::chrono::steady_clock;

struct Feed {
  std::string name;
  bool pixels;
  int width, height;
  std::mutex mu;
  FeedStatus status;  // guarded by mu
};

FramePacket make_frame(const Feed& f, int frame) {
  FramePacket p;
  p.source = f.name;
  p.frame = frame;
  p.capture_unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::system_clock::now().time_since_epoch()).count();
  p.width = f.width;
  p.height = f.height;
  if (f.pixels) {
    p.image = cv::Mat(f.height, f.width, CV_8UC3);
    for (int y = 0; y < f.height; ++y)
      p.image.row(y).setTo(cv::Scalar(40 + 60.0 * y / f.height, 50, 30 + 40.0 * y / f.height));
  }
  for (int k = 0; k < 3; ++k) {
    const double t = frame * 0.05 + k * 2.1;
    TrackOutput tr;
    tr.id = k + 1;
    const double bw = f.width * 0.08, bh = f.height * 0.35;
    tr.box = Box{(0.5 + 0.38 * std::sin(t)) * f.width - bw / 2, (0.3 + 0.1 * k + 0.08 * std::sin(1.7 * t)) * f.height, bw, bh};
    tr.score = 0.8;
    tr.state = k == 2 && frame % 40 < 10 ? TrackState::Lost : TrackState::Tracked;
    if (f.pixels)
      cv::rectangle(p.image, cv::Rect(int(tr.box.x), int(tr.box.y), int(bw), int(bh)),
                    cv::Scalar(90 + 50 * k, 170, 220 - 60 * k), cv::FILLED);
    p.tracks.push_back(tr);
  }
  p.stage_ms = {0.4, 6.5 + (frame % 7) * 0.3, 1.1, 0.2, 0.1, 0.05};
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  int port = 0, seconds = 120, fps = 15;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (k == "--port") port = v;
    else if (k == "--seconds") seconds = v;
    else if (k == "--fps") fps = v;
    else {
      std::fprintf(stderr, "viewer_test_server: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (fps < 1 || fps > 100 || seconds < 1) {
    std::fprintf(stderr, "viewer_test_server: --fps must be 1..100 and --seconds >= 1\n");
    return 2;
  }
  Feed feeds[2];
  feeds[0].name = "synthetic";
  feeds[0].pixels = true;
  feeds[0].width = 640;
  feeds[0].height = 360;
  feeds[1].name = "detections-only";
  feeds[1].pixels = false;
  feeds[1].width = 768;
  feeds[1].height = 576;
  for (Feed& f : feeds) {
    f.status.name = f.name;
    f.status.uri = f.pixels ? "synthetic://walkers" : "synthetic://det.txt";
    f.status.kind = f.pixels ? "video" : "mot";
    f.status.state = "running";
  }
  const auto started = Steady::now();
  try {
    HttpConfig cfg;
    cfg.port = port;
    cfg.viewer_fps = 10;
    HttpServer server(cfg, [&] {
      DaemonStatus st;
      for (Feed& f : feeds) {
        std::lock_guard lock(f.mu);
        st.feeds.push_back(f.status);
      }
      st.uptime_s = std::chrono::duration<double>(Steady::now() - started).count();
      return st;
    });
    std::printf("PORT %d\n", server.port());
    std::fflush(stdout);

    std::atomic<bool> stop{false};
    std::thread producer([&] {
      FrameSink& s0 = server.viewer_sink(feeds[0].name);
      FrameSink& s1 = server.viewer_sink(feeds[1].name);
      const auto period = std::chrono::microseconds(1000000 / fps);
      auto next = Steady::now();
      for (int frame = 1; !stop; ++frame) {
        for (int i = 0; i < 2; ++i) {
          FramePacket p = make_frame(feeds[i], frame);
          (i == 0 ? s0 : s1).consume(p);
          std::lock_guard lock(feeds[i].mu);
          FeedStatus& st = feeds[i].status;
          st.frames = std::uint64_t(frame);
          st.last_frame = frame;
          st.last_frame_unix_ns = p.capture_unix_ns;
          st.fps = fps;
          st.tracks = 0;
          for (const auto& t : p.tracks) st.tracks += t.state == TrackState::Tracked;
          st.latency.add(p);
        }
        // Behind after a stall (a loaded machine)? Go on from now rather than
        // catch up in a burst, which the viewer would show as a rate above fps.
        next = std::max(next + period, Steady::now());
        std::this_thread::sleep_until(next);
      }
    });
    // Until stdin closes (the test runner went away) or the time is up.
    const auto deadline = started + std::chrono::seconds(seconds);
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Steady::now()).count();
      if (left <= 0) break;
      pollfd pfd{0, POLLIN, 0};
      const int r = ::poll(&pfd, 1, int(std::min<long long>(left, 500)));
      if (r > 0) {
        char buf[256];
        if (::read(0, buf, sizeof buf) <= 0) break;
      }
    }
    stop = true;
    producer.join();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "viewer_test_server: %s\n", e.what());
    return 1;
  }
  return 0;
}
