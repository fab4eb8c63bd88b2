// Time for code whose behaviour depends on it: the pipeline's live queue and
// stage timing, a realtime source's pacing and the reconnect backoff of live
// sources (open_source, open_v4l2_source), the viewer's rate
// limit, the MQTT publisher's reconnect timing, and the daemon's own loops
// (its fps gauge and uptime, the snapshot interval and a snapshot's age). Each takes a Clock,
// steady_clock() by default; tests pass a fake one (tests/support/
// fake_clock.h) and advance it instead of sleeping.
//
//   const Clock& clock = steady_clock();
//   std::unique_lock lk(mu);
//   if (clock.wait_until(lk, cv, clock.now() + backoff, [&] { return stopping; })) return;
//
// Code that waits for a time point waits through the clock (wait_until,
// sleep_until), never on the condition variable's own clock, so a fake
// clock that advances wakes it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>

namespace cuetrack {

class Clock {
 public:
  using duration = std::chrono::steady_clock::duration;
  using time_point = std::chrono::steady_clock::time_point;

  virtual ~Clock() = default;
  // Thread-safe.
  virtual time_point now() const = 0;
  // Waits on `cv` until `done()` is true or this clock reaches `deadline`
  // and returns done(). `lk` holds the mutex guarding what done() reads, on
  // entry and on return; whoever makes done() true notifies `cv`.
  virtual bool wait_until(std::unique_lock<std::mutex>& lk, std::condition_variable& cv, time_point deadline,
                          const std::function<bool()>& done) const = 0;

  bool wait_for(std::unique_lock<std::mutex>& lk, std::condition_variable& cv, duration d,
                const std::function<bool()>& done) const {
    return wait_until(lk, cv, now() + d, done);
  }
  // Blocks the calling thread until this clock reaches `t`.
  void sleep_until(time_point t) const;
  void sleep_for(duration d) const { sleep_until(now() + d); }
  // Wall-clock time, milliseconds since 1970: what outlives a process (the age of a tracker
  // snapshot after a restart). The fake clock moves it with now().
  virtual std::int64_t unix_ms() const = 0;
  // now() as nanoseconds since the clock's epoch (FramePacket::capture_steady_ns).
  std::int64_t now_ns() const {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(now().time_since_epoch()).count();
  }
  double ms_since(time_point t0) const { return std::chrono::duration<double, std::milli>(now() - t0).count(); }
};

// std::chrono::steady_clock behind the interface: the default everywhere.
const Clock& steady_clock();

}  // namespace cuetrack
