// The runner's contract: frame order, per-stage timing, bounded frames in
// flight, and the back-pressure policy (live sources drop the oldest and
// count it; finite sources never drop).
#include "pipeline/pipeline.h"

#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <thread>

#include "pipeline/association/tracker.h"
#include "pipeline/detection/detector.h"
#include "pipeline/features/appearance.h"
#include "tests/support/sanitizer.h"

using namespace cuetrack;

namespace {

// n frames, produced every `period` (live) or on demand (finite).
class FakeSource final : public FrameSource {
 public:
  FakeSource(int n, bool live, std::chrono::microseconds period) : n_(n), live_(live), period_(period) {}
  bool read(FramePacket& p) override {
    if (next_ > n_) return false;
    if (live_) std::this_thread::sleep_for(period_);
    p.frame = next_++;
    p.capture_steady_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
    p.width = 64;
    p.height = 48;
    return true;
  }
  bool live() const override { return live_; }
  double fps() const override { return 0; }
  std::string describe() const override { return "fake"; }

 private:
  int n_;
  bool live_;
  std::chrono::microseconds period_;
  int next_ = 1;
};

class SlowDetector final : public Detector {
 public:
  explicit SlowDetector(std::chrono::microseconds cost) : cost_(cost) {}
  std::vector<Detection> detect(const cv::Mat&, int frame) override {
    std::this_thread::sleep_for(cost_);
    Detection d;
    d.box = {double(frame), 10, 10, 20};
    return {d};
  }
  std::string name() const override { return "slow"; }

 private:
  std::chrono::microseconds cost_;
};

// Records the frames it saw, in order.
class RecordingSink final : public FrameSink {
 public:
  void consume(const FramePacket& p) override {
    frames.push_back(p.frame);
    stage_ms.push_back(p.stage_ms);
    sources.push_back(p.source);
  }
  void finish(const std::string&, int last, int n, const std::vector<TrackEnd>&) override {
    finished_last = last;
    finished_frames = n;
  }
  std::vector<int> frames;
  std::vector<std::array<double, kStageCount>> stage_ms;
  std::vector<std::string> sources;
  int finished_last = -1, finished_frames = -1;
};

RunSummary run_fake(bool live, int n, std::chrono::microseconds period, std::chrono::microseconds det_cost,
                    RecordingSink& sink, PipelineConfig cfg = {}) {
  PipelineStages st;
  st.name = "fake";
  st.source = std::make_unique<FakeSource>(n, live, period);
  st.detector = std::make_unique<SlowDetector>(det_cost);
  st.tracker = make_tracker(TrackerConfig{});
  st.sinks = {&sink};
  Pipeline p(cfg, std::move(st));
  std::atomic<bool> stop{false};
  return p.run(stop);
}

}  // namespace

TEST(Pipeline, FiniteSourceNeverDropsAndKeepsOrder) {
  RecordingSink sink;
  // The detector is far slower than reading: the reader must wait, not drop.
  RunSummary s = run_fake(false, 40, std::chrono::microseconds(0), std::chrono::microseconds(2000), sink);
  EXPECT_EQ(s.frames, 40);
  EXPECT_EQ(s.dropped, 0u);
  ASSERT_EQ(sink.frames.size(), 40u);
  for (int i = 0; i < 40; ++i) EXPECT_EQ(sink.frames[std::size_t(i)], i + 1);
  EXPECT_EQ(sink.finished_last, 40);
  EXPECT_EQ(sink.finished_frames, 40);
  EXPECT_EQ(sink.sources.front(), "fake");
  // Every frame carries its detection time (>= the 2 ms the stage sleeps).
  for (const auto& ms : sink.stage_ms) EXPECT_GE(ms[int(Stage::Detection)], 1.9);
  EXPECT_GE(s.latency.stage[int(Stage::Detection)].quantile(0.5), 1.9);
  EXPECT_EQ(s.latency.total.count(), 40u);
}

TEST(Pipeline, LiveSourceDropsTheOldestAndCountsThem) {
  RecordingSink sink;
  PipelineConfig cfg;
  cfg.live_queue = 2;
  // Frames every 1 ms, detection takes 5 ms: most frames cannot be processed.
  RunSummary s = run_fake(true, 200, std::chrono::microseconds(1000), std::chrono::microseconds(5000), sink, cfg);
  EXPECT_GT(s.dropped, 50u);
  EXPECT_EQ(std::uint64_t(s.frames) + s.dropped, 200u) << "every frame is either processed or counted as dropped";
  // What was processed is still in order, and the newest frame made it.
  for (std::size_t i = 1; i < sink.frames.size(); ++i) EXPECT_GT(sink.frames[i], sink.frames[i - 1]);
  EXPECT_GE(sink.frames.back(), 195);
}

TEST(Pipeline, LiveSourceThatKeepsUpDropsNothing) {
  RecordingSink sink;
  // A frame every 3 ms (30 ms under a sanitizer, which slows the stages ~10x).
  const auto period = std::chrono::microseconds(3000) * testing_util::kSanitizerSlowdown;
  // Under a sanitizer the whole process can stall for 100 ms and more (TSan
  // once dropped 4 of 30 frames on a loaded machine): a 4-frame queue there
  // absorbs one such stall, and a pipeline slower than the source by more
  // than ~15% still overflows it within 30 frames.
  PipelineConfig cfg;
  cfg.live_queue = testing_util::kSanitizerSlowdown > 1 ? 4 : 2;
  RunSummary s = run_fake(true, 30, period, std::chrono::microseconds(100), sink, cfg);
  EXPECT_EQ(s.frames, 30);
  EXPECT_EQ(s.dropped, 0u);
}

TEST(Pipeline, StopEndsTheRunAndFinishesSinks) {
  PipelineStages st;
  st.name = "fake";
  st.source = std::make_unique<FakeSource>(1000000, false, std::chrono::microseconds(0));
  st.detector = std::make_unique<SlowDetector>(std::chrono::microseconds(200));
  st.tracker = make_tracker(TrackerConfig{});
  RecordingSink sink;
  st.sinks = {&sink};
  Pipeline p(PipelineConfig{}, std::move(st));
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stop = true;
  });
  RunSummary s = p.run(stop);
  stopper.join();
  EXPECT_GT(s.frames, 0);
  EXPECT_LT(s.frames, 1000000);
  EXPECT_EQ(sink.finished_frames, s.frames);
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
class TwoWalkers final : public Detector {
 public:
  std::vector<Detection> detect(const cv::Mat&, int frame) override {
    Detection a, b;
    a.box = {100.0 + 2 * frame, 100, 40, 100};
    b.box = {400.0 - 2 * frame, 120, 40, 100};
    a.score = b.score = 1;
    return {a, b};
  }
  std::string name() const override { return "two walkers"; }
};

struct Seen {
  int segment, frame;
  std::vector<int> tracked;  // ids reported Tracked
  std::vector<TrackEnd> ended;
};

class SegmentSink final : public FrameSink {
 public:
  void consume(const FramePacket& p) override {
    Seen s{p.segment, p.frame, {}, p.ended};
    for (const auto& t : p.tracks)
      if (t.state == TrackState::Tracked) s.tracked.push_back(t.id);
    seen.push_back(std::move(s));
  }
  void finish(const std::string&, int, int, const std::vector<TrackEnd>& e) override { final_ended = e; }
  std::vector<Seen> seen;
  std::vector<TrackEnd> final_ended;
};

void check_three_passes(bool bump_segment, const std::string& lifecycle) {
  SCOPED_TRACE(lifecycle + (bump_segment ? ", source bumps the segment" : ", numbering restarts silently"));
  constexpr int kN = 20, kPasses = 3;
  PipelineStages st;
  st.name = "loop";
  st.source = std::make_unique<RepeatingSource>(kN, kPasses, bump_segment);
  st.detector = std::make_unique<TwoWalkers>();
  TrackerConfig tc;
  tc.lifecycle = lifecycle;
  st.tracker = make_tracker(tc);
  SegmentSink sink;
  st.sinks = {&sink};
  Pipeline pl(PipelineConfig{}, std::move(st));
  std::atomic<bool> stop{false};
  const RunSummary sum = pl.run(stop);  // frame 1 after frame 20 is no error
  ASSERT_EQ(sum.frames, kN * kPasses);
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
    if (pass > 0) EXPECT_GT(*ids[std::size_t(pass)].begin(), *ids[std::size_t(pass - 1)].rbegin());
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

TEST(LatencyHistogram, QuantilesWithinBucketResolution) {
  LatencyHistogram h;
  for (int i = 1; i <= 1000; ++i) h.add(i * 0.01);  // 0.01 .. 10 ms
  EXPECT_NEAR(h.quantile(0.5), 5.0, 5.0 * 0.02);
  EXPECT_NEAR(h.quantile(0.99), 9.9, 9.9 * 0.02);
  EXPECT_NEAR(h.mean(), 5.005, 1e-9);
  EXPECT_DOUBLE_EQ(h.max(), 10.0);
  EXPECT_EQ(LatencyHistogram{}.quantile(0.5), 0.0);
}
