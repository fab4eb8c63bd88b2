// A Clock (core/clock.h) that moves only when a test advances it. Code under
// test waits through it (Clock::wait_until, sleep_until) and wakes when the
// test advances past its deadline, or when its own condition is notified, so
// a test of timing behaviour checks exact times and never sleeps:
//
//   FakeClock clock;
//   ReconnectingSource src(opener, {true, 20, 80}, "test", 0, clock);
//   std::thread reader([&] { src.read(p); });           // loses the feed, backs off
//   auto t = clock.next_wakeup();                        // the reader now waits for t
//   EXPECT_EQ(*t - clock.now(), 20ms);
//   clock.advance_to(*t);                                // the reader retries
//
// Thread-safe (the suite also runs under TSan). Locks: a waiter holds its
// own mutex when it registers (then takes mu_); advance() takes each
// waiter's mutex to notify it while holding notify_mu_ only, and a waiter
// leaves after releasing its mutex, under notify_mu_: no cycle. Do not call
// advance() while holding a mutex a waiter waits with.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include "core/clock.h"

namespace testing_util {

class FakeClock final : public cuetrack::Clock {
 public:
  // Starts well after the epoch: code that reads time_point{} as "never" stays right.
  explicit FakeClock(time_point start = time_point{} + std::chrono::seconds(1000))
      : start_(start), now_(start.time_since_epoch().count()) {}

  time_point now() const override { return time_point(duration(now_.load())); }
  // kUnixMsAtStart when made, then as much later as now() moved.
  std::int64_t unix_ms() const override {
    return kUnixMsAtStart + std::chrono::duration_cast<std::chrono::milliseconds>(now() - start_).count();
  }
  static constexpr std::int64_t kUnixMsAtStart = 1'800'000'000'000;

  bool wait_until(std::unique_lock<std::mutex>& lk, std::condition_variable& cv, time_point deadline,
                  const std::function<bool()>& done) const override {
    Waiter w{lk.mutex(), &cv, deadline};
    {
      std::lock_guard g(mu_);
      waiters_.push_back(&w);
    }
    registered_.notify_all();
    while (!done() && now() < deadline) cv.wait(lk);
    lk.unlock();
    {
      std::lock_guard n(notify_mu_);  // not while advance() may still notify us
      std::lock_guard g(mu_);
      waiters_.erase(std::find(waiters_.begin(), waiters_.end(), &w));
    }
    lk.lock();
    return done();
  }

  void advance(duration d) { advance_to(now() + d); }

  // Moves the time to `t` (never backwards) and wakes every waiter, which
  // then checks its deadline and its condition.
  void advance_to(time_point t) {
    std::lock_guard n(notify_mu_);
    std::vector<Waiter*> ws;
    {
      std::lock_guard g(mu_);
      now_.store(std::max(now_.load(), t.time_since_epoch().count()));
      ws = waiters_;
    }
    for (Waiter* w : ws) {
      std::lock_guard g(*w->mu);
      w->cv->notify_all();
    }
  }

  // Blocks (real time, at most `timeout`) until a thread waits for a time
  // later than now(), and returns the earliest such deadline; nullopt when
  // no thread did within `timeout` (the test then fails instead of hanging).
  std::optional<time_point> next_wakeup(std::chrono::milliseconds timeout = std::chrono::seconds(20)) const {
    std::unique_lock g(mu_);
    std::optional<time_point> next;
    registered_.wait_for(g, timeout, [&] {
      next.reset();
      for (const Waiter* w : waiters_)
        if (w->deadline > now() && (!next || w->deadline < *next)) next = w->deadline;
      return next.has_value();
    });
    return next;
  }

  // Threads waiting on this clock right now.
  std::size_t waiters() const {
    std::lock_guard g(mu_);
    return waiters_.size();
  }

 private:
  struct Waiter {
    std::mutex* mu;
    std::condition_variable* cv;
    time_point deadline;
  };
  const time_point start_;
  std::atomic<duration::rep> now_;
  mutable std::mutex notify_mu_;  // held while advance_to() notifies
  mutable std::mutex mu_;         // guards waiters_
  mutable std::condition_variable registered_;
  mutable std::vector<Waiter*> waiters_;
};

}  // namespace testing_util
