#include "config/config.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "core/error.h"

namespace cuetrack {
namespace {

// Reads one mapping of the YAML tree. Every key read is remembered, so that
// done() can reject the keys nobody asked for (typos).
class Section {
 public:
  Section(const YAML::Node& node, std::string path, const std::string& file)
      : node_(node), path_(std::move(path)), file_(file) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) fail("", "must be a mapping of keys to values");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    std::string where = path_;
    if (!key.empty()) where += (where.empty() ? "" : ".") + key;
    throw InputError(file_ + ": " + where + ": " + why);
  }

  template <class T>
  void get(const std::string& key, T& out) {
    seen_.insert(key);
    if (!node_ || !node_.IsMap()) return;
    const YAML::Node v = node_[key];
    if (!v || v.IsNull()) return;
    if (!v.IsScalar()) fail(key, "must be a single value");
    try {
      if constexpr (std::is_same_v<T, bool>) {
        out = v.as<bool>();
      } else if constexpr (std::is_integral_v<T>) {
        // Read as double first so "2.5" is an error, not 2.
        const double d = v.as<double>();
        if (d != std::floor(d) || std::fabs(d) > 2e9) fail(key, "must be an integer, got '" + v.Scalar() + "'");
        out = T(d);
      } else if constexpr (std::is_floating_point_v<T>) {
        const std::string& s = v.Scalar();
        if (s == "-inf" || s == "-.inf") out = -INFINITY;
        else if (s == "inf" || s == ".inf") out = INFINITY;
        else out = v.as<T>();
      } else {
        out = v.as<std::string>();
      }
    } catch (const YAML::Exception&) {
      const char* want = std::is_same_v<T, bool> ? "true or false" : std::is_arithmetic_v<T> ? "a number" : "a string";
      fail(key, std::string("must be ") + want + ", got '" + v.Scalar() + "'");
    }
  }

  Section child(const std::string& key) {
    seen_.insert(key);
    return Section(node_ && node_.IsMap() ? node_[key] : YAML::Node(), path_.empty() ? key : path_ + "." + key, file_);
  }

  void done() const {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!seen_.count(k)) fail(k, "unknown key");
    }
  }

 private:
  YAML::Node node_;
  std::string path_;
  const std::string& file_;
  std::set<std::string> seen_;
};

void read_source(Section s, SourceConfig& c) {
  s.get("name", c.name);
  s.get("uri", c.uri);
  s.get("kind", c.kind);
  s.get("loop", c.loop);
  s.get("max_frames", c.max_frames);
  s.get("realtime", c.realtime);
  s.get("width", c.width);
  s.get("height", c.height);
  s.get("fps", c.fps);
  s.done();
}

void read_detector(Section s, DetectorConfig& c) {
  s.get("kind", c.kind);
  s.get("det_file", c.det_file);
  s.get("min_score", c.min_score);
  {
    Section b = s.child("builtin");
    BuiltinDetectorConfig& d = c.builtin;
    b.get("scale", d.scale);
    b.get("history", d.history);
    b.get("var_threshold", d.var_threshold);
    b.get("detect_shadows", d.detect_shadows);
    b.get("warmup_frames", d.warmup_frames);
    b.get("aspect", d.aspect);
    b.get("min_height", d.min_height);
    b.get("max_height", d.max_height);
    b.get("min_fill", d.min_fill);
    b.get("learn_perspective", d.learn_perspective);
    b.get("persp_a", d.persp_a);
    b.get("persp_b", d.persp_b);
    b.get("persp_min_samples", d.persp_min_samples);
    b.done();
  }
  s.get("darknet_cfg", c.darknet_cfg);
  s.get("darknet_weights", c.darknet_weights);
  s.get("darknet_input", c.darknet_input);
  s.get("darknet_class", c.darknet_class);
  s.get("darknet_nms", c.darknet_nms);
  s.done();
}

void read_features(Section s, FeaturesConfig& c) {
  s.get("kind", c.kind);
  s.get("hue_bins", c.hue_bins);
  s.get("sat_bins", c.sat_bins);
  s.get("val_bins", c.val_bins);
  s.get("grain", c.grain);
  s.done();
}

void read_tracker(Section s, TrackerConfig& c) {
  s.get("lifecycle", c.lifecycle);
  s.get("similarity", c.similarity);
  s.get("min_hits", c.min_hits);
  s.get("max_age", c.max_age);
  s.get("second_stage", c.second_stage);
  s.get("second_stage_min_iou", c.second_stage_min_iou);
  s.get("kill_outside_frame", c.kill_outside_frame);
  s.get("report_filtered_box", c.report_filtered_box);
  s.get("lost_score_decay", c.lost_score_decay);
  s.get("history_length", c.history_length);
  s.get("feature_momentum", c.feature_momentum);
  s.get("kalman_std_position", c.kalman_std_position);
  s.get("kalman_std_velocity", c.kalman_std_velocity);
  s.get("iou_weight", c.iou_weight);
  s.get("center_weight", c.center_weight);
  s.get("appearance_weight", c.appearance_weight);
  s.get("gate_min_iou", c.gate_min_iou);
  s.get("gate_max_center_dist", c.gate_max_center_dist);
  s.get("gate_center_growth", c.gate_center_growth);
  s.get("gate_max_height_ratio", c.gate_max_height_ratio);
  s.get("gate_min_appearance", c.gate_min_appearance);
  s.done();
}

void read_pipeline(Section s, PipelineConfig& c) {
  s.get("max_in_flight", c.max_in_flight);
  s.get("live_queue", c.live_queue);
  s.get("threads", c.threads);
  s.done();
}

void read_server(Section s, ServerConfig& c) {
  s.get("host", c.host);
  s.get("port", c.port);
  s.get("client_queue", c.client_queue);
  s.get("slow_client_policy", c.slow_client_policy);
  s.get("max_clients", c.max_clients);
  s.get("send_buffer_bytes", c.send_buffer_bytes);
  s.done();
}

void read_output(Section s, OutputConfig& c) {
  s.get("mot_file", c.mot_file);
  s.get("progress", c.progress);
  s.done();
}

void read_log(Section s, LogConfig& c) {
  s.get("level", c.level);
  s.done();
}

}  // namespace

void validate_config(const Config& cfg) {
  validate(cfg.detector);
  if (cfg.detector.kind == "file" && cfg.detector.det_file.empty())
    throw InputError("detector.det_file: required when detector.kind is 'file'");
  make_appearance_extractor(cfg.features);  // validates its keys
  validate(cfg.tracker);
  validate(cfg.pipeline);
  static const std::set<std::string> levels = {"trace", "debug", "info", "warn", "error", "off"};
  if (!levels.count(cfg.log.level))
    throw InputError("log.level: unknown value '" + cfg.log.level + "' (expected trace|debug|info|warn|error|off)");
  validate(cfg.server);
}

Config parse_config(const std::string& yaml, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    throw InputError(name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  Config cfg;
  Section top(root, "", name);
  read_source(top.child("source"), cfg.source);
  read_detector(top.child("detector"), cfg.detector);
  read_features(top.child("features"), cfg.features);
  read_tracker(top.child("tracker"), cfg.tracker);
  read_pipeline(top.child("pipeline"), cfg.pipeline);
  read_server(top.child("server"), cfg.server);
  read_output(top.child("output"), cfg.output);
  read_log(top.child("log"), cfg.log);
  top.done();
  try {
    validate_config(cfg);
  } catch (const InputError& e) {
    throw InputError(name + ": " + e.what());
  }
  return cfg;
}

Config load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path);
}

}  // namespace cuetrack
