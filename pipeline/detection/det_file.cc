#include "pipeline/detection/det_file.h"

#include <algorithm>

#include "core/error.h"
#include "core/mot_format.h"

namespace cuetrack {

DetFileDetector::DetFileDetector(const std::string& path, double min_score) : path_(path) {
  std::vector<MotRow> rows = read_mot_file(path);  // throws InputError file:line
  // A line cut off in its 6th column ("...,20,4" of "...,20,40,0.9,-1,-1,-1":
  // a truncated copy, a full disk while it was written) still parses, as a
  // box 4 pixels high with no score. In a file whose lines carry scores, a
  // line without one is such a line: refused. (Cuts in the later columns
  // lose nothing a detector reads, or leave "-"/"" that do not parse.)
  const auto scored = std::find_if(rows.begin(), rows.end(), [](const MotRow& r) { return r.columns >= 7; });
  if (scored != rows.end())
    for (const MotRow& r : rows)
      if (r.columns < 7)
        throw InputError(path + ":" + std::to_string(r.line) + ": " + std::to_string(r.columns) +
                         " columns, no score, where line " + std::to_string(scored->line) +
                         " has one (a truncated line?)");
  // Stable: within a frame keep file order, so output is reproducible.
  std::stable_sort(rows.begin(), rows.end(), [](const MotRow& a, const MotRow& b) { return a.frame < b.frame; });
  int last = rows.empty() ? 0 : rows.back().frame;
  offsets_.assign(std::size_t(last) + 1, 0);
  boxes_.reserve(rows.size());
  std::size_t r = 0;
  for (int f = 1; f <= last; ++f) {
    for (; r < rows.size() && rows[r].frame == f; ++r) {
      if (!(rows[r].conf >= min_score)) continue;  // a NaN score compares false: dropped
      if (rows[r].box.area() <= 0) continue;       // zero-size boxes carry nothing to track
      Detection d;
      d.box = rows[r].box;
      d.score = rows[r].conf;
      boxes_.push_back(std::move(d));
    }
    offsets_[f] = boxes_.size();
  }
}

std::vector<Detection> DetFileDetector::detect(const cv::Mat&, int frame) {
  if (frame < 1 || frame > last_frame()) return {};
  return {boxes_.begin() + std::ptrdiff_t(offsets_[frame - 1]), boxes_.begin() + std::ptrdiff_t(offsets_[frame])};
}

}  // namespace cuetrack
