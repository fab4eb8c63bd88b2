// Reconnect with exponential backoff for live sources (V4L2 devices, network
// streams).
//
//   ReconnectingSource --open()--> inner source --read()--> frames
//        ^                               |
//        |  SourceLost / read() false    v
//        +-- wait backoff (500 ms, 1 s, 2 s, ... <= reconnect_max_ms) --+
//
// The decorator numbers frames itself, so frame numbers keep increasing
// across reconnects, and reports its state through health():
// streaming -> reconnecting -> streaming ... ; "failed" when reconnecting is
// off and the feed was lost; "ended" after interrupt().
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

#include "core/clock.h"
#include "pipeline/capture/source.h"

namespace cuetrack {

// A live feed lost or not reachable right now (device unplugged, read timed
// out, server gone): worth retrying. Configuration faults are InputError.
class SourceLost : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What source.reconnect, reconnect_initial_ms and reconnect_max_ms say (their defaults: SourceConfig; their
// ranges, declared once for both: visit_reconnect_keys, source.h).
struct ReconnectPolicy {
  bool enabled;
  int initial_ms;  // first wait after a loss, >= 1
  int max_ms;      // the wait doubles up to this, >= initial_ms

  static ReconnectPolicy of(const SourceConfig& c) { return {c.reconnect, c.reconnect_initial_ms, c.reconnect_max_ms}; }
  template <class V>
  void visit(V& v) {
    visit_reconnect_keys(v, enabled, initial_ms, max_ms);
  }
};

// Opens the inner source: throws SourceLost when the feed is not reachable
// (retried) or InputError when the configuration is wrong.
using SourceOpener = std::function<std::unique_ptr<FrameSource>()>;

class ReconnectingSource final : public FrameSource {
 public:
  // Opens once right away. InputError propagates. SourceLost becomes an
  // InputError when reconnecting is off; with it on, the source starts in
  // "reconnecting" and read() keeps trying. `what` names the feed in
  // describe() and errors ("v4l2 /dev/video0"). The backoff waits on
  // `clock` (tests pass a fake one). A policy out of its keys' ranges is an
  // InputError naming the key ("source.reconnect_initial_ms: must be in
  // [1, 3.6e+06], got 0"), before anything is opened.
  ReconnectingSource(SourceOpener open, ReconnectPolicy policy, std::string what, double nominal_fps = 0,
                     const Clock& clock = steady_clock());
  ~ReconnectingSource() override;

  // Blocks until a frame arrives, reconnecting as often as needed. Returns
  // false only after interrupt(), or after a loss when reconnecting is off.
  bool read(FramePacket& p) override;
  bool live() const override { return true; }
  double fps() const override;
  std::string describe() const override;
  SourceHealth health() const override;
  // Thread-safe: ends a backoff wait at once and asks the inner read to
  // return; read() then returns false.
  void interrupt() override;

  // The wait before the next open attempt (for tests and docs).
  int next_backoff_ms() const;

 private:
  bool reopen();                         // false when interrupted
  void lose(const std::string& reason);  // records a failure, drops the inner source
  void set_state(const char* s);

  SourceOpener open_;
  ReconnectPolicy policy_;
  std::string what_;
  const Clock& clock_;

  std::unique_ptr<FrameSource> inner_;  // replaced by the reading thread only, under mu_
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::atomic<bool> interrupted_{false};
  SourceHealth health_;
  std::string description_;
  double fps_ = 0;
  int backoff_ms_ = 0;
  bool ever_lost_ = false;
  int frames_ = 0;
};

}  // namespace cuetrack
