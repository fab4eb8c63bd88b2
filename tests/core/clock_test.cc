// The Clock interface: the steady clock waits for real, the fake clock
// (tests/support/fake_clock.h) only when a test advances it, and both end a
// wait as soon as its condition holds.
#include "core/clock.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "tests/support/fake_clock.h"

namespace cuetrack {
namespace {

using namespace std::chrono_literals;
using testing_util::FakeClock;

TEST(SteadyClock, WaitsUntilTheDeadlineOrTheCondition) {
  const Clock& c = steady_clock();
  std::mutex m;
  std::condition_variable cv;
  std::unique_lock lk(m);
  const auto t0 = c.now();
  EXPECT_FALSE(c.wait_until(lk, cv, t0 + 5ms, [] { return false; }));
  EXPECT_GE(c.now() - t0, 5ms);
  EXPECT_TRUE(lk.owns_lock());
  // A condition that already holds returns at once, however far the deadline.
  EXPECT_TRUE(c.wait_for(lk, cv, 1h, [] { return true; }));
  const auto t1 = c.now();
  c.sleep_for(2ms);
  EXPECT_GE(c.now() - t1, 2ms);
  EXPECT_GE(c.ms_since(t1), 2.0);
}

TEST(FakeClock, MovesOnlyWhenAdvanced) {
  FakeClock c;
  const auto t0 = c.now();
  EXPECT_GT(t0, Clock::time_point{});  // "never" (time_point{}) is in the past
  EXPECT_EQ(c.now(), t0);
  c.advance(1500us);
  EXPECT_EQ(c.now() - t0, 1500us);
  EXPECT_DOUBLE_EQ(c.ms_since(t0), 1.5);
  c.advance_to(t0);  // never backwards
  EXPECT_EQ(c.now() - t0, 1500us);
  EXPECT_EQ(c.now_ns(), std::chrono::duration_cast<std::chrono::nanoseconds>(c.now().time_since_epoch()).count());
}

TEST(FakeClock, ASleeperWakesWhenTheClockReachesItsDeadline) {
  FakeClock c;
  const auto t0 = c.now();
  std::atomic<bool> woke{false};
  std::thread sleeper([&] {
    c.sleep_for(100ms);
    woke = true;
  });
  const auto wake = c.next_wakeup();
  ASSERT_TRUE(wake);
  EXPECT_EQ(*wake, t0 + 100ms);
  EXPECT_EQ(c.waiters(), 1u);
  c.advance(99ms);
  EXPECT_EQ(c.next_wakeup(), wake);  // still waiting for the same time
  EXPECT_FALSE(woke.load());
  c.advance(1ms);
  sleeper.join();
  EXPECT_TRUE(woke.load());
  EXPECT_EQ(c.waiters(), 0u);
  EXPECT_FALSE(c.next_wakeup(10ms)) << "nobody waits any more";
}

TEST(FakeClock, AWaiterWakesOnItsConditionWithoutTheClockMoving) {
  FakeClock c;
  std::mutex m;
  std::condition_variable cv;
  bool flag = false, result = false;
  std::thread waiter([&] {
    std::unique_lock lk(m);
    result = c.wait_for(lk, cv, 1h, [&] { return flag; });
  });
  ASSERT_TRUE(c.next_wakeup());
  {
    std::lock_guard lk(m);
    flag = true;
  }
  cv.notify_all();
  waiter.join();
  EXPECT_TRUE(result);
  EXPECT_EQ(c.waiters(), 0u);
}

TEST(FakeClock, ManyThreadsWaitAndWakeInDeadlineOrder) {
  FakeClock c;
  const auto t0 = c.now();
  constexpr int kN = 8;
  std::mutex m;
  std::vector<int> order;
  std::vector<std::thread> ts;
  for (int i = 0; i < kN; ++i)
    ts.emplace_back([&, i] {
      c.sleep_until(t0 + std::chrono::milliseconds(10 * (kN - i)));
      std::lock_guard lk(m);
      order.push_back(i);
    });
  // Jump from one deadline to the next, each time after every sleeper slept.
  for (int k = 1; k <= kN; ++k) {
    while (c.waiters() < std::size_t(kN - k + 1)) std::this_thread::yield();
    const auto wake = c.next_wakeup();
    ASSERT_TRUE(wake);
    EXPECT_EQ(*wake, t0 + std::chrono::milliseconds(10 * k));
    c.advance_to(*wake);
    while (true) {
      std::lock_guard lk(m);
      if (order.size() == std::size_t(k)) break;
    }
  }
  for (auto& t : ts) t.join();
  for (int k = 0; k < kN; ++k) EXPECT_EQ(order[std::size_t(k)], kN - 1 - k);
}

}  // namespace
}  // namespace cuetrack
