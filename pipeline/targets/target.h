// A target: identity, a bounded history of what was observed, the Kalman
// motion state and the lifecycle counters.
//
// Plain data, owned and updated by the tracker (association stage); a
// Similarity only reads it. The history is what a learned, sequence-based
// similarity (the paper's appearance/motion/interaction LSTMs) consumes:
// boxes give velocities and occupancy grids, features give appearance.
#pragma once

#include <cstddef>
#include <vector>

#include "core/box.h"
#include "pipeline/targets/kalman.h"

namespace cuetrack {

// Fixed-capacity ring buffer: push() overwrites the oldest element once full.
// Elements are assigned in place, so a warm buffer of vectors (features)
// does not allocate again.
template <class T>
class RingBuffer {
 public:
  explicit RingBuffer(std::size_t capacity = 1) : data_(capacity ? capacity : 1) {}
  std::size_t capacity() const { return data_.size(); }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  void clear() { size_ = 0, head_ = 0; }
  // Slot for a new newest element (the caller assigns into it).
  T& push() {
    T& slot = data_[(head_ + size_) % data_.size()];
    if (size_ < data_.size()) ++size_;
    else head_ = (head_ + 1) % data_.size();
    return slot;
  }
  // i = 0 is the oldest kept element, size()-1 the newest.
  const T& operator[](std::size_t i) const { return data_[(head_ + i) % data_.size()]; }
  const T& back() const { return (*this)[size_ - 1]; }

 private:
  std::vector<T> data_;
  std::size_t head_ = 0, size_ = 0;
};

// One frame in which the target was matched to a detection.
struct TargetObservation {
  int frame = 0;
  Box box;                     // the detection's box
  double score = 0;            // the detection's score
  std::vector<float> feature;  // the detection's feature (empty without pixels)
};

// Internal lifecycle of the baseline. Tentative: not yet min_hits
// consecutive matches. Confirmed: born; reported Tracked when matched in the
// current frame and Lost while coasting. The MDP lifecycle keeps
// its own states in its own tracker and may ignore this field.
enum class TargetStatus : int { Tentative = 0, Confirmed };

struct Target {
  explicit Target(std::size_t history_length = 30) : history(history_length) {}

  int id = 0;         // >= 1, unique within one tracker (the similarity's key; tentative targets use one too)
  int public_id = 0;  // the id users see: given when first reported Tracked, 1, 2, ... without gaps; 0 before
  TargetStatus status = TargetStatus::Tentative;

  // Motion: the Kalman state, predicted to the current frame before scoring
  // and corrected after a match; predicted is mean-state box after predict().
  KalmanState kalman;
  Box predicted;

  // What was seen: the last `history_length` matched observations.
  RingBuffer<TargetObservation> history;
  // Appearance summary: exponential moving average of the matched features,
  // L2-normalised; empty while no feature has been seen.
  std::vector<float> feature;

  // Counters (frames are the packets' 1-based frame numbers).
  int birth_frame = 0;        // frame of the first detection
  int last_seen_frame = 0;    // frame of the last match
  int hits = 0;               // matches in total
  int hit_streak = 0;         // consecutive matches up to the last match
  int time_since_update = 0;  // frames since the last match (0: matched this frame)
  int age = 0;                // frames since birth
  double score = 0;           // last matched detection's score

  // Reporting: frames reported as TrackState::Tracked.
  int first_tracked_frame = 0;
  int last_tracked_frame = 0;
  int tracked_frames = 0;

  const TargetObservation* last_observation() const { return history.empty() ? nullptr : &history.back(); }
};

// A target's appearance memory: the running mean of L2-normalised features,
// mean = m * mean + (1 - m) * f, renormalised in place (no allocation once
// sized). An empty `f` (no pixels) leaves it unchanged; a size change is an
// InputError (the features stage must keep one layout per source).
void blend_feature(std::vector<float>& mean, const std::vector<float>& f, double momentum);

}  // namespace cuetrack
