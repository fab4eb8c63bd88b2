// The whole configuration of one cuetrack run, from one YAML file.
//
// Every key has a default (see docs/config.md); unknown keys are errors, so
// a typo never silently falls back to a default. Errors name the file and
// the key path: "cuetrackd.yaml: tracker.max_age: must be >= 1, got 0".
#pragma once

#include <string>

#include "net/track_server.h"
#include "pipeline/association/tracker.h"
#include "pipeline/capture/source.h"
#include "pipeline/detection/detector.h"
#include "pipeline/features/appearance.h"
#include "pipeline/pipeline.h"

namespace cuetrack {

struct OutputConfig {
  std::string mot_file;   // MOTChallenge results file ("" = none)
  bool progress = true;   // progress line on a terminal (cuetrack track)
};

struct LogConfig {
  std::string level = "info";  // trace | debug | info | warn | error | off
};

struct Config {
  SourceConfig source;
  DetectorConfig detector;
  FeaturesConfig features;
  TrackerConfig tracker;
  PipelineConfig pipeline;
  ServerConfig server;
  OutputConfig output;
  LogConfig log;
};

// Parses YAML text; `name` prefixes error messages. Validates every section
// (the same checks the stages make), so a config that loads will start.
Config parse_config(const std::string& yaml, const std::string& name);
// Reads and parses a file. Throws InputError.
Config load_config(const std::string& path);
// Runs the stages' own validation (detector, features, tracker, pipeline, server keys).
void validate_config(const Config& cfg);

}  // namespace cuetrack
