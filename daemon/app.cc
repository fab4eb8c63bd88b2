#include "daemon/app.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "pipeline/association/active_policy.h"
#include "pipeline/association/tracker.h"
#include "pipeline/capture/source.h"
#include "pipeline/detection/detector.h"
#include "pipeline/features/appearance.h"
#include "pipeline/scoring/learned_similarity.h"

namespace cuetrack {
namespace fs = std::filesystem;

namespace {

// The MDP reads the learned Active policy of detector.family unless tracker.mdp.accept_min_score overrides it.
bool uses_active_policy(const FeedConfig& cfg) {
  return cfg.tracker.lifecycle == "mdp" && cfg.tracker.mdp.active_policy.empty() &&
         cfg.tracker.mdp.accept_min_score == -INFINITY;
}

std::string detections_of(FeedConfig& cfg) {
  if (cfg.source.name.empty()) {
    fs::path p(cfg.source.uri);
    if (p.filename().empty()) p = p.parent_path();
    cfg.source.name = p.has_stem() ? p.stem().string() : cfg.source.uri;
  }
  if (cfg.detector.kind == "file") return "detections from " + cfg.detector.det_file;
  if (resolve_source_kind(cfg.source) == "mot") {
    const fs::path det = fs::path(cfg.source.uri) / "det" / "det.txt";
    std::error_code ec;
    if (fs::is_regular_file(det, ec)) {
      cfg.detector.kind = "file";
      cfg.detector.det_file = det.string();
      return "detections from " + det.string();
    }
  }
  return "detections from the " + cfg.detector.kind + " detector";
}

// Which similarity runs, and under `similarity: learned` which model file: a source without pixels (a
// MOTChallenge folder without images) has no appearance, so the learned similarity scores its pairs with
// the pixel-free model (tracker.learned.model_no_appearance, target_<cues without A> by default).
std::string similarity_of(const FeedConfig& cfg) {
  if (cfg.tracker.similarity != "learned") return "; similarity " + cfg.tracker.similarity;
  if (source_has_pixels(cfg.source)) return "; similarity learned: " + learned_model_path(cfg.tracker.learned);
  const std::string m = learned_model_no_appearance_path(cfg.tracker.learned);
  return "; similarity learned, the source has no pixels: " +
         (m.empty() ? std::string("no pixel-free model (tracker.learned.model_no_appearance)") : "pixel-free model " + m);
}

}  // namespace

std::string resolve_feed(FeedConfig& cfg, double source_fps) {
  resolve_model_paths(cfg);  // callers may have changed paths after loading
  std::string what = detections_of(cfg);
  // The motion cue's velocities are per second, as trained: take the
  // source's frame rate unless the config gives one (PETS09 runs at 7 fps,
  // MOT17 at 14-30; 25 would misread their speeds).
  if (cfg.tracker.learned.fps == 0 && source_fps > 0) cfg.tracker.learned.fps = source_fps;
  what += similarity_of(cfg);
  if (uses_active_policy(cfg)) {
    const ActivePolicyChoice c =
        choose_active_policy(cfg.detector.family, cfg.detector.kind, cfg.detector.det_file, cfg.detector.policy_dir);
    cfg.tracker.mdp.active_policy = c.path;
    what += c.path.empty() ? "; no Active policy (" + c.why + ")"
                           : "; Active policy " + c.family + " (" + c.why + "): " + c.path;
  }
  return what;
}

std::unique_ptr<Pipeline> build_pipeline(const FeedConfig& in, std::vector<FrameSink*> sinks, const StageHook& hook) {
  FeedConfig cfg = in;
  PipelineStages st;
  st.source = open_source(cfg.source);  // validates the source keys
  resolve_feed(cfg, st.source->fps());
  validate_feed(cfg);  // once, on the resolved values
  st.name = cfg.source.name;
  st.detector = make_detector(cfg.detector);
  st.features = make_appearance_extractor(cfg.features);
  st.tracker = make_tracker(cfg.tracker);
  st.sinks = std::move(sinks);
  if (hook) hook(st);
  return std::make_unique<Pipeline>(cfg.pipeline, std::move(st));
}

void print_summary(std::ostream& out, const RunSummary& s) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "frames %d in %.2f s: %.1f Hz", s.frames, s.seconds, s.hz);
  out << buf;
  if (s.dropped) out << " (" << s.dropped << " live frames dropped)";
  out << "\nlatency ms         p50       p95       p99\n";
  auto row = [&](const char* name, const LatencyHistogram& h) {
    std::snprintf(buf, sizeof buf, "  %-12s %9.3f %9.3f %9.3f\n", name, h.quantile(0.5), h.quantile(0.95), h.quantile(0.99));
    out << buf;
  };
  for (int i = 0; i < kStageCount; ++i) row(stage_name(i), s.latency.stage[std::size_t(i)]);
  row("total", s.latency.total);
}

std::string summary_json(const RunSummary& s, const std::string& source) {
  nlohmann::json j;
  j["source"] = source;
  j["frames"] = s.frames;
  j["seconds"] = s.seconds;
  j["hz"] = s.hz;
  j["dropped"] = s.dropped;
  auto hist = [](const LatencyHistogram& h) {
    return nlohmann::json{{"p50", h.quantile(0.5)}, {"p95", h.quantile(0.95)}, {"p99", h.quantile(0.99)},
                          {"mean", h.mean()}, {"max", h.max()}};
  };
  for (int i = 0; i < kStageCount; ++i) j["latency_ms"][stage_name(i)] = hist(s.latency.stage[std::size_t(i)]);
  j["latency_ms"]["total"] = hist(s.latency.total);
  return j.dump();
}

}  // namespace cuetrack
