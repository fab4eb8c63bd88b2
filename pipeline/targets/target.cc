#include "pipeline/targets/target.h"

#include <cmath>
#include <string>

#include "core/error.h"

namespace cuetrack {

void blend_feature(std::vector<float>& mean, const std::vector<float>& f, double momentum) {
  if (f.empty()) return;
  if (mean.empty()) {
    mean = f;
    return;
  }
  if (mean.size() != f.size())
    throw InputError("tracker: appearance features differ in size (" + std::to_string(mean.size()) + " vs " +
                     std::to_string(f.size()) + "); the features stage must keep one layout per source");
  double norm = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    mean[k] = float(momentum * mean[k] + (1.0 - momentum) * f[k]);
    norm += double(mean[k]) * mean[k];
  }
  if (norm > 0) {
    const float inv = float(1.0 / std::sqrt(norm));
    for (float& v : mean) v *= inv;
  }
}

}  // namespace cuetrack
