// What both lifecycles (BaselineTracker, MdpTracker) do the same way to a
// target: the frame-order rule, a new or recycled target's reset, a matched
// observation, and the end of a target. One copy, so that the two cannot
// drift apart (their golden replays pin the behaviour bit for bit).
#pragma once

#include <memory>
#include <vector>

#include "pipeline/association/tracker_snapshot.h"
#include "pipeline/frame.h"
#include "pipeline/targets/kalman.h"
#include "pipeline/scoring/similarity.h"
#include "pipeline/targets/target.h"

namespace cuetrack {

// The frame clock of one tracker instance. advance() throws InputError
// ("cam0: frame 12 after frame 13: ...") when p.frame does not increase
// within a segment, and returns the frames since the previous packet (1 for
// the first of a segment; a gap in the numbering gives more). A new
// p.segment starts the numbering over (the caller ended every target).
struct FrameClock {
  long frames_seen = 0;
  int last_frame = 0;
  int segment = 0;
  int advance(const FramePacket& p);
};

// A target for a new track: the last of `spare` (ended targets kept for
// reuse, so a warm tracker does not allocate), else a new one with room for
// `history_length` observations.
std::unique_ptr<Target> take_target(std::vector<std::unique_ptr<Target>>& spare, std::size_t history_length);

// Resets every field of a new or recycled target (buffers keep their
// capacity) to a target born from `d` at `frame` with the given id: Kalman
// initiated on the box, one observation, one hit. The status is the caller's.
void init_target(Target& t, int id, const Detection& d, int frame, const KalmanBoxFilter& kf, double feature_momentum);

// Appends d as the target's observation at `frame` and blends its feature
// into the running mean (no Kalman update, no counters).
void push_observation(Target& t, const Detection& d, int frame, double feature_momentum);

// The id a target is reported under in state `s`: its public id, given at
// its first Tracked report from `next_public_id` (so ids count from 1 per
// tracker without gaps, and a tentative target that never gets there spends
// none); 0 (no id yet) for a tentative target.
int report_id(Target& t, TrackState s, int& next_public_id);

// Reports `out` (its state, box and score the caller's) for the target in
// p.tracks: out.id from report_id, and a Tracked report counts towards the
// target's TrackEnd (first and last Tracked frame, Tracked frames).
void report_track(Target& t, TrackOutput out, FramePacket& p, int& next_public_id);

// The target's end: a TrackEnd in p.ended when it was ever reported Tracked
// (a target that never got there ends silently), and the similarity forgets it.
void end_target(const Target& t, Similarity& sim, FramePacket& p);

// Identities across restarts (Tracker::snapshot / restore): the counters
// and the clock into a snapshot; the checks before a restore (the lifecycle,
// a tracker that has not run yet: InputError naming the snapshot's source);
// the counters and the clock back (ids only rise; a restore skips
// s.id_reserve public ids after a snapshot that is not final).
void fill_snapshot_clock(TrackerSnapshot& s, const FrameClock& clock, int next_id, int next_public_id);
void check_restore(const TrackerSnapshot& s, const char* lifecycle, const FrameClock& clock, std::size_t live);
void restore_clock(const TrackerSnapshot& s, FrameClock& clock, int& next_id, int& next_public_id);

}  // namespace cuetrack
