// ReconnectingSource against scripted inner sources: backoff timing (on a
// fake clock: exact waits, no sleeping), frame numbering across reconnects,
// health(), reconnect off, interrupt().
#include "pipeline/capture/reconnect.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

#include "core/error.h"
#include "tests/support/fake_clock.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using namespace std::chrono_literals;
using testing_util::FakeClock;

namespace {

// Yields `frames` frames numbered 1.. then throws SourceLost (or returns
// false when `clean_end`).
class Scripted final : public FrameSource {
 public:
  Scripted(int frames, bool clean_end = false, double fps = 25) : frames_(frames), clean_end_(clean_end), fps_(fps) {}
  bool read(FramePacket& p) override {
    if (next_ > frames_) {
      if (clean_end_) return false;
      throw SourceLost("scripted: lost after " + std::to_string(frames_) + " frames");
    }
    p.frame = next_++;
    p.width = 4;
    p.height = 2;
    return true;
  }
  bool live() const override { return true; }
  double fps() const override { return fps_; }
  std::string describe() const override { return "scripted " + std::to_string(frames_); }

 private:
  int frames_;
  bool clean_end_;
  double fps_;
  int next_ = 1;
};

// An opener following a script: each entry is the number of frames the
// opened source yields, or -1 for "open fails".
// Attempts are stamped with `clock`.
struct Script {
  explicit Script(const Clock& c = steady_clock()) : clock(c) {}
  const Clock& clock;
  std::mutex mu;
  std::deque<int> steps;
  std::vector<Clock::time_point> attempts;
  std::size_t attempt_count() {
    std::lock_guard lk(mu);
    return attempts.size();
  }
  SourceOpener opener() {
    return [this]() -> std::unique_ptr<FrameSource> {
      std::lock_guard lk(mu);
      attempts.push_back(clock.now());
      if (steps.empty()) throw SourceLost("script: no more steps");
      const int s = steps.front();
      steps.pop_front();
      if (s < 0) throw SourceLost("script: open refused");
      return std::make_unique<Scripted>(s);
    };
  }
};

}  // namespace

TEST(Reconnect, BackoffDoublesUpToTheMaximum) {
  FakeClock clock;
  Script sc(clock);
  sc.steps = {1, -1, -1, -1, -1, 2};
  ReconnectingSource src(sc.opener(), {true, 20, 80}, "test", 0, clock);
  FramePacket p;
  ASSERT_TRUE(src.read(p));
  EXPECT_EQ(src.health().state, "streaming");
  bool got = false;
  std::thread reader([&] { got = src.read(p); });  // lost; 4 refused opens and a good one
  // Each wait is the backoff exactly; the next open comes only once it passed.
  const Clock::duration expected[] = {20ms, 40ms, 80ms, 80ms, 80ms};
  for (int i = 0; i < 5; ++i) {
    const auto wake = clock.next_wakeup();
    ASSERT_TRUE(wake) << "attempt " << i + 2 << ": the reader never waited";
    EXPECT_EQ(*wake - clock.now(), expected[i]) << "attempt " << i + 2;
    EXPECT_EQ(sc.attempt_count(), std::size_t(i) + 1) << "opened again before the wait ended";
    EXPECT_EQ(src.health().state, "reconnecting");
    clock.advance_to(*wake - 1ms);
    EXPECT_EQ(clock.next_wakeup(), wake) << "a wait ended early";
    clock.advance_to(*wake);
  }
  reader.join();
  ASSERT_TRUE(got);
  ASSERT_EQ(sc.attempts.size(), 6u);
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(sc.attempts[std::size_t(i) + 1] - sc.attempts[std::size_t(i)], expected[i]) << "attempt " << i + 2;
  const SourceHealth h = src.health();
  EXPECT_EQ(h.state, "streaming");
  EXPECT_EQ(h.reconnects, 1u);
  EXPECT_EQ(h.failures, 5u);  // the loss and 4 refused opens
  EXPECT_EQ(h.last_error, "script: open refused");
  // A frame arrived: the next loss starts again from the initial wait.
  EXPECT_EQ(src.next_backoff_ms(), 20);
}

TEST(Reconnect, FrameNumbersKeepIncreasingAcrossReconnects) {
  Script sc;
  sc.steps = {3, 2, -1, 4};
  ReconnectingSource src(sc.opener(), {true, 1, 4}, "test");
  FramePacket p;
  std::vector<int> got;
  for (int i = 0; i < 9; ++i) {
    ASSERT_TRUE(src.read(p)) << i;
    got.push_back(p.frame);
  }
  EXPECT_EQ(got, (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(src.health().reconnects, 2u);
  EXPECT_EQ(src.health().failures, 3u);
}

TEST(Reconnect, CleanEndOfALiveFeedIsALoss) {
  int opens = 0;
  ReconnectingSource src(
      [&opens]() -> std::unique_ptr<FrameSource> {
        ++opens;
        return std::make_unique<Scripted>(1, true);
      },
      {true, 1, 2}, "clean");
  FramePacket p;
  for (int i = 1; i <= 3; ++i) {
    ASSERT_TRUE(src.read(p));
    EXPECT_EQ(p.frame, i);
  }
  EXPECT_EQ(opens, 3);
  EXPECT_NE(src.health().last_error.find("feed ended"), std::string::npos);
}

TEST(Reconnect, OffALossEndsTheFeedAsFailed) {
  Script sc;
  sc.steps = {2, 5};
  ReconnectingSource src(sc.opener(), {false, 1, 1}, "test");
  FramePacket p;
  EXPECT_TRUE(src.read(p));
  EXPECT_TRUE(src.read(p));
  EXPECT_FALSE(src.read(p));
  EXPECT_FALSE(src.read(p));
  const SourceHealth h = src.health();
  EXPECT_EQ(h.state, "failed");
  EXPECT_EQ(h.failures, 1u);
  EXPECT_EQ(h.reconnects, 0u);
  EXPECT_NE(h.last_error.find("lost after 2 frames"), std::string::npos);
  EXPECT_EQ(sc.attempts.size(), 1u);
}

// A policy built without a SourceConfig is held to the source.reconnect_* keys' ranges (visit_reconnect_keys):
// no 0 ms wait, no ceiling below the first wait; refused before anything is opened.
TEST(Reconnect, PolicyOutOfTheKeysRangesIsRefused) {
  Script sc;
  sc.steps = {1};
  EXPECT_EQ(cuetrack::testing::message_of([&] { ReconnectingSource(sc.opener(), {true, 0, 10}, "test"); }),
            "source.reconnect_initial_ms: must be in [1, 3.6e+06], got 0");
  EXPECT_EQ(cuetrack::testing::message_of([&] { ReconnectingSource(sc.opener(), {true, 20, 10}, "test"); }),
            "source.reconnect_max_ms: must be >= reconnect_initial_ms (20), got 10");
  EXPECT_TRUE(sc.attempts.empty());
  // What a validated SourceConfig gives is accepted, its defaults included.
  EXPECT_EQ(ReconnectingSource(sc.opener(), ReconnectPolicy::of(SourceConfig{}), "test").next_backoff_ms(), 500);
}

TEST(Reconnect, FirstOpenFailure) {
  {
    Script sc;
    sc.steps = {-1};
    // Off: the failure is the caller's error.
    EXPECT_THROW(ReconnectingSource(sc.opener(), {false, 1, 1}, "test"), InputError);
  }
  {
    // Configuration faults always propagate.
    auto bad = []() -> std::unique_ptr<FrameSource> { throw InputError("source.pixel_format: bad"); };
    EXPECT_THROW(ReconnectingSource(bad, {true, 1, 1}, "test"), InputError);
  }
  {
    // On: starts reconnecting, read() gets there.
    Script sc;
    sc.steps = {-1, -1, 1};
    ReconnectingSource src(sc.opener(), {true, 1, 2}, "test");
    EXPECT_EQ(src.health().state, "reconnecting");
    EXPECT_EQ(src.health().failures, 1u);
    EXPECT_EQ(src.describe(), "test");
    EXPECT_EQ(src.fps(), 0);
    FramePacket p;
    ASSERT_TRUE(src.read(p));
    EXPECT_EQ(p.frame, 1);
    EXPECT_EQ(src.health().state, "streaming");
    EXPECT_EQ(src.health().reconnects, 1u);
    EXPECT_EQ(src.describe(), "scripted 1");
    EXPECT_EQ(src.fps(), 25);
  }
}

TEST(Reconnect, InterruptEndsABackoffWait) {
  FakeClock clock;
  Script sc(clock);
  sc.steps = {1};  // then every open fails
  ReconnectingSource src(sc.opener(), {true, 10000, 10000}, "test", 0, clock);
  FramePacket p;
  ASSERT_TRUE(src.read(p));
  std::atomic<bool> returned{false};
  bool result = true;
  std::thread reader([&] {
    result = src.read(p);  // lost, then waits 10 s before retrying
    returned = true;
  });
  const auto wake = clock.next_wakeup();
  ASSERT_TRUE(wake);
  EXPECT_EQ(*wake - clock.now(), 10s);
  EXPECT_EQ(src.health().state, "reconnecting");
  clock.advance(9s);  // the clock never reaches the retry: only interrupt() can end the wait
  EXPECT_FALSE(returned.load());
  src.interrupt();
  reader.join();
  EXPECT_FALSE(result);
  EXPECT_EQ(src.health().state, "ended");
  EXPECT_FALSE(src.read(p));
  EXPECT_EQ(sc.attempts.size(), 1u);  // no retry happened
}

TEST(Reconnect, HealthIsReadableWhileReading) {
  Script sc;
  for (int i = 0; i < 50; ++i) sc.steps.push_back(i % 3 == 2 ? -1 : 3);
  sc.steps.push_back(1000);
  ReconnectingSource src(sc.opener(), {true, 1, 1}, "test");
  std::atomic<bool> done{false};
  std::uint64_t max_failures = 0;
  std::thread metrics([&] {
    while (!done.load()) {
      const SourceHealth h = src.health();
      EXPECT_GE(h.failures, max_failures);  // never goes back
      max_failures = h.failures;
      (void)src.describe();
      (void)src.fps();
    }
  });
  FramePacket p;
  int last = 0;
  for (int i = 0; i < 150; ++i) {
    ASSERT_TRUE(src.read(p));
    EXPECT_EQ(p.frame, last + 1);
    last = p.frame;
  }
  done = true;
  metrics.join();
  EXPECT_GT(src.health().reconnects, 30u);
}
