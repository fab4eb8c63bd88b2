// The plain data that moves through the pipeline, one FramePacket a frame.
//
//   capture -> detection -> features -> scoring -> association -> output
//
// Each stage fills its part of the packet and records the time it spent in
// stage_ms[stage]; nothing here knows about the code that moves packets.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "core/box.h"

namespace cuetrack {

enum class Stage : int { Capture = 0, Detection, Features, Scoring, Association, Output };
inline constexpr int kStageCount = 6;
// Stable names, used in summaries, the stream and the benchmarks.
const char* stage_name(Stage s);
inline const char* stage_name(int s) { return stage_name(Stage(s)); }

struct Detection {
  Box box;
  double score = 0;            // the detector's score, on the source's own scale
  std::vector<float> feature;  // appearance feature, L2-normalised; empty when no pixels
};

// Lifecycle states as streamed to clients. The MDP tracker (Active, Tracked,
// Lost, Inactive) maps onto these; the baseline uses Tentative/Tracked/Lost.
enum class TrackState : int { Tentative = 0, Tracked, Lost };
const char* track_state_name(TrackState s);

struct TrackOutput {
  int id = 0;  // >= 1, unique within one tracker instance; 0 for a Tentative track (no public id yet)
  Box box;
  double score = 0;  // confidence of the box: the matched detection's score, decaying when predicted
  TrackState state = TrackState::Tracked;
};

// A track that ended in this frame (it will never be reported again).
struct TrackEnd {
  int id = 0;
  int first_frame = 0;
  int last_frame = 0;  // last frame it was reported as Tracked
  int length = 0;      // number of frames it was reported as Tracked
};

struct FramePacket {
  std::string source;          // source name (config) or input path
  int frame = 0;               // 1-based frame number, as in MOTChallenge files
  // Segment of the source: frame numbers increase within one segment and
  // may start over in the next. A source bumps it where its numbering
  // restarts (a looping file wraps); the pipeline also starts a new segment
  // when a frame number does not increase, whatever the source. The tracker
  // ends every target at a segment boundary; ids keep growing.
  int segment = 0;
  std::int64_t capture_unix_ns = 0;  // wall clock when the frame was captured
  std::int64_t capture_steady_ns = 0;  // steady clock at capture, for latency
  cv::Mat image;               // BGR; empty when the source has no pixels
  int width = 0, height = 0;   // frame size (known even without pixels)
  std::vector<Detection> detections;
  std::vector<TrackOutput> tracks;  // tracks to report for this frame
  std::vector<TrackEnd> ended;      // tracks that ended at this frame
  std::array<double, kStageCount> stage_ms{};  // milliseconds spent in each stage
  bool has_pixels() const { return !image.empty(); }
};

}  // namespace cuetrack
