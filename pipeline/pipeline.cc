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

// Runs a stage's work so that a thread waiting inside it for its own parallel
// loops (the CNN's crops, OpenCV's optical flow) runs only their tasks, never
// another frame's stage: a serial stage then takes its own time, not that
// plus a features stage it stole, and a frame's latency is its own work.
template <class F>
void isolated(F&& f) {
  tbb::this_task_arena::isolate(std::forward<F>(f));
}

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
  // `stop` is a flag nobody notifies (a signal handler sets it): it is
  // polled every 50 ms of real time, on any clock, as a stop must be seen.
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
  st_.tracker->set_clock(*st_.clock);  // its scoring time on the stage clock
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

// TSan cannot see oneTBB's hand-overs (core/tsan.h). Every stage body runs
// inside one of these, so the hand-overs are told in this one place:
//   - the body starts after the run's setup on the calling thread (the
//     closures and the locals they capture: kRunStart) and ends before that
//     thread goes on, however the run ends, a throwing stage included
//     (kRunEnd);
//   - a serial stage acquires its own key (its state across frames, and
//     what the caller set up) and releases it however it returns; the
//     parallel stage only acquires (its bodies run side by side: releasing
//     would hide a race between two of them);
//   - the packet comes from the stage before (acquire) and goes on to the
//     next one (pass_on, a release).
class StageScope {
 public:
  // Acquires the run's start before anything else: the stage's key and
  // every other capture are locals of the run's setup, so they are read
  // only after this (enter()).
  StageScope() { tsan_acquire(&kRunStart); }
  void enter(const void* key, bool serial, FramePacket* p) {
    key_ = key;
    serial_ = serial;
    tsan_acquire(key_);
    if (p) tsan_acquire(p);
  }
  ~StageScope() {
    if (serial_) tsan_release(key_);
    tsan_release(&kRunEnd);
  }
  StageScope(const StageScope&) = delete;
  StageScope& operator=(const StageScope&) = delete;
  static FramePacket* pass_on(FramePacket* p) {
    tsan_release(p);
    return p;
  }

 private:
  const void* key_ = nullptr;
  bool serial_ = false;
};

}  // namespace

RunSummary Pipeline::run(const std::atomic<bool>& stop) {
  RunSummary sum;
  const Clock& clock = *st_.clock;
  std::unique_ptr<LiveQueue> live;
  if (st_.source->live()) live = std::make_unique<LiveQueue>(*st_.source, std::size_t(cfg_.live_queue), &dropped_);
  const std::string& source_name = st_.name;
  const auto t0 = clock.now();
  int last_frame = 0;
  // Segments (FramePacket::segment): the input stage renumbers them from 0
  // and starts a new one where the source bumped its own or where a frame
  // number does not increase; the track stage ends every target at a new
  // segment before the tracker sees its first frame.
  int src_segment = 0, src_last_frame = 0, segment = 0;
  bool src_started = false;
  int track_segment = 0, track_last_frame = 0;

  // Each serial stage's TSan key (StageScope); the parallel stage's key
  // stands for the caller's setup only.
  const void* const k_input = st_.source.get();
  const void* const k_detect = st_.detector.get();
  const void* const k_features = this;
  const void* const k_track = st_.tracker.get();
  const void* const k_output = &sum;
  for (const void* k : {k_input, k_detect, k_features, k_track, k_output}) tsan_release(k);

  // Stage timing, for every stage but capture (timed by the input stage:
  // a live frame's time counts from its grab) and association (the rest of
  // the tracker's update beside its own scoring time).
  auto timed = [&clock](FramePacket& p, Stage s, auto&& body) {
    const auto t = clock.now();
    body();
    p.stage_ms[int(s)] = clock.ms_since(t);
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
    StageScope scope;
    scope.enter(k_input, true, nullptr);
    if (stop.load()) {
      fc.stop();
      return nullptr;
    }
    auto p = std::make_unique<FramePacket>();
    const auto t = clock.now();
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
        live ? double(clock.now_ns() - p->capture_steady_ns) / 1e6 : clock.ms_since(t);
    in_flight.add(p.get());
    return StageScope::pass_on(p.release());
  };
  auto detect = [&](FramePacket* p) -> FramePacket* {
    StageScope scope;
    scope.enter(k_detect, true, p);
    timed(*p, Stage::Detection, [&] { isolated([&] { p->detections = st_.detector->detect(p->image, p->frame); }); });
    return StageScope::pass_on(p);
  };
  auto features = [&](FramePacket* p) -> FramePacket* {
    StageScope scope;
    scope.enter(k_features, false, p);
    timed(*p, Stage::Features, [&] {
      if (st_.features && p->has_pixels()) isolated([&] { st_.features->extract(p->image, p->detections); });
    });
    return StageScope::pass_on(p);
  };
  auto track = [&](FramePacket* p) -> FramePacket* {
    StageScope scope;
    scope.enter(k_track, true, p);
    p->stage_ms[int(Stage::Scoring)] = 0;
    timed(*p, Stage::Association, [&] {
      isolated([&] {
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
    });
    // The tracker booked its scoring time; association is the rest.
    double& assoc = p->stage_ms[int(Stage::Association)];
    assoc = std::max(0.0, assoc - p->stage_ms[int(Stage::Scoring)]);
    track_last_frame = p->frame;
    return StageScope::pass_on(p);
  };
  auto output = [&](FramePacket* p) {
    StageScope scope;
    scope.enter(k_output, true, p);
    in_flight.remove(p);
    std::unique_ptr<FramePacket> own(p);
    own->stage_ms[int(Stage::Output)] = 0;  // what the sinks see
    timed(*own, Stage::Output, [&] {
      for (FrameSink* s : st_.sinks) s->consume(*own);
    });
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
  sum.seconds = std::chrono::duration<double>(clock.now() - t0).count();
  sum.hz = sum.seconds > 0 ? sum.frames / sum.seconds : 0;
  if (live) sum.dropped = live->dropped();
  return sum;
}

}  // namespace cuetrack
