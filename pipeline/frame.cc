#include "pipeline/frame.h"

namespace cuetrack {

const char* stage_name(Stage s) {
  switch (s) {
    case Stage::Capture: return "capture";
    case Stage::Detection: return "detection";
    case Stage::Features: return "features";
    case Stage::Scoring: return "scoring";
    case Stage::Association: return "association";
    case Stage::Output: return "output";
  }
  return "?";
}

const char* track_state_name(TrackState s) {
  switch (s) {
    case TrackState::Tentative: return "tentative";
    case TrackState::Tracked: return "tracked";
    case TrackState::Lost: return "lost";
  }
  return "?";
}

}  // namespace cuetrack
