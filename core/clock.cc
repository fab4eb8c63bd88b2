#include "core/clock.h"

namespace cuetrack {
namespace {

class SteadyClock final : public Clock {
 public:
  time_point now() const override { return std::chrono::steady_clock::now(); }
  bool wait_until(std::unique_lock<std::mutex>& lk, std::condition_variable& cv, time_point deadline,
                  const std::function<bool()>& done) const override {
    return cv.wait_until(lk, deadline, done);
  }
  std::int64_t unix_ms() const override {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
};

}  // namespace

void Clock::sleep_until(time_point t) const {
  std::mutex m;
  std::condition_variable cv;
  std::unique_lock lk(m);
  wait_until(lk, cv, t, [] { return false; });
}

const Clock& steady_clock() {
  static const SteadyClock clock;
  return clock;
}

}  // namespace cuetrack
