// Plain geometry: an axis-aligned box in pixels, top-left origin, as in
// MOTChallenge files (left, top, width, height).
#pragma once

namespace cuetrack {

struct Box {
  double x = 0;  // left
  double y = 0;  // top
  double w = 0;
  double h = 0;

  double right() const { return x + w; }
  double bottom() const { return y + h; }
  double cx() const { return x + 0.5 * w; }
  double cy() const { return y + 0.5 * h; }
  double area() const { return w > 0 && h > 0 ? w * h : 0.0; }
  bool operator==(const Box&) const = default;
};

// Intersection over union; 0 when either box is empty.
double iou(const Box& a, const Box& b);

// True when the box lies wholly outside a width x height image; false when
// the size is unknown (<= 0), so an unknown frame never ends a target.
bool outside_frame(const Box& b, int width, int height);

}  // namespace cuetrack
