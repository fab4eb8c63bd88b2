#include "core/box.h"

#include <algorithm>

namespace cuetrack {

double iou(const Box& a, const Box& b) {
  const double ix = std::max(0.0, std::min(a.x + a.w, b.x + b.w) - std::max(a.x, b.x));
  const double iy = std::max(0.0, std::min(a.y + a.h, b.y + b.h) - std::max(a.y, b.y));
  const double inter = ix * iy;
  const double uni = a.w * a.h + b.w * b.h - inter;
  return uni > 0 ? inter / uni : 0.0;
}

bool outside_frame(const Box& b, int width, int height) {
  if (width <= 0 || height <= 0) return false;
  return b.right() <= 0 || b.bottom() <= 0 || b.x >= width || b.y >= height;
}

}  // namespace cuetrack
