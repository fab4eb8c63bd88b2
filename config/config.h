// The whole configuration of one cuetrack run, from one YAML file.
//
// Every key has a default (see docs/config.md); unknown keys are errors, so
// a typo never silently falls back to a default. Errors name the file and
// the key path: "cuetrackd.yaml: tracker.baseline.max_age: must be >= 1, got 0".
#pragma once

#include <string>
#include <vector>

#include "core/options.h"
#include "net/http_server.h"
#include "net/mqtt_publisher.h"
#include "net/track_server.h"
#include "pipeline/association/tracker.h"
#include "pipeline/capture/source.h"
#include "pipeline/detection/detector.h"
#include "pipeline/features/appearance.h"
#include "pipeline/pipeline.h"

namespace cuetrack {

struct OutputConfig {
  std::string mot_file;
  bool progress = true;

  template <class V>
  void visit(V& v) {
    v.field("mot_file", mot_file, "MOTChallenge results file, flushed every frame (none when empty)");
    v.field("progress", progress, "`cuetrack track`: a progress line on a terminal");
  }
  bool operator==(const OutputConfig&) const = default;
};

struct LogConfig {
  std::string level = "info";

  template <class V>
  void visit(V& v) {
    v.field("level", level, Choices{{"trace", "debug", "info", "warn", "error", "off"}}, "the least level logged");
  }
  bool operator==(const LogConfig&) const = default;
};

// Identities across restarts (docs/faults.md, "kill -9 with restore"): each
// live feed snapshots its tracker under the state directory and restores a
// recent snapshot at start. The directory: cuetrackd --state-dir, else
// `dir`, else $STATE_DIRECTORY (systemd's StateDirectory=), else none.
struct StateConfig {
  std::string dir;
  double interval_s = 2;
  double max_age_s = 10;  // the interval, the unit's RestartSec=2 after a crash and a start, with room

  template <class V>
  void visit(V& v) {
    v.field("dir", dir,
            "the state directory (created when missing); `\"\"`: `$STATE_DIRECTORY` when set, else no snapshots; "
            "`none`: no snapshots even under systemd");
    v.field("interval_s", interval_s, closed(0.05, 3600),
            "seconds between two snapshots of a live feed: what a kill -9 can lose");
    v.field("max_age_s", max_age_s, closed(0, 86400),
            "a live feed restores its targets from a snapshot at most this many seconds old; an older one restores "
            "the ids only. 10 covers `interval_s`, the unit's `RestartSec=2` after a crash and the start; the people "
            "are where the snapshot saw them only if they stood still, the others are found again by the tracker's "
            "own gates or get new ids");
  }
  bool operator==(const StateConfig&) const = default;
};

// Everything one feed's pipeline needs.
struct FeedConfig {
  SourceConfig source;
  DetectorConfig detector;
  FeaturesConfig features;
  TrackerConfig tracker;
  PipelineConfig pipeline;
  OutputConfig output;

  template <class V>
  void visit(V& v) {
    v.section("source", source);
    v.section("detector", detector);
    v.section("features", features);
    v.section("tracker", tracker);
    v.section("pipeline", pipeline);
    v.section("output", output);
  }
  bool operator==(const FeedConfig&) const = default;
};

// The top-level sections (the base FeedConfig) are the single feed when there
// is no `feeds:` list, and the defaults that every entry of `feeds:` starts
// from otherwise.
struct Config : FeedConfig {
  // Daemon-wide sections.
  ServerConfig server;
  HttpConfig http;
  MqttConfig mqtt;
  LogConfig log;
  StateConfig state;
  // `feeds:` entries, each the top-level sections overridden by its own
  // keys. Empty when the file has no `feeds:` list.
  std::vector<FeedConfig> feeds;
  // One line per old key spelling read ("file:3: tracker.learned_fps is deprecated ...");
  // the callers log them.
  std::vector<std::string> warnings;

  // The feeds to run: `feeds`, or the top-level sections as one feed.
  std::vector<FeedConfig> all_feeds() const;
  // The top-level sections as one feed.
  FeedConfig top_feed() const { return *this; }

  // Every section of the schema, in file order (`feeds:` is read apart: each entry is a FeedConfig).
  template <class V>
  void visit(V& v) {
    FeedConfig::visit(v);
    v.section("server", server);
    v.section("http", http);
    v.section("mqtt", mqtt);
    v.section("log", log);
    v.section("state", state);
  }
  bool operator==(const Config&) const = default;
};

// Parses YAML text; `name` prefixes error messages ("name:LINE: key: why" where the key is in the
// text). Validates every section (the same checks the stages make), so a config that loads will start.
Config parse_config(const std::string& yaml, const std::string& name);
// Reads and parses a file. Throws InputError.
Config load_config(const std::string& path);
// What runs without a config file (`cuetrack track` without --config): the
// best measured model of docs/accuracy.md, the MDP lifecycle with the
// hand-crafted similarity and colour histograms (the key defaults with
// tracker.lifecycle mdp). The paper's full model is features.kind cnn plus
// tracker.similarity learned; with the committed models it measured lower.
Config default_product_config();
// Every key path the loader reads ("tracker.baseline.max_age", ...), in file order: the schema's keys.
std::vector<std::string> config_keys();
// The keys declared by an options schema (core/options.h), in file order: what
// docs/config.md lists (`cuetrack config-keys` prints its rows) and what its check compares.
struct ConfigKey {
  std::string key;            // "tracker.mdp.max_lost"
  std::string default_value;  // "50", "true", "\"\"", "-inf", "[0.485, 0.456, 0.406]"
  std::string allowed;        // "in [1, 100000]", "baseline, mdp", "" (any)
  std::string doc;
};
std::vector<ConfigKey> config_schema();
// A key's row of the tables in docs/config.md: "| `key` | `default` | doc, allowed |".
std::string config_key_row(const ConfigKey& k);
// Old spellings still read with a warning: (old key path, new key path).
std::vector<std::pair<std::string, std::string>> config_renamed_keys();
// Relative model paths ("models/x.onnx") are looked up in the working
// directory, then $CUETRACK_MODELS_DIR's parent, the installed
// share/cuetrack/ and the source tree; the first that has the file wins.
// parse_config applies it to every feed.
void resolve_model_paths(FeedConfig& cfg);
// Checks a feed without building it, cheaply (parse_config and reloads run it on every feed): every key
// of its sections, by the stages' own option checks, and the files its stages will load, by their key:
// features.model (kind cnn) must be an ONNX file, the learned similarity's model a CTW1 file
// (tracker.learned.model, or the file model_dir names), the Darknet .cfg and .weights readable
// ("features.model: cannot open 'x.onnx' (no such file)"). It loads none of them: a stage loads its
// file once, when build_pipeline builds the feed, and reports what only loading finds.
void validate_feed(const FeedConfig& cfg);
// validate_feed on every feed, plus the daemon-wide sections.
void validate_config(const Config& cfg);

}  // namespace cuetrack
