// `cuetrack reid-eval`: re-identification figures of an appearance model on
// two folders of person crops (probe and gallery).
//
//   identity: the file name's prefix before the first '_' (Market-1501,
//             CUHK03 "NNNN_SS.jpg", GRID, ...), or the first capture group of
//             id_regex (the whole match when it has no group), searched in the file name.
//   camera:   the first capture group of camera_regex when given; otherwise
//             "c<digits>" or "cam<digits>" at the start of the second '_' field
//             (Market-1501 "0001_c1s1_..."). When both images' cameras are known,
//             gallery images of the query's identity seen by the query's camera are
//             excluded (the Market-1501 / CUHK03-NP rule); so is the query file itself
//             when probe and gallery are one folder.
//   ranking:  by cosine similarity of the L2-normalised features (ties keep gallery order).
//   figures:  CMC rank-1/5/10/20 (percent of queries whose first true match is
//             within the top k) and mAP, over queries that have at least one true match.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include "pipeline/features/appearance.h"

namespace cuetrack {

struct ReidEvalOptions {
  std::string probe, gallery;
  std::string model;       // ONNX file; "" = the project CNN (features.model default) for kind cnn
  std::string id_regex;    // "" = prefix before the first '_'
  std::string camera_regex;  // "" = c<digits> / cam<digits> in the second '_' field
  // Feature extractor: kind cnn | histogram, and the cnn input settings
  // (input_width/height, batch, rgb, scale, mean, std: see FeaturesConfig).
  FeaturesConfig features = [] {
    FeaturesConfig f;
    f.kind = "cnn";
    return f;
  }();
};

struct ReidMetrics {
  int queries = 0;          // queries evaluated
  int skipped = 0;          // queries without a true match in the gallery
  double rank[4] = {0, 0, 0, 0};  // CMC at ranks 1, 5, 10, 20, percent
  double map = 0;           // mean average precision, percent
};

// The figures for given features (L2-normalised), identities and cameras ("" = unknown).
// same_file[i] = index in the gallery of probe i's own file (or -1).
ReidMetrics reid_metrics(const std::vector<std::vector<float>>& probe, const std::vector<std::string>& probe_ids,
                         const std::vector<std::string>& probe_cams, const std::vector<std::vector<float>>& gallery,
                         const std::vector<std::string>& gallery_ids, const std::vector<std::string>& gallery_cams,
                         const std::vector<int>& same_file = {});

// Identity and camera of a file name (no folder) under the rules above; throws
// InputError naming the file when the identity cannot be parsed.
std::string reid_identity(const std::string& file_name, const std::string& id_regex);
std::string reid_camera(const std::string& file_name, const std::string& camera_regex);

// Returns the process exit code: 0 with the figures on `out`; 1 on bad input,
// with one line on `err` naming the folder, file or key at fault.
int run_reid_eval(const ReidEvalOptions& opt, std::ostream& out, std::ostream& err);

}  // namespace cuetrack
