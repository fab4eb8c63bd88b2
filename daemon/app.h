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

// The one pass that fills in what a feed's config leaves to be found, before
// it is validated: relative model paths, source.name from the URI, a
// MOTChallenge folder's det/det.txt when no detections are given (kind
// "file"), tracker.learned.fps from the source's frame rate when it is 0
// (source_fps 0: not known yet), and the MDP's Active policy from
// detector.family. Returns a description of what was chosen, naming the
// similarity that runs (under `learned`, its model file, or the pixel-free
// one where the source has no pixels: source_has_pixels). Running it
// again (build_pipeline does, with the source's rate) changes nothing else.
std::string resolve_feed(FeedConfig& cfg, double source_fps = 0);
inline std::string resolve_detections(FeedConfig& cfg) { return resolve_feed(cfg); }

// Runs on the built stages before the pipeline takes them (the daemon wraps
// source and tracker to restore and snapshot a feed: daemon/tracker_state.h).
using StageHook = std::function<void(PipelineStages&)>;

// Opens the source, resolves the feed (resolve_feed with the source's frame
// rate), validates it once (validate_feed: keys and files, loading nothing)
// and builds every stage, each loading its model files once. Throws InputError.
std::unique_ptr<Pipeline> build_pipeline(const FeedConfig& cfg, std::vector<FrameSink*> sinks,
                                         const StageHook& hook = {});

// The human summary: frames, Hz, per-stage p50/p95/p99 latency.
void print_summary(std::ostream& out, const RunSummary& s);
// The same as one JSON object (for benchmarks and scripts).
std::string summary_json(const RunSummary& s, const std::string& source);

}  // namespace cuetrack
