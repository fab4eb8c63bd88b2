// Shared fakes for the pipeline's stages and a harness that runs the real
// runner (pipeline/pipeline.h) on them: push packets in at one stage,
// collect what comes out in a vector sink.
//
//   PacketSource    a finite source replaying given packets (detections and all)
//   ManualSource    a live source the test feeds frame by frame (push / close)
//   ScriptedDetector  detections per frame from a function or from the packets;
//                   optionally costs time on a FakeClock, or holds a frame
//                   until the test releases it
//   VectorSink      keeps a copy of every packet (pixels dropped) and the finish() call
//   run_pipeline()  one run of the real Pipeline on these, returns the summary
//
//   std::vector<FramePacket> in = packets_from_mot(rows, 640, 480);
//   VectorSink out;
//   run_pipeline(harness_stages(in, make_tracker(cfg), out));   // the tracker stage under test
//   out.packets()  // what the tracker reported, frame by frame
//
// Everything here is thread-safe where the runner calls it from its own
// threads (the live source, the sink) and the test reads at the same time.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "core/clock.h"
#include "core/mot_format.h"
#include "pipeline/association/tracker.h"
#include "pipeline/detection/detector.h"
#include "pipeline/features/appearance.h"
#include "pipeline/pipeline.h"

namespace testing_util {

using cuetrack::Clock;
using cuetrack::Detection;
using cuetrack::FramePacket;

// Bounds how long a harness helper waits for the code under test (real
// time): a failure bound only, never a measure; reaching it fails the test.
inline constexpr std::chrono::seconds kHarnessPatience{20};

// A finite source: the given packets in order (read on demand), then the end.
class PacketSource final : public cuetrack::FrameSource {
 public:
  explicit PacketSource(std::vector<FramePacket> packets, bool live = false)
      : packets_(std::move(packets)), live_(live) {}
  bool read(FramePacket& p) override {
    if (next_ >= packets_.size()) return false;
    p = packets_[next_++];
    return true;
  }
  bool live() const override { return live_; }
  double fps() const override { return 0; }
  std::string describe() const override { return "packets"; }

 private:
  std::vector<FramePacket> packets_;
  bool live_;
  std::size_t next_ = 0;
};

// Pixel-less 64x48 frames 1..n, read on demand (finite).
class CountingSource final : public cuetrack::FrameSource {
 public:
  explicit CountingSource(int n) : n_(n) {}
  bool read(FramePacket& p) override {
    if (next_ > n_) return false;
    p.frame = next_++;
    p.width = 64;
    p.height = 48;
    return true;
  }
  bool live() const override { return false; }
  double fps() const override { return 0; }
  std::string describe() const override { return "counting"; }
  int reads() const { return next_ - 1; }

 private:
  int n_;
  int next_ = 1;
};

// n pixel-less 64x48 packets numbered 1..n.
inline std::vector<FramePacket> numbered_packets(int n) {
  std::vector<FramePacket> v(std::size_t(std::max(n, 0)));
  for (int i = 0; i < n; ++i) {
    v[std::size_t(i)].frame = i + 1;
    v[std::size_t(i)].width = 64;
    v[std::size_t(i)].height = 48;
  }
  return v;
}

// One pixel-less packet per frame 1..last (last: the highest frame of
// `rows` when 0), each with the rows of its frame as detections.
inline std::vector<FramePacket> packets_from_mot(const std::vector<cuetrack::MotRow>& rows, int width, int height,
                                                 int last = 0) {
  for (const auto& r : rows) last = std::max(last, r.frame);
  std::vector<FramePacket> v = numbered_packets(last);
  for (FramePacket& p : v) p.width = width, p.height = height;
  for (const auto& r : rows)
    if (r.frame >= 1 && r.frame <= last) v[std::size_t(r.frame - 1)].detections.push_back(Detection{r.box, r.conf, {}});
  return v;
}

// A live source the test drives: push() hands it a frame (stamped with
// `clock` at that moment, as a camera stamps its grab), close() ends it.
// read() blocks until a frame is there or the source is closed/interrupted.
class ManualSource final : public cuetrack::FrameSource {
 public:
  explicit ManualSource(const Clock& clock = cuetrack::steady_clock()) : clock_(clock) {}

  void push(int frame) {
    FramePacket p;
    p.frame = frame;
    p.width = 64;
    p.height = 48;
    p.capture_steady_ns = clock_.now_ns();
    std::lock_guard lk(mu_);  // notified under the lock: the run may end and free us right after
    q_.push_back(std::move(p));
    ++pushed_;
    cv_.notify_all();
  }
  void close() {
    std::lock_guard lk(mu_);
    closed_ = true;
    cv_.notify_all();
  }
  // Waits until the reader took every pushed frame and came back for more:
  // the frames so far are past read() (in the runner's live queue or later).
  // False after kHarnessPatience.
  bool await_taken() {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, kHarnessPatience, [&] { return q_.empty() && waiting_ && taken_ == pushed_; });
  }

  bool read(FramePacket& p) override {
    std::unique_lock lk(mu_);
    waiting_ = true;
    cv_.notify_all();
    cv_.wait(lk, [&] { return !q_.empty() || closed_; });
    waiting_ = false;
    if (q_.empty()) return false;
    p = std::move(q_.front());
    q_.pop_front();
    ++taken_;
    return true;
  }
  bool live() const override { return true; }
  double fps() const override { return 0; }
  std::string describe() const override { return "manual"; }
  void interrupt() override { close(); }

 private:
  const Clock& clock_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<FramePacket> q_;
  bool closed_ = false, waiting_ = false;
  int pushed_ = 0, taken_ = 0;
};

// Detections per frame: from `script(frame)`, or none. With cost() each
// detect() advances a fake clock by that much (the stage "takes" that time,
// exactly); with hold(frame) the detect() of that frame blocks until
// release(frame).
class ScriptedDetector final : public cuetrack::Detector {
 public:
  using Script = std::function<std::vector<Detection>(int frame)>;
  explicit ScriptedDetector(Script script = {}) : script_(std::move(script)) {}
  // The detections each packet carries, by frame number.
  static std::unique_ptr<ScriptedDetector> from_packets(const std::vector<FramePacket>& packets) {
    std::map<int, std::vector<Detection>> by_frame;
    for (const FramePacket& p : packets) by_frame[p.frame] = p.detections;
    return std::make_unique<ScriptedDetector>([by_frame](int f) {
      auto it = by_frame.find(f);
      return it == by_frame.end() ? std::vector<Detection>{} : it->second;
    });
  }

  template <class Fake>
  ScriptedDetector& cost(Fake& clock, Clock::duration each) {
    advance_ = [&clock, each] { clock.advance(each); };
    return *this;
  }
  ScriptedDetector& hold(int frame) {
    std::lock_guard lk(mu_);
    held_.insert(frame);
    return *this;
  }
  // Waits until detect() of `frame` is blocked in its hold. False after kHarnessPatience.
  bool await_held(int frame) {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, kHarnessPatience, [&] { return holding_ == frame; });
  }
  void release(int frame) {
    std::lock_guard lk(mu_);  // notified under the lock: the run may end and free us right after
    held_.erase(frame);
    cv_.notify_all();
  }
  // Releases every hold (a test that failed half-way can still end its run).
  void release_all() {
    std::lock_guard lk(mu_);
    held_.clear();
    cv_.notify_all();
  }
  int calls() const { return calls_.load(); }

  std::vector<Detection> detect(const cv::Mat&, int frame) override {
    ++calls_;
    {
      std::unique_lock lk(mu_);
      if (held_.count(frame)) {
        holding_ = frame;
        cv_.notify_all();
        cv_.wait(lk, [&] { return !held_.count(frame); });
        holding_ = 0;
      }
    }
    if (advance_) advance_();
    return script_ ? script_(frame) : std::vector<Detection>{};
  }
  std::string name() const override { return "scripted"; }

 private:
  Script script_;
  std::function<void()> advance_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::set<int> held_;
  int holding_ = 0;
  std::atomic<int> calls_{0};
};

// A tracker that reports nothing: for tests of the other stages.
class NullTracker final : public cuetrack::Tracker {
 public:
  void update(FramePacket& p) override {
    p.tracks.clear();
    p.ended.clear();
  }
  void finish(FramePacket&) override {}
  cuetrack::TrackerSnapshot snapshot() const override { return {}; }
  void restore(const cuetrack::TrackerSnapshot&) override {}
};

// Keeps a copy of every packet it is given (without pixels), in order, and
// what finish() said.
class VectorSink final : public cuetrack::FrameSink {
 public:
  struct Finish {
    std::string source;
    int last_frame = 0, frames = 0;
    std::vector<cuetrack::TrackEnd> ended;
  };
  // `on_consume` runs after each packet is stored (e.g. to stop the run).
  explicit VectorSink(std::function<void(const FramePacket&)> on_consume = {}) : on_consume_(std::move(on_consume)) {}

  void consume(const FramePacket& p) override {
    FramePacket copy = p;
    copy.image = cv::Mat();
    {
      std::lock_guard lk(mu_);
      packets_.push_back(std::move(copy));
    }
    cv_.notify_all();
    if (on_consume_) on_consume_(p);
  }
  void finish(const std::string& source, int last_frame, int frames,
              const std::vector<cuetrack::TrackEnd>& ended) override {
    std::lock_guard lk(mu_);
    finished_ = Finish{source, last_frame, frames, ended};
    ++finish_calls_;
  }

  std::vector<FramePacket> packets() const {
    std::lock_guard lk(mu_);
    return packets_;
  }
  std::vector<int> frames() const {
    std::lock_guard lk(mu_);
    std::vector<int> f;
    for (const FramePacket& p : packets_) f.push_back(p.frame);
    return f;
  }
  std::optional<Finish> finished() const {
    std::lock_guard lk(mu_);
    return finished_;
  }
  int finish_calls() const {
    std::lock_guard lk(mu_);
    return finish_calls_;
  }
  // Waits until `n` packets arrived. False after kHarnessPatience.
  bool await(std::size_t n) const {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, kHarnessPatience, [&] { return packets_.size() >= n; });
  }

 private:
  std::function<void(const FramePacket&)> on_consume_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::vector<FramePacket> packets_;
  std::optional<Finish> finished_;
  int finish_calls_ = 0;
};

// Stages that replay `packets` (their detections through a ScriptedDetector)
// into `tracker` (NullTracker when null) and collect the result in `sink`.
inline cuetrack::PipelineStages harness_stages(const std::vector<FramePacket>& packets,
                                               std::unique_ptr<cuetrack::Tracker> tracker, VectorSink& sink,
                                               const std::string& name = "harness") {
  cuetrack::PipelineStages st;
  st.name = name;
  st.source = std::make_unique<PacketSource>(packets);
  st.detector = ScriptedDetector::from_packets(packets);
  st.tracker = tracker ? std::move(tracker) : std::make_unique<NullTracker>();
  st.sinks = {&sink};
  return st;
}

// One run of the real runner to its end (or until `stop`).
inline cuetrack::RunSummary run_pipeline(cuetrack::PipelineStages st, cuetrack::PipelineConfig cfg = {},
                                         const std::atomic<bool>* stop = nullptr) {
  cuetrack::Pipeline p(cfg, std::move(st));
  static const std::atomic<bool> never{false};
  return p.run(stop ? *stop : never);
}

}  // namespace testing_util
