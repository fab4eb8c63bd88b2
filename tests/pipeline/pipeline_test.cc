// The runner's contract: frame order, per-stage timing (on a fake clock:
// exact times, no sleeping), the back-pressure policy (live sources drop the
// oldest and count it; finite sources never drop), stop, and segments. The
// stages are the shared fakes of tests/support/pipeline_harness.h.
#include "pipeline/pipeline.h"

#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <thread>

#include "pipeline/association/tracker.h"
#include "pipeline/detection/detector.h"
#include "pipeline/features/appearance.h"
#include "tests/support/fake_clock.h"
#include "tests/support/pipeline_harness.h"

using namespace cuetrack;
using namespace std::chrono_literals;
using testing_util::CountingSource;
using testing_util::FakeClock;
using testing_util::ManualSource;
using testing_util::ScriptedDetector;
using testing_util::VectorSink;

namespace {

std::vector<Detection> one_box(int frame) {
  Detection d;
  d.box = {double(frame), 10, 10, 20};
  return {d};
}

// A live run on its own thread: the test feeds `source` and steers `detector`.
struct LiveRun {
  FakeClock clock;
  ManualSource* source = nullptr;
  ScriptedDetector* detector = nullptr;
  VectorSink sink;
  RunSummary summary;
  std::thread thread;

  explicit LiveRun(PipelineConfig cfg) {
    PipelineStages st;
    st.name = "live";
    auto src = std::make_unique<ManualSource>(clock);
    auto det = std::make_unique<ScriptedDetector>(one_box);
    source = src.get();
    detector = det.get();
    st.source = std::move(src);
    st.detector = std::move(det);
    st.tracker = make_tracker(TrackerConfig{});
    st.sinks = {&sink};
    st.clock = &clock;
    thread = std::thread([this, cfg, st = std::move(st)]() mutable { summary = testing_util::run_pipeline(std::move(st), cfg); });
  }
  // Ends the feed and waits for the run to drain. The run owns the source
  // and the detector and ends only after close(): nothing touches them after.
  RunSummary finish() {
    detector->release_all();
    source->close();
    thread.join();
    return summary;
  }
  ~LiveRun() {
    if (thread.joinable()) finish();
  }
};

}  // namespace

TEST(Pipeline, FiniteSourceNeverDropsAndKeepsOrder) {
  FakeClock clock;
  VectorSink sink;
  PipelineStages st;
  st.name = "fake";
  st.source = std::make_unique<CountingSource>(40);
  auto det = std::make_unique<ScriptedDetector>(one_box);
  det->cost(clock, 2ms);  // every detection takes 2 ms of the clock, exactly
  st.detector = std::move(det);
  st.tracker = make_tracker(TrackerConfig{});
  st.sinks = {&sink};
  st.clock = &clock;
  const RunSummary s = testing_util::run_pipeline(std::move(st));
  EXPECT_EQ(s.frames, 40);
  EXPECT_EQ(s.dropped, 0u);
  const auto packets = sink.packets();
  ASSERT_EQ(packets.size(), 40u);
  for (int i = 0; i < 40; ++i) {
    const FramePacket& p = packets[std::size_t(i)];
    EXPECT_EQ(p.frame, i + 1);
    EXPECT_EQ(p.source, "fake");
    EXPECT_EQ(p.detections.size(), 1u);
    // The runner timed the stage on the clock: the detector's 2 ms and nothing else.
    EXPECT_DOUBLE_EQ(p.stage_ms[int(Stage::Detection)], 2.0) << p.frame;
  }
  ASSERT_TRUE(sink.finished());
  EXPECT_EQ(sink.finished()->last_frame, 40);
  EXPECT_EQ(sink.finished()->frames, 40);
  EXPECT_EQ(sink.finish_calls(), 1);
  EXPECT_NEAR(s.latency.stage[int(Stage::Detection)].quantile(0.5), 2.0, 2.0 * 0.02);
  EXPECT_EQ(s.latency.total.count(), 40u);
  EXPECT_DOUBLE_EQ(s.seconds, 0.080);  // the run's time is the clock's too
}

TEST(Pipeline, TrackerStageBooksScoringAndTheRestAsAssociation) {
  FakeClock clock;
  // A tracker whose update takes 5 ms of the clock, 2 of them scoring.
  class TimedTracker final : public Tracker {
   public:
    explicit TimedTracker(FakeClock& c) : c_(c) {}
    void update(FramePacket& p) override {
      c_.advance(5ms);
      p.stage_ms[int(Stage::Scoring)] = 2.0;
    }
    void finish(FramePacket&) override {}
    TrackerSnapshot snapshot() const override { return {}; }
    void restore(const TrackerSnapshot&) override {}

   private:
    FakeClock& c_;
  };
  VectorSink sink;
  PipelineStages st = testing_util::harness_stages(testing_util::numbered_packets(3), std::make_unique<TimedTracker>(clock), sink);
  st.clock = &clock;
  testing_util::run_pipeline(std::move(st));
  const auto packets = sink.packets();
  ASSERT_EQ(packets.size(), 3u);
  for (const FramePacket& p : packets) {
    EXPECT_DOUBLE_EQ(p.stage_ms[int(Stage::Scoring)], 2.0);
    EXPECT_DOUBLE_EQ(p.stage_ms[int(Stage::Association)], 3.0);
  }
}

TEST(Pipeline, LiveSourceDropsTheOldestAndCountsThem) {
  PipelineConfig cfg;
  cfg.live_queue = 2;
  cfg.max_in_flight = 1;  // frame 1 in the pipeline, the rest waits in the queue
  LiveRun run(cfg);
  const auto t0 = run.clock.now();
  run.detector->hold(1);
  run.source->push(1);
  ASSERT_TRUE(run.detector->await_held(1));
  // Frames 2..6 arrive a millisecond apart while frame 1 is being detected:
  // the 2-frame queue keeps the newest, 5 and 6.
  for (int f = 2; f <= 6; ++f) {
    run.clock.advance(1ms);
    run.source->push(f);
  }
  ASSERT_TRUE(run.source->await_taken());
  run.clock.advance(10ms);  // t0 + 15 ms
  run.detector->release(1);
  const RunSummary s = run.finish();
  EXPECT_EQ(run.sink.frames(), (std::vector<int>{1, 5, 6}));
  EXPECT_EQ(s.dropped, 3u);
  EXPECT_EQ(std::uint64_t(s.frames) + s.dropped, 6u) << "every frame is either processed or counted as dropped";
  const auto packets = run.sink.packets();
  ASSERT_EQ(packets.size(), 3u);
  // Frame 1 was detected from t0 to t0 + 15 ms; 5 and 6 (grabbed at t0 + 4
  // and + 5 ms) waited in the queue until then: their capture time.
  EXPECT_DOUBLE_EQ(packets[0].stage_ms[int(Stage::Detection)], 15.0);
  EXPECT_DOUBLE_EQ(packets[0].stage_ms[int(Stage::Capture)], 0.0);
  EXPECT_DOUBLE_EQ(packets[1].stage_ms[int(Stage::Capture)], 11.0);
  EXPECT_DOUBLE_EQ(packets[2].stage_ms[int(Stage::Capture)], 10.0);
  EXPECT_DOUBLE_EQ(packets[1].stage_ms[int(Stage::Detection)], 0.0);
  EXPECT_EQ(run.clock.now() - t0, 15ms);
}

TEST(Pipeline, LiveSourceThatKeepsUpDropsNothing) {
  PipelineConfig cfg;
  cfg.live_queue = 3;
  cfg.max_in_flight = 1;
  LiveRun run(cfg);
  // Frames a millisecond apart; every 4th one takes 3 ms to detect, so a
  // backlog of 3 frames builds up behind it: exactly what the queue holds.
  constexpr int kBursts = 5;
  for (int b = 0; b < kBursts; ++b) {
    const int first = 4 * b + 1;
    run.detector->hold(first);
    run.source->push(first);
    ASSERT_TRUE(run.detector->await_held(first)) << first;
    for (int k = 1; k <= 3; ++k) {
      run.clock.advance(1ms);
      run.source->push(first + k);
    }
    ASSERT_TRUE(run.source->await_taken());
    run.detector->release(first);
    ASSERT_TRUE(run.sink.await(std::size_t(4 * (b + 1)))) << "burst " << b;
    run.clock.advance(1ms);
  }
  const RunSummary s = run.finish();
  EXPECT_EQ(s.frames, 4 * kBursts);
  EXPECT_EQ(s.dropped, 0u);
  const auto packets = run.sink.packets();
  ASSERT_EQ(packets.size(), std::size_t(4 * kBursts));
  for (int i = 0; i < 4 * kBursts; ++i) {
    const FramePacket& p = packets[std::size_t(i)];
    EXPECT_EQ(p.frame, i + 1);
    // Frame first+k was grabbed k ms after `first` and taken 3 ms after it.
    const int k = i % 4;
    EXPECT_DOUBLE_EQ(p.stage_ms[int(Stage::Capture)], double(k == 0 ? 0 : 3 - k)) << p.frame;
    EXPECT_DOUBLE_EQ(p.stage_ms[int(Stage::Detection)], k == 0 ? 3.0 : 0.0) << p.frame;
  }
}

TEST(Pipeline, StopEndsTheRunAndFinishesSinks) {
  std::atomic<bool> stop{false};
  VectorSink sink([&](const FramePacket& p) {
    if (p.frame == 10) stop = true;
  });
  PipelineStages st;
  st.name = "fake";
  st.source = std::make_unique<CountingSource>(1000000);
  st.detector = std::make_unique<ScriptedDetector>(one_box);
  st.tracker = make_tracker(TrackerConfig{});
  st.sinks = {&sink};
  const PipelineConfig cfg;
  Pipeline p(cfg, std::move(st));
  const RunSummary s = p.run(stop);
  // The frames in flight when the stop came are finished, no more.
  EXPECT_GE(s.frames, 10);
  EXPECT_LE(s.frames, 10 + cfg.max_in_flight);
  ASSERT_TRUE(sink.finished());
  EXPECT_EQ(sink.finished()->frames, s.frames);
  EXPECT_EQ(p.snapshot().frames, s.frames);
}

namespace {

// `passes` passes over `n` frames numbered 1..n, like a looping file; each
// pass bumps the segment when `bump_segment`, else only the numbering
// restarts (a source that renumbers after a reconnect and says nothing).
class RepeatingSource final : public FrameSource {
 public:
  RepeatingSource(int n, int passes, bool bump_segment) : n_(n), passes_(passes), bump_(bump_segment) {}
  bool read(FramePacket& p) override {
    if (next_ > n_) {
      if (++pass_ >= passes_) return false;
      next_ = 1;
    }
    p.frame = next_++;
    p.segment = bump_ ? pass_ : 0;
    p.width = 640;
    p.height = 480;
    return true;
  }
  bool live() const override { return false; }
  double fps() const override { return 0; }
  std::string describe() const override { return "repeating"; }

 private:
  int n_, passes_;
  bool bump_;
  int next_ = 1, pass_ = 0;
};

// Two people walking apart, one detection each per frame.
std::vector<Detection> two_walkers(int frame) {
  Detection a, b;
  a.box = {100.0 + 2 * frame, 100, 40, 100};
  b.box = {400.0 - 2 * frame, 120, 40, 100};
  a.score = b.score = 1;
  return {a, b};
}

struct Seen {
  int segment, frame;
  std::vector<int> tracked;  // ids reported Tracked
  std::vector<TrackEnd> ended;
};

void check_three_passes(bool bump_segment, const std::string& lifecycle) {
  SCOPED_TRACE(lifecycle + (bump_segment ? ", source bumps the segment" : ", numbering restarts silently"));
  constexpr int kN = 20, kPasses = 3;
  PipelineStages st;
  st.name = "loop";
  st.source = std::make_unique<RepeatingSource>(kN, kPasses, bump_segment);
  st.detector = std::make_unique<ScriptedDetector>(two_walkers);
  TrackerConfig tc;
  tc.lifecycle = lifecycle;
  st.tracker = make_tracker(tc);
  VectorSink out;
  st.sinks = {&out};
  const RunSummary sum = testing_util::run_pipeline(std::move(st));  // frame 1 after frame 20 is no error
  ASSERT_EQ(sum.frames, kN * kPasses);
  struct {
    std::vector<Seen> seen;
    std::vector<TrackEnd> final_ended;
  } sink;
  for (const FramePacket& p : out.packets()) {
    Seen s{p.segment, p.frame, {}, p.ended};
    for (const auto& t : p.tracks)
      if (t.state == TrackState::Tracked) s.tracked.push_back(t.id);
    sink.seen.push_back(std::move(s));
  }
  ASSERT_TRUE(out.finished());
  sink.final_ended = out.finished()->ended;
  ASSERT_EQ(sink.seen.size(), std::size_t(kN * kPasses));

  std::vector<std::set<int>> ids(kPasses);
  for (std::size_t k = 0; k < sink.seen.size(); ++k) {
    const Seen& s = sink.seen[k];
    const int pass = int(k) / kN;
    EXPECT_EQ(s.segment, pass) << k;
    EXPECT_EQ(s.frame, int(k) % kN + 1) << k;
    ids[std::size_t(pass)].insert(s.tracked.begin(), s.tracked.end());
    if (s.frame == 1 && pass > 0) {
      // The previous pass's people end cleanly at the wrap, in its numbering.
      ASSERT_EQ(s.ended.size(), 2u) << "pass " << pass;
      for (const TrackEnd& e : s.ended) {
        EXPECT_TRUE(ids[std::size_t(pass - 1)].count(e.id)) << e.id;
        EXPECT_EQ(e.last_frame, kN);
      }
    } else {
      EXPECT_TRUE(s.ended.empty()) << "frame " << s.frame << " of pass " << pass;
    }
  }
  EXPECT_EQ(sink.final_ended.size(), 2u);
  for (int pass = 0; pass < kPasses; ++pass) {
    ASSERT_EQ(ids[std::size_t(pass)].size(), 2u) << "pass " << pass;
    // Ids keep growing: every id of a pass is above every id of the one before.
    if (pass > 0) {
      EXPECT_GT(*ids[std::size_t(pass)].begin(), *ids[std::size_t(pass - 1)].rbegin());
    }
  }
  // Each pass is tracked as the first was, ids shifted.
  const int shift = *ids[1].begin() - *ids[0].begin();
  for (int k = 0; k < kN; ++k) {
    const Seen &a = sink.seen[std::size_t(k)], &b = sink.seen[std::size_t(kN + k)];
    ASSERT_EQ(a.tracked.size(), b.tracked.size()) << "frame " << k + 1;
    for (std::size_t i = 0; i < a.tracked.size(); ++i) EXPECT_EQ(b.tracked[i], a.tracked[i] + shift);
  }
}

}  // namespace

TEST(Pipeline, LoopingSourceEndsTargetsAtEachWrapAndIdsKeepGrowing) {
  check_three_passes(true, "baseline");
  check_three_passes(true, "mdp");
}

TEST(Pipeline, FrameNumbersThatStartOverStartANewSegment) {
  check_three_passes(false, "baseline");
  check_three_passes(false, "mdp");
}

TEST(Pipeline, BadConfigNamesKey) {
  PipelineConfig c;
  c.max_in_flight = 0;
  try {
    validate(c);
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("pipeline.max_in_flight"), std::string::npos);
  }
}
