#include "pipeline/detection/detector.h"

#include <cmath>

#include "core/error.h"
#include "pipeline/detection/builtin.h"
#include "pipeline/detection/darknet.h"
#include "pipeline/detection/det_file.h"

namespace cuetrack {

Detector::~Detector() = default;

namespace {
[[noreturn]] void bad(const std::string& key, const std::string& why) { throw InputError("detector." + key + ": " + why); }
}  // namespace

void validate(const DetectorConfig& cfg) {
  if (cfg.kind != "file" && cfg.kind != "builtin" && cfg.kind != "darknet")
    bad("kind", "unknown value '" + cfg.kind + "' (expected file|builtin|darknet)");
  if (std::isnan(cfg.min_score)) bad("min_score", "must be a number (use -inf to keep every box)");
  if (cfg.family.empty()) bad("family", "must not be empty (auto, none, a family name or a policy file)");
  if (cfg.kind == "file" && cfg.det_file.empty()) bad("det_file", "required when detector.kind is 'file'");
  if (cfg.kind == "builtin") validate(cfg.builtin);
  if (cfg.kind == "darknet") {
    if (cfg.darknet_cfg.empty()) bad("darknet_cfg", "required when detector.kind is 'darknet'");
    if (cfg.darknet_weights.empty()) bad("darknet_weights", "required when detector.kind is 'darknet'");
    if (cfg.darknet_input < 32 || cfg.darknet_input % 32 != 0)
      bad("darknet_input", "must be a positive multiple of 32, got " + std::to_string(cfg.darknet_input));
    if (cfg.darknet_class < 0) bad("darknet_class", "must be >= 0, got " + std::to_string(cfg.darknet_class));
    if (!(cfg.darknet_nms > 0 && cfg.darknet_nms <= 1))
      bad("darknet_nms", "must be in (0, 1], got " + std::to_string(cfg.darknet_nms));
  }
}

std::unique_ptr<Detector> make_detector(const DetectorConfig& cfg) {
  validate(cfg);
  if (cfg.kind == "file") return std::make_unique<DetFileDetector>(cfg.det_file, cfg.min_score);
  if (cfg.kind == "darknet") return std::make_unique<DarknetDetector>(cfg);
  return std::make_unique<BuiltinDetector>(cfg.builtin, cfg.min_score);
}

}  // namespace cuetrack
