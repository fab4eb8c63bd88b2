// Building blocks of the tracker tests' scenes: a detection given by its
// centre, and the track of one public id in a packet.
#pragma once

#include "pipeline/frame.h"

namespace cuetrack::testing {

// A detection of size w x h centred on (cx, cy), with no features.
inline Detection det(double cx, double cy, double w = 40, double h = 100, double score = 1.0) {
  return Detection{Box{cx - w / 2, cy - h / 2, w, h}, score, {}};
}

// The track with public id `id` in p.tracks, nullptr when there is none.
inline const TrackOutput* find_id(const FramePacket& p, int id) {
  for (const auto& t : p.tracks)
    if (t.id == id) return &t;
  return nullptr;
}

}  // namespace cuetrack::testing
