#include "pipeline/association/tracker.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "pipeline/association/baseline_tracker.h"
#include "pipeline/association/mdp_tracker.h"
#include "pipeline/scoring/learned_similarity.h"
#include "pipeline/scoring/similarity.h"

namespace cuetrack {
namespace {

[[noreturn]] void bad(const char* key, const std::string& why) {
  throw InputError(std::string("tracker.") + key + ": " + why);
}

template <class T>
std::string str(T v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void at_least(const char* key, int v, int lo) {
  if (v < lo) bad(key, "must be >= " + str(lo) + ", got " + str(v));
}

// [lo, hi] (or [lo, hi) when open_hi); NaN fails every comparison and is rejected.
void in_range(const char* key, double v, double lo, double hi, bool open_hi = false) {
  const bool ok = std::isfinite(v) && v >= lo && (open_hi ? v < hi : v <= hi);
  if (!ok) bad(key, "must be in [" + str(lo) + ", " + str(hi) + (open_hi ? ")" : "]") + ", got " + str(v));
}

void non_negative(const char* key, double v) {
  if (!(std::isfinite(v) && v >= 0)) bad(key, "must be a finite number >= 0, got " + str(v));
}

void positive(const char* key, double v) {
  if (!(std::isfinite(v) && v > 0)) bad(key, "must be a finite number > 0, got " + str(v));
}

void validate_learned(const TrackerConfig& c) {
  if (c.learned_cues.empty()) bad("learned_cues", "must name at least one of the cues A, M, I");
  std::string order;
  for (char ch : c.learned_cues) {
    if (ch != 'A' && ch != 'M' && ch != 'I') bad("learned_cues", "'" + c.learned_cues + "': only A, M and I are cues");
    if (order.find(ch) != std::string::npos) bad("learned_cues", "'" + c.learned_cues + "': a cue is repeated");
    order += ch;
  }
  if (c.learned_variant != "lstm" && c.learned_variant != "fcO" && c.learned_variant != "fcall")
    bad("learned_variant", "unknown '" + c.learned_variant + "' (known: lstm, fcO, fcall)");
  if (!(std::isfinite(c.learned_fps) && c.learned_fps >= 0))
    bad("learned_fps", "must be a finite number >= 0 (0: the source's frame rate), got " + str(c.learned_fps));
  at_least("learned_window", c.learned_window, 1);
  if (c.learned_window > 1000) bad("learned_window", "must be <= 1000, got " + str(c.learned_window));
  in_range("learned_min_prob", c.learned_min_prob, 0.0, 1.0);
  in_range("learned_gate_min_iou", c.learned_gate_min_iou, 0.0, 1.0);
  non_negative("learned_gate_max_center_dist", c.learned_gate_max_center_dist);
}

void validate_mdp(const TrackerConfig& c) {
  auto int_range = [](const char* key, int v, int lo, int hi) {
    if (v < lo || v > hi) bad(key, "must be in [" + str(lo) + ", " + str(hi) + "], got " + str(v));
  };
  int_range("mdp_active_frames", c.mdp_active_frames, 1, 1000);
  if (std::isnan(c.mdp_accept_min_score) || c.mdp_accept_min_score == std::numeric_limits<double>::infinity())
    bad("mdp_accept_min_score", "must be a number or -inf (scores not read), got " + str(c.mdp_accept_min_score));
  in_range("mdp_track_min_iou", c.mdp_track_min_iou, 0.0, 1.0);
  if (!(c.mdp_track_min_iou > 0)) bad("mdp_track_min_iou", "must be > 0, got " + str(c.mdp_track_min_iou));
  int_range("mdp_max_unsupported", c.mdp_max_unsupported, 0, 1000);
  int_range("mdp_max_unsupported_no_pixels", c.mdp_max_unsupported_no_pixels, 0, 1000);
  int_range("mdp_max_lost", c.mdp_max_lost, 1, 100000);
  non_negative("mdp_max_lost_fps", c.mdp_max_lost_fps);
  in_range("mdp_exit_min_inside", c.mdp_exit_min_inside, 0.0, 1.0);
  positive("mdp_search_widths", c.mdp_search_widths);
  non_negative("mdp_search_growth", c.mdp_search_growth);
  in_range("mdp_search_min_height_ratio", c.mdp_search_min_height_ratio, 0.0, 1.0);
  if (!(c.mdp_search_min_height_ratio > 0))
    bad("mdp_search_min_height_ratio", "must be > 0, got " + str(c.mdp_search_min_height_ratio));
  in_range("mdp_ambiguity_min_iou", c.mdp_ambiguity_min_iou, 0.0, 1.0);
  if (!(c.mdp_ambiguity_min_iou > 0)) bad("mdp_ambiguity_min_iou", "must be > 0, got " + str(c.mdp_ambiguity_min_iou));
  in_range("mdp_ambiguity_weight", c.mdp_ambiguity_weight, 0.0, 1.0);
  in_range("mdp_birth_max_iou", c.mdp_birth_max_iou, 0.0, 1.0);
  if (!(c.mdp_birth_max_iou > 0)) bad("mdp_birth_max_iou", "must be > 0, got " + str(c.mdp_birth_max_iou));
  int_range("mdp_flow_grid", c.mdp_flow_grid, 2, 50);
  int_range("mdp_templates", c.mdp_templates, 1, 10);  // kMdpTemplates (mdp_tracker.h)
  int_range("mdp_flow_window", c.mdp_flow_window, 3, 101);
  int_range("mdp_flow_levels", c.mdp_flow_levels, 0, 8);
  positive("mdp_flow_max_fb_error", c.mdp_flow_max_fb_error);
  in_range("mdp_flow_min_reliable", c.mdp_flow_min_reliable, 0.0, 1.0);
  if (!(c.mdp_flow_min_reliable > 0)) bad("mdp_flow_min_reliable", "must be > 0, got " + str(c.mdp_flow_min_reliable));
  if (!(std::isfinite(c.mdp_flow_max_scale_change) && c.mdp_flow_max_scale_change >= 1))
    bad("mdp_flow_max_scale_change", "must be a finite number >= 1, got " + str(c.mdp_flow_max_scale_change));
}

}  // namespace

// The model files of `similarity: learned` (see TrackerConfig).
std::string learned_model_path(const TrackerConfig& c) {
  if (!c.learned_model.empty()) return c.learned_model;
  std::string cues;
  for (char ch : std::string("AMI"))
    if (c.learned_cues.find(ch) != std::string::npos) cues += ch;
  const std::string suffix = c.learned_variant == "lstm" ? "" : "_" + c.learned_variant;
  return (std::filesystem::path(c.learned_model_dir) / ("target_" + cues + suffix + ".ctw")).string();
}

std::string learned_model_no_appearance_path(const TrackerConfig& c) {
  if (c.learned_model_no_appearance == "none") return "";
  if (!c.learned_model_no_appearance.empty()) return c.learned_model_no_appearance;
  std::string cues;
  for (char ch : std::string("MI"))
    if (c.learned_cues.find(ch) != std::string::npos) cues += ch;
  if (cues.empty() || c.learned_cues.find('A') == std::string::npos || !c.learned_model.empty()) return "";
  const std::string suffix = c.learned_variant == "lstm" ? "" : "_" + c.learned_variant;
  const auto p = std::filesystem::path(c.learned_model_dir) / ("target_" + cues + suffix + ".ctw");
  std::error_code ec;
  return std::filesystem::exists(p, ec) ? p.string() : "";
}

Tracker::~Tracker() = default;

void validate(const TrackerConfig& c) {
  if (c.lifecycle != "baseline" && c.lifecycle != "mdp")
    bad("lifecycle", "unknown '" + c.lifecycle + "' (known: baseline, mdp)");
  if (c.lifecycle == "mdp") validate_mdp(c);
  // Keep the two names below in sync with make_similarity / make_tracker.
  if (c.similarity != "handcrafted" && c.similarity != "learned")
    bad("similarity", "unknown '" + c.similarity + "' (known: handcrafted, learned)");
  if (c.similarity == "learned") validate_learned(c);
  at_least("min_hits", c.min_hits, 1);
  at_least("max_age", c.max_age, 1);
  in_range("second_stage_min_iou", c.second_stage_min_iou, 0.0, 1.0);
  if (!(c.second_stage_min_iou > 0)) bad("second_stage_min_iou", "must be > 0, got " + str(c.second_stage_min_iou));
  in_range("lost_score_decay", c.lost_score_decay, 0.0, 1.0);
  at_least("history_length", c.history_length, 1);
  if (c.history_length > 10000) bad("history_length", "must be <= 10000, got " + str(c.history_length));
  in_range("feature_momentum", c.feature_momentum, 0.0, 1.0, true);
  positive("kalman_std_position", c.kalman_std_position);
  positive("kalman_std_velocity", c.kalman_std_velocity);
  non_negative("iou_weight", c.iou_weight);
  non_negative("center_weight", c.center_weight);
  non_negative("appearance_weight", c.appearance_weight);
  if (!(c.iou_weight + c.center_weight > 0))
    bad("iou_weight", "iou_weight + center_weight must be > 0 (without features only these terms remain)");
  in_range("gate_min_iou", c.gate_min_iou, 0.0, 1.0);
  non_negative("gate_max_center_dist", c.gate_max_center_dist);
  non_negative("gate_center_growth", c.gate_center_growth);
  if (!(std::isfinite(c.gate_max_height_ratio) && c.gate_max_height_ratio >= 1))
    bad("gate_max_height_ratio", "must be a finite number >= 1, got " + str(c.gate_max_height_ratio));
  in_range("gate_min_appearance", c.gate_min_appearance, 0.0, 1.0);
}

std::unique_ptr<Similarity> make_similarity(const TrackerConfig& c) {
  // Keyed by c.similarity; validate() lists the same names.
  if (c.similarity == "handcrafted") {
    HandcraftedParams p;
    p.iou_weight = c.iou_weight;
    p.center_weight = c.center_weight;
    p.appearance_weight = c.appearance_weight;
    p.gate_min_iou = c.gate_min_iou;
    p.gate_max_center_dist = c.gate_max_center_dist;
    p.gate_center_growth = c.gate_center_growth;
    p.gate_max_height_ratio = c.gate_max_height_ratio;
    p.gate_min_appearance = c.gate_min_appearance;
    return std::make_unique<HandcraftedSimilarity>(p);
  }
  if (c.similarity == "learned") {
    LearnedParams p;
    p.model = learned_model_path(c);
    p.model_no_appearance = learned_model_no_appearance_path(c);
    p.cues = c.learned_model.empty() ? c.learned_cues : std::string();
    p.fps = c.learned_fps > 0 ? c.learned_fps : kDefaultLearnedFps;
    p.window = c.learned_window;
    p.min_prob = c.learned_min_prob;
    p.prefilter = c.learned_prefilter;
    p.gate.gate_min_iou = c.learned_gate_min_iou;
    p.gate.gate_max_center_dist = c.learned_gate_max_center_dist;
    p.gate.gate_center_growth = c.gate_center_growth;
    p.gate.gate_max_height_ratio = c.gate_max_height_ratio;
    return std::make_unique<LearnedSimilarity>(p);
  }
  bad("similarity", "unknown '" + c.similarity + "' (known: handcrafted, learned)");
}

std::unique_ptr<Tracker> make_tracker(const TrackerConfig& c) {
  validate(c);
  if (c.lifecycle == "mdp") return std::make_unique<MdpTracker>(c, make_similarity(c));
  return std::make_unique<BaselineTracker>(c, make_similarity(c));
}

}  // namespace cuetrack
