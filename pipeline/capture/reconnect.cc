#include "pipeline/capture/reconnect.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "core/error.h"

namespace cuetrack {

ReconnectingSource::ReconnectingSource(SourceOpener open, ReconnectPolicy policy, std::string what,
                                       double nominal_fps, const Clock& clock)
    : open_(std::move(open)), policy_(policy), what_(std::move(what)), clock_(clock), description_(what_),
      fps_(nominal_fps) {
  validate_options("source", policy_);  // initial_ms >= 1, max_ms >= initial_ms: no 0 ms wait, no busy loop
  backoff_ms_ = policy_.initial_ms;
  try {
    auto s = open_();
    std::lock_guard lk(mu_);
    if (s->fps() > 0) fps_ = s->fps();
    description_ = s->describe();
    inner_ = std::move(s);
  } catch (const SourceLost& e) {
    if (!policy_.enabled) throw InputError(e.what());
    std::lock_guard lk(mu_);
    health_.state = "reconnecting";
    health_.failures = 1;
    health_.last_error = e.what();
    ever_lost_ = true;
  }
}

ReconnectingSource::~ReconnectingSource() = default;

void ReconnectingSource::set_state(const char* s) {
  std::lock_guard lk(mu_);
  health_.state = s;
}

void ReconnectingSource::lose(const std::string& reason) {
  std::unique_ptr<FrameSource> dead;
  {
    std::lock_guard lk(mu_);
    dead = std::move(inner_);
    ++health_.failures;
    health_.last_error = reason;
    if (!interrupted_.load()) health_.state = policy_.enabled ? "reconnecting" : "failed";
    ever_lost_ = true;
  }
  // Closing can take a while (STREAMOFF, FFmpeg teardown): not under the lock.
  dead.reset();
}

bool ReconnectingSource::reopen() {
  while (!interrupted_.load()) {
    {
      std::unique_lock lk(mu_);
      const auto wait = std::chrono::milliseconds(backoff_ms_);
      if (clock_.wait_for(lk, cv_, wait, [this] { return interrupted_.load(); })) return false;
      backoff_ms_ = std::min(policy_.max_ms, backoff_ms_ > policy_.max_ms / 2 ? policy_.max_ms : backoff_ms_ * 2);
    }
    std::string reason;
    try {
      auto s = open_();
      std::lock_guard lk(mu_);
      if (s->fps() > 0) fps_ = s->fps();
      description_ = s->describe();
      inner_ = std::move(s);
      if (interrupted_.load()) inner_->interrupt();
      if (ever_lost_) ++health_.reconnects;
      health_.state = interrupted_.load() ? "ended" : "streaming";
      return true;
    } catch (const SourceLost& e) {
      reason = e.what();
    } catch (const std::exception& e) {
      // The feed came back misconfigured (InputError: e.g. a different
      // camera on the same node) or the backend threw: keep trying, the
      // error shows in health().
      reason = e.what();
    }
    std::lock_guard lk(mu_);
    ++health_.failures;
    health_.last_error = reason;
  }
  return false;
}

bool ReconnectingSource::read(FramePacket& p) {
  while (!interrupted_.load()) {
    if (!inner_) {
      if (!policy_.enabled) break;
      if (!reopen()) break;
      continue;
    }
    std::string reason;
    try {
      if (inner_->read(p)) {
        p.frame = ++frames_;
        std::lock_guard lk(mu_);
        backoff_ms_ = policy_.initial_ms;
        if (!interrupted_.load()) health_.state = "streaming";
        return true;
      }
      reason = what_ + ": feed ended";
    } catch (const SourceLost& e) {
      reason = e.what();
    }
    if (interrupted_.load()) break;
    lose(reason);
    if (!policy_.enabled) return false;
  }
  std::lock_guard lk(mu_);
  if (interrupted_.load()) health_.state = "ended";
  return false;
}

void ReconnectingSource::interrupt() {
  std::lock_guard lk(mu_);
  interrupted_.store(true);
  health_.state = "ended";
  if (inner_) inner_->interrupt();
  cv_.notify_all();
}

double ReconnectingSource::fps() const {
  std::lock_guard lk(mu_);
  return fps_;
}

std::string ReconnectingSource::describe() const {
  std::lock_guard lk(mu_);
  return description_;
}

SourceHealth ReconnectingSource::health() const {
  std::lock_guard lk(mu_);
  return health_;
}

int ReconnectingSource::next_backoff_ms() const {
  std::lock_guard lk(mu_);
  return backoff_ms_;
}

}  // namespace cuetrack
