// What `cuetrack track` and `cuetrackd` share: building one source's
// pipeline from a Config, so that both produce the same tracks for the
// same input and config.
#pragma once

#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "config/config.h"
#include "pipeline/pipeline.h"

namespace cuetrack {

// For a MOTChallenge folder given without detections: use its det/det.txt
// (kind "file") when present. Returns a description of what was chosen.
std::string resolve_detections(FeedConfig& cfg);

// Runs on the built stages before the pipeline takes them (the daemon wraps
// source and tracker to restore and snapshot a feed: daemon/tracker_state.h).
using StageHook = std::function<void(PipelineStages&)>;

// Opens the source and builds every stage. Throws InputError.
std::unique_ptr<Pipeline> build_pipeline(const FeedConfig& cfg, std::vector<FrameSink*> sinks,
                                         const StageHook& hook = {});

// The human summary: frames, Hz, per-stage p50/p95/p99 latency.
void print_summary(std::ostream& out, const RunSummary& s);
// The same as one JSON object (for benchmarks and scripts).
std::string summary_json(const RunSummary& s, const std::string& source);

}  // namespace cuetrack
