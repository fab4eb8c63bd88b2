// BuiltinDetector: cuetrack's own person detector for live feeds from a
// STATIC camera (fixed CCTV, PETS 2009, vtest.avi).
//
// Pipeline, all on a downscaled copy of the frame (cfg.scale):
//   1. MOG2 background subtraction; shadow pixels are dropped;
//   2. morphology: opening removes speckle, a tall closing joins the pieces
//      of one body (head, torso, legs) without joining side-by-side people;
//   3. connected components -> candidate boxes;
//   4. fragments stacked vertically (a torso above legs) are merged when the
//      union still fits the expected person height at that image row;
//   5. blobs wider than one expected person are split into k people at the
//      valleys of their column foreground profile; blobs much taller than
//      expected (one person in front of another) give the front person at
//      the bottom and the rest is examined again;
//   6. boxes too small, too large or too empty are dropped; the score is the
//      foreground fill of the box times how well its size fits the
//      perspective model, in [0, 1].
// The perspective model h(y_bottom) = a*y + b is learnt online by weighted
// least squares (with forgetting) from blobs that look like one person, so
// no scene calibration is needed; until it has enough samples blobs are
// reported as they are.
//
// Limitations: a moving (panning, hand-held, vehicle) camera makes the whole
// frame "foreground"; people standing still for about `history` frames fade
// into the background; a crowd that merges into one blob is split only by
// width. Use kind=file (public detections) or a user-supplied detector there.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pipeline/detection/detector.h"

namespace cuetrack {

class BuiltinDetector final : public Detector {
 public:
  // Throws InputError naming the key (detector.builtin.<key>) for bad values.
  explicit BuiltinDetector(const BuiltinDetectorConfig& cfg = {}, double min_score = -std::numeric_limits<double>::infinity());
  ~BuiltinDetector() override;
  BuiltinDetector(const BuiltinDetector&) = delete;
  BuiltinDetector& operator=(const BuiltinDetector&) = delete;

  // Needs pixels (throws InputError on an empty Mat) and frames in order; a
  // change of frame size resets the background model.
  std::vector<Detection> detect(const cv::Mat& bgr, int frame) override;
  std::string name() const override { return "builtin"; }

  // Current perspective model (expected box height at a bottom row, in
  // full-frame pixels); false while it has too few samples.
  bool perspective(double* a, double* b) const;

  // Foreground mask (downscaled, 0/255) of the last frame, for debugging.
  const cv::Mat& last_mask() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Throws InputError naming `detector.builtin.<key>` for an out-of-range value.
void validate(const BuiltinDetectorConfig& cfg);

}  // namespace cuetrack
