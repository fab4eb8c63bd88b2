// A tracker's state on disk, so identities survive a daemon restart: the
// live targets with their histories, Kalman states and counters, and the
// next id (docs/faults.md, "kill -9 with restore").
//
// File layout (version 2, little-endian):
//   "CTSNAP\r\n"              8 bytes, magic
//   u32 version               2
//   u32 payload size          bytes after this header
//   u32 CRC-32 of the payload (zlib's polynomial)
//   payload: source, lifecycle, config (u32 length + bytes each),
//            i64 saved_unix_ms, u32 flags (bit 0: final), i32 next_id,
//            i32 next_public_id, i32 id_reserve, i32 last_frame,
//            i64 frames_seen, u32 n + n f64 tracker extra, u32 target count,
//            then per target i32 id, i32 public_id, i32 state, 9 x i32
//            counters, f64 score, 8 + 64 f64 Kalman mean and covariance,
//            4 f64 predicted box, u32 n + n f32 feature, u32 n + n f64
//            target extra, u32 n observations, each i32 frame, 4 f64 box,
//            f64 score, u32 n + n f32 feature.
// The reader checks everything (magic, version, sizes against what is left,
// checksum, finite numbers, ids below next_id and unique, public ids below
// next_public_id and unique, frames not after last_frame) and throws
// InputError naming the file and the fault; it never reads past the input
// nor allocates more than the input's size.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "pipeline/targets/target.h"

namespace cuetrack {

struct TargetSnapshot {
  int id = 0;         // the tracker's internal key (the similarity's)
  int public_id = 0;  // the id users saw (0: never reported Tracked)
  int state = 0;  // the lifecycle's own state code (baseline: TargetStatus; MDP: MdpState)
  KalmanState kalman;
  Box predicted;
  std::vector<TargetObservation> history;  // oldest first
  std::vector<float> feature;
  int birth_frame = 0, last_seen_frame = 0, hits = 0, hit_streak = 0, time_since_update = 0, age = 0;
  int first_tracked_frame = 0, last_tracked_frame = 0, tracked_frames = 0;
  double score = 0;
  std::vector<double> extra;  // the lifecycle's and the similarity's own per-target state, as they lay it out
};

struct TrackerSnapshot {
  std::string source;     // feed name
  std::string lifecycle;  // "baseline" | "mdp": a snapshot restores only into its own lifecycle
  // What the targets' state depends on beyond the lifecycle (the daemon's
  // fingerprint of the tracker and features settings): targets restore only
  // into the same configuration, ids into any.
  std::string config;
  std::int64_t saved_unix_ms = 0;
  bool final = false;      // written at a drain (SIGTERM): nothing happened after it
  int next_id = 1;         // the internal id counter: never goes back
  int next_public_id = 1;  // the public id counter: never goes back
  // Public ids the tracker may have given after a periodic (not final)
  // snapshot, before a crash: a restore skips them, so no id names two people.
  int id_reserve = 0;
  int last_frame = 0;      // frame number of the last update
  std::int64_t frames_seen = 0;  // frames of the current segment so far
  std::vector<double> extra;     // the lifecycle's own tracker-wide state
  std::vector<TargetSnapshot> targets;
};

inline constexpr std::uint32_t kSnapshotVersion = 2;

// The target's fields into a snapshot entry, and back (history capacity is
// the target's; a longer snapshot history keeps its newest entries). The
// extra state is the caller's.
TargetSnapshot snapshot_target(const Target& t, int state);
void restore_target(const TargetSnapshot& s, Target& t);

std::string encode_snapshot(const TrackerSnapshot& s);
// `name` (the file) prefixes every error: "NAME: truncated (...)".
TrackerSnapshot decode_snapshot(std::string_view bytes, const std::string& name);

// Atomically replaces `path`: writes PATH.tmp, fsyncs it, renames it over
// PATH and fsyncs the directory. Throws InputError naming the path.
void write_snapshot_file(const std::string& path, const TrackerSnapshot& s);
// The same with bytes already encoded.
void write_snapshot_bytes(const std::string& path, const std::string& bytes);
// Reads and decodes; InputError names the file (absent: "no such file").
TrackerSnapshot read_snapshot_file(const std::string& path);

}  // namespace cuetrack
