// Identities across restarts, the daemon's side (docs/faults.md, "kill -9
// with restore"; docs/config.md, `state`): each live feed snapshots its
// tracker every state.interval_s and once more at a drain (SIGTERM, a reload
// that restarts it), into <state dir>/<feed>.snapshot; at start a live feed
// restores a snapshot younger than state.max_age_s, its people keep their
// ids and its frame numbers go on after the snapshot's last frame. An older
// snapshot, or one of another configuration, restores the id counters only
// (ids never go back); a corrupt, truncated or foreign one is refused with a
// log line naming the file and the fault (and kept as <file>.refused), and
// the feed starts fresh. Finite sources (files, folders) replay from their
// first frame: they neither snapshot nor restore.
//
// The tracker stage only copies the state (Tracker::snapshot); a writer
// thread encodes it and writes it atomically (write, fsync, rename, fsync
// the directory), the newest snapshot replacing one still waiting.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "config/config.h"
#include "core/clock.h"
#include "pipeline/association/tracker.h"
#include "pipeline/pipeline.h"

namespace cuetrack {

// The state directory: `flag` (cuetrackd --state-dir), else cfg.dir ("none":
// off), else $STATE_DIRECTORY (its first entry), else "" (off). `why` says
// which, for the log.
std::string resolve_state_dir(const std::string& flag, const StateConfig& cfg, std::string* why = nullptr);

// <dir>/<name>.snapshot; characters outside [A-Za-z0-9._-] become '_', and
// a name that had any gets a hash of itself appended (no two feeds share a file).
std::string snapshot_path(const std::string& dir, const std::string& feed);

// What the targets' state depends on beyond the lifecycle (similarity,
// features and their dimension `feature_dim`, detector family): a snapshot
// restores targets only into the same fingerprint (ids into any).
std::string state_fingerprint(const FeedConfig& cfg, std::size_t feature_dim);

// Writes one feed's snapshots on its own thread.
class SnapshotWriter {
 public:
  // The interval runs on `clock`, and a snapshot's saved_unix_ms is its unix_ms().
  SnapshotWriter(std::string path, std::string source, std::string fingerprint, double interval_s,
                 const Clock& clock = steady_clock());
  ~SnapshotWriter();  // writes what is pending, joins, and logs what the snapshots cost

  // The track stage, after each update: every interval, copies the
  // tracker's state and hands it to the writer thread. Returns whether it did.
  bool after_update(const Tracker& t);
  // The final snapshot (a drain): written before it returns.
  void write_final(const Tracker& t);

  std::uint64_t written() const { return written_.load(); }
  std::uint64_t failures() const { return failures_.load(); }

 private:
  TrackerSnapshot take(const Tracker& t, bool final);
  void write(const TrackerSnapshot& s, bool final);
  void loop();

  const std::string path_, source_, fingerprint_;
  const double interval_s_;
  const Clock& clock_;
  Clock::time_point next_{};
  int last_public_ = 0, max_issued_ = 0;  // public ids given per interval, for the reserve
  long taken_ = 0;                          // snapshots copied by the track stage,
  double copy_ms_sum_ = 0, copy_ms_max_ = 0;  // and what the copies took there (CPU time)

  std::mutex mu_;  // guards pending_ and closing_
  std::condition_variable cv_;
  std::optional<TrackerSnapshot> pending_;
  bool closing_ = false;
  std::mutex write_mu_;  // one write at a time; guards the two below
  bool wrote_final_ = false, failing_ = false;
  double write_ms_sum_ = 0, write_ms_max_ = 0;  // encode + write + fsync + rename, writer thread CPU time
  std::size_t last_bytes_ = 0;
  std::atomic<std::uint64_t> written_{0}, failures_{0};
  std::thread thread_;  // last: starts once the rest is ready
};

// The daemon's StageHook for one feed: restores the stages from the feed's
// snapshot (see the top of this file) and wraps the tracker so that it
// snapshots. `stop` is the feed's stop flag: a finish() while it is set is
// a drain, snapshotted before the targets end. A snapshot's age and the
// interval run on `clock`. Logs what it did.
void prepare_feed_state(PipelineStages& st, const FeedConfig& cfg, const std::string& state_dir,
                        const StateConfig& state, const std::atomic<bool>& stop, const Clock& clock = steady_clock());

}  // namespace cuetrack
