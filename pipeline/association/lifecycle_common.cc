#include "pipeline/association/lifecycle_common.h"

#include <algorithm>
#include <limits>
#include <string>

#include "core/error.h"

namespace cuetrack {

int FrameClock::advance(const FramePacket& p) {
  if (p.segment != segment) {
    segment = p.segment;
    frames_seen = 0;
  }
  if (frames_seen > 0 && p.frame <= last_frame)
    throw InputError(p.source + ": frame " + std::to_string(p.frame) + " after frame " + std::to_string(last_frame) +
                     ": the tracker needs increasing frame numbers");
  const int steps = frames_seen > 0 ? p.frame - last_frame : 1;
  ++frames_seen;
  last_frame = p.frame;
  return steps;
}

void push_observation(Target& t, const Detection& d, int frame, double feature_momentum) {
  TargetObservation& o = t.history.push();
  o.frame = frame;
  o.box = d.box;
  o.score = d.score;
  o.feature = d.feature;  // assignment into a warm slot reuses its capacity
  blend_feature(t.feature, d.feature, feature_momentum);
}

void init_target(Target& t, int id, const Detection& d, int frame, const KalmanBoxFilter& kf, double feature_momentum) {
  t.id = id;
  t.public_id = 0;
  t.kalman = kf.initiate(d.box);
  t.predicted = d.box;
  t.history.clear();
  t.feature.clear();
  t.birth_frame = frame;
  t.age = 0;
  t.first_tracked_frame = t.last_tracked_frame = t.tracked_frames = 0;
  push_observation(t, d, frame, feature_momentum);
  t.last_seen_frame = frame;
  t.hits = t.hit_streak = 1;
  t.time_since_update = 0;
  t.score = d.score;
}

int report_id(Target& t, TrackState s, int& next_public_id) {
  if (t.public_id == 0 && s != TrackState::Tentative) t.public_id = next_public_id++;
  return t.public_id;
}

void report_track(Target& t, TrackOutput out, FramePacket& p, int& next_public_id) {
  out.id = report_id(t, out.state, next_public_id);
  if (out.state == TrackState::Tracked) {
    if (t.tracked_frames == 0) t.first_tracked_frame = p.frame;
    t.last_tracked_frame = p.frame;
    ++t.tracked_frames;
  }
  p.tracks.push_back(out);
}

void end_target(const Target& t, Similarity& sim, FramePacket& p) {
  if (t.tracked_frames > 0) p.ended.push_back(TrackEnd{t.public_id, t.first_tracked_frame, t.last_tracked_frame, t.tracked_frames});
  sim.on_target_removed(t.id);
}

std::unique_ptr<Target> take_target(std::vector<std::unique_ptr<Target>>& spare, std::size_t history_length) {
  if (spare.empty()) return std::make_unique<Target>(history_length);
  std::unique_ptr<Target> t = std::move(spare.back());
  spare.pop_back();
  return t;
}

void fill_snapshot_clock(TrackerSnapshot& s, const FrameClock& clock, int next_id, int next_public_id) {
  s.next_id = next_id;
  s.next_public_id = next_public_id;
  s.last_frame = clock.last_frame;
  s.frames_seen = clock.frames_seen;
}

void check_restore(const TrackerSnapshot& s, const char* lifecycle, const FrameClock& clock, std::size_t live) {
  if (s.lifecycle != lifecycle && !s.targets.empty())
    throw InputError(s.source + ": a snapshot of the " + s.lifecycle + " lifecycle cannot restore targets into the " +
                     lifecycle + " one");
  if (clock.frames_seen > 0 || live > 0) throw InputError(s.source + ": restore() after the tracker has run");
}

void restore_clock(const TrackerSnapshot& s, FrameClock& clock, int& next_id, int& next_public_id) {
  next_id = std::max(next_id, s.next_id);
  const long reserve = s.final ? 0 : s.id_reserve;
  const long want = std::min<long>(long(s.next_public_id) + reserve, std::numeric_limits<int>::max());
  next_public_id = std::max(next_public_id, int(want));
  clock.segment = 0;
  clock.last_frame = s.last_frame;
  clock.frames_seen = long(s.frames_seen);
}

}  // namespace cuetrack
