#include "pipeline/detection/detector.h"

#include "core/error.h"
#include "core/registry.h"
#include "pipeline/detection/builtin.h"
#include "pipeline/detection/darknet.h"
#include "pipeline/detection/det_file.h"

namespace cuetrack {

Detector::~Detector() = default;

namespace {

// The registry of detector kinds: detector_kinds() lists it, make_detector() builds from it.
struct DetectorKind {
  const char* name;
  std::unique_ptr<Detector> (*make)(const DetectorConfig&);
};
const DetectorKind kDetectors[] = {
    {"file",
     [](const DetectorConfig& c) -> std::unique_ptr<Detector> {
       return std::make_unique<DetFileDetector>(c.det_file, c.min_score);
     }},
    {"builtin",
     [](const DetectorConfig& c) -> std::unique_ptr<Detector> {
       return std::make_unique<BuiltinDetector>(c.builtin, c.min_score);
     }},
    {"darknet",
     [](const DetectorConfig& c) -> std::unique_ptr<Detector> {
       return std::make_unique<DarknetDetector>(c.darknet, c.min_score);
     }},
};

}  // namespace

std::vector<std::string> detector_kinds() { return registry_names(kDetectors); }

void validate(const DetectorConfig& cfg) { validate_options("detector", cfg); }

std::unique_ptr<Detector> make_detector(const DetectorConfig& cfg) {
  validate(cfg);
  return find_entry(kDetectors, cfg.kind, "detector.kind").make(cfg);
}

}  // namespace cuetrack
