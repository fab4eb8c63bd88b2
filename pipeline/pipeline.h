// The stage pipeline on oneTBB, one instance per source.
//
//   capture --> detection --> features --> scoring+association --> output
//   (serial)    (serial)      (parallel)   (serial, tracker)         (serial)
//
// At most `max_in_flight` frames are inside the pipeline at once. Policy
// for a consumer slower than the feed:
//   * finite sources (files, folders) are read on demand: nothing is dropped;
//   * live sources (cameras, streams) are read by their own thread into a
//     queue of `live_queue` frames; when it is full the oldest frame is
//     dropped and counted, so the pipeline always works on recent frames.
// Every packet records the milliseconds spent in each stage; "capture"
// includes the time a live frame waited in the queue. The runner times every
// stage itself, on PipelineStages::clock (the tracker only books its scoring
// share: association is the rest of its update()), and tells ThreadSanitizer
// about oneTBB's hand-overs between stages (core/tsan.h) in the same place.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/clock.h"
#include "core/options.h"
#include "pipeline/capture/source.h"
#include "pipeline/latency_stats.h"
#include "pipeline/output/sink.h"

namespace cuetrack {

class Detector;
class AppearanceExtractor;
class Tracker;

struct PipelineConfig {
  int max_in_flight = 4;
  int live_queue = 2;
  int threads = 2;

  template <class V>
  void visit(V& v) {
    v.field("max_in_flight", max_in_flight, closed(1, 1024), "frames inside the pipeline at once");
    v.field("live_queue", live_queue, closed(1, 1024),
            "frames buffered from a live source before the oldest is dropped (counted)");
    v.field("threads", threads, closed(1, 256), "worker threads of the feed's task arena");
  }
  bool operator==(const PipelineConfig&) const = default;
};

struct PipelineStages {
  std::string name;  // source name carried by every packet
  std::unique_ptr<FrameSource> source;
  std::unique_ptr<Detector> detector;
  std::unique_ptr<AppearanceExtractor> features;  // may be null (appearance off)
  std::unique_ptr<Tracker> tracker;
  std::vector<FrameSink*> sinks;  // not owned; called in order from the output stage
  // Stage times and live frames' queue wait are measured on this clock; a
  // live source stamps capture_steady_ns on the same one (the real sources:
  // the steady clock). Tests pass a fake clock (tests/support/fake_clock.h).
  const Clock* clock = &steady_clock();
};

struct RunSummary {
  int frames = 0;
  int last_frame = 0;
  double seconds = 0;
  double hz = 0;
  std::uint64_t dropped = 0;  // live frames dropped because the pipeline was behind
  LatencyStats latency;
};

// A consistent view of a running pipeline, for metrics.
struct PipelineSnapshot {
  int frames = 0;
  int last_frame = 0;
  std::int64_t last_capture_unix_ns = 0;
  int tracks = 0;             // Tracked targets in the last frame
  std::uint64_t dropped = 0;  // live frames dropped so far
  LatencyStats latency;
};

class Pipeline {
 public:
  // Throws InputError for out-of-range config values (naming pipeline.<key>).
  Pipeline(const PipelineConfig& cfg, PipelineStages stages);
  ~Pipeline();
  // Runs until the source ends or `stop` becomes true, then drains the
  // frames in flight, ends the remaining tracks and finishes the sinks.
  // Exceptions from stages (bad input, write failures) propagate.
  RunSummary run(const std::atomic<bool>& stop);
  // Frames processed so far (safe to read from another thread).
  int frames_done() const { return frames_done_.load(); }
  // Safe to call from another thread while run() is going.
  PipelineSnapshot snapshot() const;
  // The source's connection state (thread-safe).
  SourceHealth source_health() const { return st_.source->health(); }

 private:
  PipelineConfig cfg_;
  PipelineStages st_;
  std::atomic<int> frames_done_{0};
  mutable std::mutex snap_mu_;
  PipelineSnapshot snap_;                 // guarded by snap_mu_
  std::atomic<std::uint64_t> dropped_{0};
};

// Throws InputError naming the first bad key ("pipeline.threads: ...").
inline void validate(const PipelineConfig& cfg) { validate_options("pipeline", cfg); }

}  // namespace cuetrack
