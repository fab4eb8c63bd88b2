#include "pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include "core/error.h"
#include "core/tsan.h"
#include "pipeline/association/tracker.h"
#include "pipeline/detection/detector.h"
#include "pipeline/features/appearance.h"

namespace cuetrack {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

// Runs a stage's work so that a thread waiting inside it for its own parallel
// loops (the CNN's crops, OpenCV's optical flow) runs only their tasks, never
// another frame's stage: a serial stage then takes its own time, not that
// plus a features stage it stole, and a frame's latency is its own work.
template <class F>
void isolated(F&& f) {
  tbb::this_task_arena::isolate(std::forward<F>(f));
}

// Releases `key` however the stage returns (core/tsan.h).
struct ReleaseOnExit {
  const void* key;
  ~ReleaseOnExit() { tsan_release(key); }
};

// Reads a live source on its own thread; keeps the newest `capacity` frames.
class LiveQueue {
 public:
  LiveQueue(FrameSource& src, std::size_t capacity, std::atomic<std::uint64_t>* counter)
      : src_(src), capacity_(capacity), counter_(counter) {
    thread_ = std::thread([this] { loop(); });
  }
  ~LiveQueue() {
    {
      std::lock_guard lk(mu_);
      closing_ = true;
    }
    cv_.notify_all();
    src_.interrupt();  // a source waiting to reconnect must not hold up a stop
    thread_.join();
  }
  // Blocks until a frame is ready or the source ended; false at the end.
  bool pop(FramePacket& p, const std::atomic<bool>& stop) {
    std::unique_lock lk(mu_);
    while (q_.empty() && !ended_ && !stop.load()) cv_.wait_for(lk, std::chrono::milliseconds(50));
    if (q_.empty()) return false;
    p = std::move(q_.front());
    q_.pop_front();
    return true;
  }
  std::uint64_t dropped() const {
    std::lock_guard lk(mu_);
    return dropped_;
  }

  void rethrow_if_failed() {
    std::lock_guard lk(mu_);
    if (error_) std::rethrow_exception(error_);
  }

 private:
  void loop() {
    try {
      while (true) {
        {
          std::lock_guard lk(mu_);
          if (closing_) break;
        }
        FramePacket p;
        if (!src_.read(p)) break;
        std::lock_guard lk(mu_);
        if (q_.size() >= capacity_) {
          q_.pop_front();
          ++dropped_;
          if (counter_) counter_->fetch_add(1);
        }
        q_.push_back(std::move(p));
        cv_.notify_one();
      }
    } catch (...) {
      std::lock_guard lk(mu_);
      error_ = std::current_exception();
    }
    std::lock_guard lk(mu_);
    ended_ = true;
    cv_.notify_all();
  }

  FrameSource& src_;
  std::size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<FramePacket> q_;
  std::uint64_t dropped_ = 0;
  bool ended_ = false, closing_ = false;
  std::exception_ptr error_;
  std::atomic<std::uint64_t>* counter_ = nullptr;
  std::thread thread_;  // last: starts after every other member is ready
};

}  // namespace

Pipeline::Pipeline(const PipelineConfig& cfg, PipelineStages stages) : cfg_(cfg), st_(std::move(stages)) {
  validate(cfg_);
  if (!st_.source || !st_.detector || !st_.tracker) throw std::invalid_argument("Pipeline: source, detector and tracker are required");
}

Pipeline::~Pipeline() = default;

PipelineSnapshot Pipeline::snapshot() const {
  std::lock_guard lk(snap_mu_);
  PipelineSnapshot s = snap_;
  s.dropped = dropped_.load();
  return s;
}

namespace {
// ThreadSanitizer keys (core/tsan.h), used by address only, never read: the
// start and the end of every run's stage bodies (Pipeline::run).
const char kRunStart = 0;
const char kRunEnd = 0;
}  // namespace

RunSummary Pipeline::run(const std::atomic<bool>& stop) {
  RunSummary sum;
  std::unique_ptr<LiveQueue> live;
  if (st_.source->live()) live = std::make_unique<LiveQueue>(*st_.source, std::size_t(cfg_.live_queue), &dropped_);
  const std::string& source_name = st_.name;
  const auto t0 = Clock::now();
  int last_frame = 0;
  // Segments (FramePacket::segment): the input stage renumbers them from 0
  // and starts a new one where the source bumped its own or where a frame
  // number does not increase; the track stage ends every target at a new
  // segment before the tracker sees its first frame.
  int src_segment = 0, src_last_frame = 0, segment = 0;
  bool src_started = false;
  int track_segment = 0, track_last_frame = 0;

  // TSan cannot see oneTBB's handoffs (core/tsan.h): each serial stage
  // acquires its own key (its state across frames, and what the caller set
  // up) and every stage passes the packet on with a release on it.
  const void* const k_input = st_.source.get();
  const void* const k_detect = st_.detector.get();
  const void* const k_features = this;  // the caller's setup only: parallel stage
  const void* const k_track = st_.tracker.get();
  const void* const k_output = &sum;
  for (const void* k : {k_input, k_detect, k_features, k_track, k_output}) tsan_release(k);
  // Every stage body starts after this thread's setup (the closures and the
  // locals they capture: kRunStart) and ends before this thread goes on,
  // however the run ends, a throwing stage included (kRunEnd).
  struct StageScope {
    StageScope() { tsan_acquire(&kRunStart); }
    ~StageScope() { tsan_release(&kRunEnd); }
  };

  // The packets between the input and the output stage. A stage that throws
  // cancels the pipeline, and oneTBB drops the packets it holds between
  // stages without running the next one: they are freed here, after the
  // run (found by LeakSanitizer: a full disk for the results file leaked
  // the 3 other frames in flight).
  struct InFlight {
    std::mutex mu;
    std::vector<FramePacket*> packets;
    ~InFlight() {
      for (FramePacket* p : packets) delete p;
    }
    void add(FramePacket* p) {
      std::lock_guard lk(mu);
      packets.push_back(p);
    }
    void remove(FramePacket* p) {
      std::lock_guard lk(mu);
      auto it = std::find(packets.begin(), packets.end(), p);
      if (it == packets.end()) return;
      *it = packets.back();
      packets.pop_back();
    }
  } in_flight;
  in_flight.packets.reserve(std::size_t(cfg_.max_in_flight));

  auto input = [&](tbb::flow_control& fc) -> FramePacket* {
    const StageScope scope;
    tsan_acquire(k_input);
    const ReleaseOnExit done{k_input};
    if (stop.load()) {
      fc.stop();
      return nullptr;
    }
    auto p = std::make_unique<FramePacket>();
    const auto t = Clock::now();
    bool ok;
    if (live) {
      ok = live->pop(*p, stop);
      if (!ok) live->rethrow_if_failed();
    } else {
      ok = st_.source->read(*p);
    }
    if (!ok) {
      fc.stop();
      return nullptr;
    }
    p->source = st_.name;
    if (src_started && (p->segment != src_segment || p->frame <= src_last_frame)) ++segment;
    src_started = true;
    src_segment = p->segment;
    src_last_frame = p->frame;
    p->segment = segment;
    // Live frames: from the moment the frame was grabbed, queue wait included.
    p->stage_ms[int(Stage::Capture)] =
        live ? double(steady_ns() - p->capture_steady_ns) / 1e6 : ms_since(t);
    in_flight.add(p.get());
    tsan_release(p.get());
    return p.release();
  };
  auto detect = [&](FramePacket* p) -> FramePacket* {
    const StageScope scope;
    tsan_acquire(k_detect), tsan_acquire(p);
    const auto t = Clock::now();
    isolated([&] { p->detections = st_.detector->detect(p->image, p->frame); });
    p->stage_ms[int(Stage::Detection)] = ms_since(t);
    tsan_release(k_detect), tsan_release(p);
    return p;
  };
  auto features = [&](FramePacket* p) -> FramePacket* {
    const StageScope scope;
    tsan_acquire(k_features), tsan_acquire(p);
    const auto t = Clock::now();
    if (st_.features && p->has_pixels()) isolated([&] { st_.features->extract(p->image, p->detections); });
    p->stage_ms[int(Stage::Features)] = ms_since(t);
    tsan_release(p);
    return p;
  };
  auto track = [&](FramePacket* p) -> FramePacket* {
    const StageScope scope;
    tsan_acquire(k_track), tsan_acquire(p);
    isolated([&] {  // records scoring and association times itself
      if (p->segment != track_segment) {
        // The previous segment's targets end now, reported with this packet.
        FramePacket wrap;
        wrap.source = p->source;
        wrap.frame = track_last_frame;
        wrap.segment = track_segment;
        st_.tracker->finish(wrap);
        track_segment = p->segment;
        st_.tracker->update(*p);
        p->ended.insert(p->ended.begin(), wrap.ended.begin(), wrap.ended.end());
      } else {
        st_.tracker->update(*p);
      }
    });
    track_last_frame = p->frame;
    tsan_release(k_track), tsan_release(p);
    return p;
  };
  auto output = [&](FramePacket* p) {
    const StageScope scope;
    tsan_acquire(k_output), tsan_acquire(p);
    const ReleaseOnExit done{k_output};
    in_flight.remove(p);
    std::unique_ptr<FramePacket> own(p);
    const auto t = Clock::now();
    own->stage_ms[int(Stage::Output)] = 0;
    for (FrameSink* s : st_.sinks) s->consume(*own);
    own->stage_ms[int(Stage::Output)] = ms_since(t);
    sum.latency.add(*own);
    last_frame = own->frame;
    ++sum.frames;
    frames_done_.fetch_add(1);
    int tracked = 0;
    for (const TrackOutput& t : own->tracks) tracked += t.state == TrackState::Tracked;
    std::lock_guard lk(snap_mu_);
    snap_.frames = sum.frames;
    snap_.last_frame = own->frame;
    snap_.last_capture_unix_ns = own->capture_unix_ns;
    snap_.tracks = tracked;
    snap_.latency.add(*own);
  };

  tbb::task_arena arena(cfg_.threads);
  try {
    arena.execute([&] {
      const tbb::filter<void, void> chain =
          tbb::make_filter<void, FramePacket*>(tbb::filter_mode::serial_in_order, input) &
          tbb::make_filter<FramePacket*, FramePacket*>(tbb::filter_mode::serial_in_order, detect) &
          tbb::make_filter<FramePacket*, FramePacket*>(tbb::filter_mode::parallel, features) &
          tbb::make_filter<FramePacket*, FramePacket*>(tbb::filter_mode::serial_in_order, track) &
          tbb::make_filter<FramePacket*, void>(tbb::filter_mode::serial_in_order, output);
      tsan_release(&kRunStart);
      tbb::parallel_pipeline(std::size_t(cfg_.max_in_flight), chain);
    });
  } catch (...) {
    tsan_acquire(&kRunEnd);
    throw;
  }
  tsan_acquire(&kRunEnd);
  for (const void* k : {k_input, k_detect, k_track, k_output}) tsan_acquire(k);

  // End of stream: every target still alive ends now.
  FramePacket last;
  last.frame = last_frame;
  st_.tracker->finish(last);
  for (FrameSink* s : st_.sinks) s->finish(source_name, last_frame, sum.frames, last.ended);

  sum.last_frame = last_frame;
  sum.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  sum.hz = sum.seconds > 0 ? sum.frames / sum.seconds : 0;
  if (live) sum.dropped = live->dropped();
  return sum;
}

}  // namespace cuetrack
