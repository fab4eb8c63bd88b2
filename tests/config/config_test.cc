#include "config/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include <unistd.h>

#include "core/error.h"
#include "tests/support/input_error.h"

using namespace cuetrack;

namespace {
// The message parse_config gives, "" when the text loads.
std::string error_of(const std::string& yaml) {
  const std::string m = cuetrack::testing::message_of([&] { parse_config(yaml, "test.yaml"); });
  return m == cuetrack::testing::kNoInputError ? "" : m;
}

// Checks that each YAML text is refused with exactly the message beside it ("": it loads).
struct ErrorCase {
  std::string yaml;
  std::string message;
};
void expect_errors(const std::vector<ErrorCase>& cases) {
  for (const ErrorCase& c : cases) EXPECT_EQ(error_of(c.yaml), c.message) << "for:\n" << c.yaml;
}
}  // namespace

TEST(Config, EmptyFileGivesDefaults) {
  Config c = parse_config("", "test.yaml");
  EXPECT_EQ(c.detector.kind, "builtin");
  EXPECT_EQ(c.tracker.similarity, "handcrafted");
  EXPECT_EQ(c.server.host, "127.0.0.1");
  EXPECT_EQ(c.pipeline.max_in_flight, 4);
}

TEST(Config, ShippedDefaultConfigLoads) {
  Config c = load_config(std::string(CUETRACK_SOURCE_DIR) + "/config/cuetrackd.yaml");
  EXPECT_EQ(c.source.name, "vtest");
  EXPECT_EQ(c.server.port, 7878);
  // The shipped file runs the same model as cuetrack track without --config.
  const Config d = default_product_config();
  EXPECT_EQ(c.features.kind, d.features.kind);
  EXPECT_EQ(c.tracker.lifecycle, d.tracker.lifecycle);
  EXPECT_EQ(c.tracker.similarity, d.tracker.similarity);
  EXPECT_EQ(c.tracker.learned.cues, d.tracker.learned.cues);
  EXPECT_TRUE(c.tracker.mdp == d.tracker.mdp) << "the MDP thresholds of the shipped file and the built-in defaults differ";
}

TEST(Config, WithoutAFileTheProductRunsTheBestMeasuredModel) {
  // docs/accuracy.md: MDP + hand-crafted measured above the full model with the committed models.
  const Config c = default_product_config();
  EXPECT_EQ(c.features.kind, "histogram");
  EXPECT_EQ(c.tracker.lifecycle, "mdp");
  EXPECT_EQ(c.tracker.similarity, "handcrafted");
  // The full model is two keys away, and its model files resolve.
  const Config full = parse_config("features: {kind: cnn}\ntracker: {lifecycle: mdp, similarity: learned}\n", "t");
  EXPECT_TRUE(std::filesystem::exists(full.features.model)) << full.features.model;
  EXPECT_TRUE(std::filesystem::exists(learned_model_path(full.tracker))) << learned_model_path(full.tracker);
}

// Validation checks the files the stages will load without loading them (parse_config and every reload
// run it): each must be there, readable, and start as its kind does; the error names the file's key and line.
TEST(Config, ModelFilesAreCheckedNotLoaded) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("cuetrack-config-models-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return (dir / name).string();
  };
  const std::string missing = (dir / "none.onnx").string();
  EXPECT_EQ(error_of("features:\n  kind: cnn\n  model: " + missing + "\n"),
            "test.yaml:3: features.model: cannot open '" + missing + "' (no such file)");
  const std::string text = write("text.onnx", "this is not an onnx file");
  EXPECT_EQ(error_of("features: {kind: cnn, model: " + text + "}\n"),
            "test.yaml:1: features.model: '" + text + "' is not an ONNX model (it does not start as a protobuf message)");
  EXPECT_EQ(error_of("features: {kind: cnn, model: " + write("empty.onnx", "") + "}\n"),
            "test.yaml:1: features.model: '" + (dir / "empty.onnx").string() + "' is empty");
  EXPECT_EQ(error_of("features: {kind: cnn, model: " + dir.string() + "}\n"),
            "test.yaml:1: features.model: '" + dir.string() + "' is not a regular file");
  // Only the kind that loads the file asks for it.
  EXPECT_EQ(error_of("features: {kind: histogram, model: " + missing + "}\n"), "");
  // A file that starts like a model is accepted without loading it: the stage that loads it, once, when the
  // feed is built, reports what is wrong inside, naming the file.
  const std::string junk = write("junk.onnx", std::string("\x08\x07junk", 6));
  const Config c = parse_config("features: {kind: cnn, model: " + junk + "}\n", "test.yaml");
  EXPECT_NE(cuetrack::testing::message_of([&] { make_appearance_extractor(c.features); })
                .find(junk + ": not a model cv::dnn can read (features.model)"),
            std::string::npos);
  // The learned similarity's CTW1 file: its own key, or model_dir's file named after the cues.
  EXPECT_EQ(error_of("tracker:\n  similarity: learned\n  learned: {model: " + text + "}\n"),
            "test.yaml:3: tracker.learned.model: '" + text + "' is not a CTW1 weight file (bad magic)");
  EXPECT_EQ(error_of("tracker: {similarity: learned, learned: {model_dir: " + dir.string() + "}}\n"),
            "test.yaml:1: tracker.learned.model_dir: cannot open '" + (dir / "target_AMI.ctw").string() +
                "' (no such file)");
  EXPECT_EQ(error_of("tracker: {similarity: learned}\n"), "");  // the committed model
  // Darknet's two files, and a feed's file at its own line.
  EXPECT_EQ(error_of("detector: {kind: darknet, darknet: {cfg: " + missing + ", weights: " + text + "}}\n"),
            "test.yaml:1: detector.darknet.cfg: cannot open '" + missing + "' (no such file)");
  EXPECT_EQ(error_of("feeds:\n  - source: {name: a, uri: /a}\n    features:\n      kind: cnn\n      model: " + missing +
                     "\n"),
            "test.yaml:5: feeds[0].features.model: cannot open '" + missing + "' (no such file)");
  fs::remove_all(dir);
}

TEST(Config, DetectorFamilyNamesTheActivePolicy) {
  Config c = parse_config("", "t");
  EXPECT_EQ(c.detector.family, "auto");
  // The policies' folder is resolved like the model paths.
  EXPECT_TRUE(std::filesystem::exists(c.detector.policy_dir + "/generic.json")) << c.detector.policy_dir;
  EXPECT_EQ(parse_config("detector: {family: dpm}\n", "t").detector.family, "dpm");
  const std::string file = parse_config("detector: {family: models/active/acf.json}\n", "t").detector.family;
  EXPECT_TRUE(std::filesystem::exists(file)) << file;
  EXPECT_NE(error_of("detector: {family: ''}\n").find("detector.family"), std::string::npos);
}

TEST(Config, ReadsNestedValues) {
  Config c = parse_config(
      "source: {uri: /x.avi, max_frames: 10}\n"
      "detector: {kind: file, det_file: /d.txt, min_score: 0.5, builtin: {scale: 0.25}}\n"
      "tracker: {baseline: {max_age: 12, second_stage: false}}\n",
      "t");
  EXPECT_EQ(c.source.max_frames, 10);
  EXPECT_EQ(c.detector.kind, "file");
  EXPECT_DOUBLE_EQ(c.detector.min_score, 0.5);
  EXPECT_DOUBLE_EQ(c.detector.builtin.scale, 0.25);
  EXPECT_EQ(c.tracker.baseline.max_age, 12);
  EXPECT_FALSE(c.tracker.baseline.second_stage);
}

TEST(Config, UnknownKeyIsNamedWithItsPath) {
  expect_errors({
      {"tracker:\n  baseline:\n    max_agee: 3\n", "test.yaml:3: tracker.baseline.max_agee: unknown key"},
      {"trackr: {}\n", "test.yaml:1: trackr: unknown key"},
  });
}

TEST(Config, WrongTypeNamesKey) {
  expect_errors({
      {"tracker: {baseline: {max_age: lots}}\n", "test.yaml:1: tracker.baseline.max_age: must be a number, got 'lots'"},
      {"tracker: {baseline: {max_age: 2.5}}\n", "test.yaml:1: tracker.baseline.max_age: must be an integer, got '2.5'"},
      {"source: {loop: maybe}\n", "test.yaml:1: source.loop: must be true or false, got 'maybe'"},
      {"tracker: [1, 2]\n", "test.yaml:1: tracker: must be a mapping of keys to values"},
  });
}

TEST(Config, OutOfRangeValueNamesKey) {
  const std::string e = error_of("tracker: {baseline: {max_age: 0}}\n");
  EXPECT_NE(e.find("tracker.baseline.max_age"), std::string::npos) << e;
  EXPECT_NE(error_of("pipeline: {threads: 0}\n").find("pipeline.threads"), std::string::npos);
  EXPECT_NE(error_of("server: {slow_client_policy: wait}\n").find("server.slow_client_policy"), std::string::npos);
  EXPECT_NE(error_of("detector: {kind: file}\n").find("detector.det_file"), std::string::npos);
  EXPECT_NE(error_of("detector: {kind: magic}\n").find("detector.kind"), std::string::npos);
  EXPECT_NE(error_of("log: {level: loud}\n").find("log.level"), std::string::npos);
}

TEST(Config, SyntaxErrorNamesLine) {
  const std::string e = error_of("source:\n  uri: [unclosed\n");
  EXPECT_EQ(e.rfind("test.yaml:", 0), 0u) << e;
  EXPECT_NE(e.find("YAML syntax error"), std::string::npos) << e;
}

TEST(Config, MissingFile) { EXPECT_THROW(load_config("/nonexistent/cuetrackd.yaml"), InputError); }

TEST(Config, EveryKeyIsDocumented) {
  std::ifstream in(std::string(CUETRACK_SOURCE_DIR) + "/docs/config.md");
  ASSERT_TRUE(in) << "docs/config.md missing";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const auto keys = config_keys();
  EXPECT_GT(keys.size(), 40u);
  for (const auto& k : keys) EXPECT_NE(doc.find("`" + k + "`"), std::string::npos) << k << " is not documented in docs/config.md";
}

// The key tables of docs/config.md are the schema: each key's row is the one `cuetrack config-keys` prints
// (default, doc line and allowed values from the one declaration), and every old spelling still read is in its
// table.
TEST(Config, DocumentedRowsAreTheSchemas) {
  std::ifstream in(std::string(CUETRACK_SOURCE_DIR) + "/docs/config.md");
  std::map<std::string, std::string> documented;  // key -> its row; old key -> new key
  std::map<std::string, std::string> second_column;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("| `", 0) != 0) continue;
    const auto k_end = line.find('`', 3);
    const auto d_begin = line.find("| `", k_end);
    if (k_end == std::string::npos || d_begin == std::string::npos) continue;
    const auto d_end = line.find('`', d_begin + 3);
    documented[line.substr(3, k_end - 3)] = line;
    second_column[line.substr(3, k_end - 3)] = line.substr(d_begin + 3, d_end - d_begin - 3);
  }
  const auto schema = config_schema();
  EXPECT_GE(schema.size(), 150u);
  for (const auto& k : schema) {
    const auto it = documented.find(k.key);
    if (it == documented.end()) {
      ADD_FAILURE() << k.key << " has no row in docs/config.md; `cuetrack config-keys` prints it:\n" << config_key_row(k);
      continue;
    }
    EXPECT_EQ(it->second, config_key_row(k)) << k.key << ": docs/config.md's row is not the schema's "
                                             << "(`cuetrack config-keys` prints the rows)";
  }
  const auto renamed = config_renamed_keys();
  EXPECT_GT(renamed.size(), 40u);
  for (const auto& [old_key, new_key] : renamed) {
    const auto it = second_column.find(old_key);
    EXPECT_TRUE(it != second_column.end() && it->second == new_key) << old_key << " -> " << new_key << " not in docs/config.md";
  }
}

TEST(Config, FeedsOverrideTopLevelSections) {
  Config c = parse_config(
      "tracker: {baseline: {max_age: 7}}\n"
      "feeds:\n"
      "  - source: {name: a, uri: /a.avi}\n"
      "  - source: {name: b, uri: /b.avi}\n"
      "    tracker: {baseline: {min_hits: 1}}\n",
      "t");
  ASSERT_EQ(c.all_feeds().size(), 2u);
  EXPECT_EQ(c.feeds[0].tracker.baseline.max_age, 7);
  EXPECT_EQ(c.feeds[1].tracker.baseline.max_age, 7);
  EXPECT_EQ(c.feeds[1].tracker.baseline.min_hits, 1);
  EXPECT_EQ(c.feeds[0].tracker.baseline.min_hits, TrackerConfig{}.baseline.min_hits);
  EXPECT_EQ(parse_config("source: {uri: /x}\n", "t").all_feeds().size(), 1u);
}

TEST(Config, FeedErrorsNameTheEntry) {
  expect_errors({
      {"feeds:\n  - source: {name: a}\n", "test.yaml: feeds[0].source.uri: required for every feed"},
      {"feeds:\n  - source: {name: a, uri: /a}\n  - source: {name: a, uri: /b}\n", "test.yaml:3: feeds[1].source.name: duplicate feed name 'a'"},
      {"feeds:\n  - source: {name: a, uri: /a}\n    trackr: {}\n", "test.yaml:3: feeds[0].trackr: unknown key"},
      {"feeds: 3\n", "test.yaml: feeds: must be a list of feeds"},
  });
  EXPECT_NE(error_of("feeds:\n  - source: {name: a, uri: /a}\n    tracker: {baseline: {max_age: 0}}\n").find("feeds[0].tracker.baseline.max_age"),
            std::string::npos);
}

// Found with tests/fuzz/config_fuzz (corpus/config_fuzz/key_*.yaml): a list or
// mapping used as a key is valid YAML, and the unknown-key check's
// as<std::string>() let a yaml-cpp "bad conversion" escape instead of an
// InputError naming where it is.
TEST(Config, NonScalarKeysAreInputErrors) {
  expect_errors({
      {"[a]: 1\n", "test.yaml:1: a key must be a plain name, not a list or mapping"},
      {"tracker:\n  {x: 1}: 2\n", "test.yaml:2: tracker: a key must be a plain name, not a list or mapping"},
      {"? [a, b]\n: c\n", "test.yaml:1: a key must be a plain name, not a list or mapping"},
      {"feeds:\n  - {source: {name: a, uri: x}, [b]: 1}\n", "test.yaml:2: feeds[0]: a key must be a plain name, not a list or mapping"},
  });
}

TEST(Config, NonMappingFileNamesNoEmptyKey) {
  expect_errors({
      {"just text\n", "test.yaml: must be a mapping of keys to values"},
      {"- 1\n- 2\n", "test.yaml: must be a mapping of keys to values"},
  });
}

TEST(Config, TrackerOptionsAreNestedByImplementation) {
  const Config c = parse_config(
      "tracker:\n"
      "  lifecycle: mdp\n"
      "  similarity: learned\n"
      "  kalman: {std_position: 0.1}\n"
      "  mdp: {max_lost: 20, flow: {grid: 12}}\n"
      "  handcrafted: {gate_max_height_ratio: 2}\n"
      "  learned: {fps: 10, min_prob: 0.5}\n",
      "t");
  EXPECT_DOUBLE_EQ(c.tracker.kalman.std_weight_position, 0.1);
  EXPECT_EQ(c.tracker.mdp.max_lost, 20);
  EXPECT_EQ(c.tracker.mdp.flow.grid, 12);
  EXPECT_DOUBLE_EQ(c.tracker.handcrafted.gate_max_height_ratio, 2);
  EXPECT_DOUBLE_EQ(c.tracker.learned.fps, 10);
  EXPECT_DOUBLE_EQ(c.tracker.learned.min_prob, 0.5);
  EXPECT_TRUE(c.warnings.empty());
  // An implementation's section is validated when it runs: the baseline's keys do not stop an MDP.
  expect_errors({
      {"tracker: {lifecycle: mdp, mdp: {flow: {grid: 1}}}\n", "test.yaml:1: tracker.mdp.flow.grid: must be in [2, 50], got 1"},
      {"tracker: {lifecycle: mdp, baseline: {max_age: 0}}\n", ""},
      {"tracker: {lifecycle: sort}\n", "test.yaml:1: tracker.lifecycle: unknown 'sort' (known: baseline, mdp)"},
      {"tracker: {similarity: lstm}\n", "test.yaml:1: tracker.similarity: unknown 'lstm' (known: handcrafted, learned)"},
  });
}

TEST(Config, OldFlatTrackerKeysAreReadWithAWarning) {
  const Config c = parse_config(
      "tracker:\n"
      "  lifecycle: mdp\n"
      "  mdp_max_lost: 20\n"
      "  mdp_flow_grid: 12\n"
      "  learned_fps: 10\n"
      "  kalman_std_velocity: 0.01\n"
      "  min_hits: 2\n"
      "  gate_min_iou: 0.2\n"
      "  mdp: {search_widths: 2}\n",
      "old.yaml");
  EXPECT_EQ(c.tracker.mdp.max_lost, 20);
  EXPECT_EQ(c.tracker.mdp.flow.grid, 12);
  EXPECT_DOUBLE_EQ(c.tracker.mdp.search_widths, 2);
  EXPECT_DOUBLE_EQ(c.tracker.learned.fps, 10);
  EXPECT_DOUBLE_EQ(c.tracker.kalman.std_weight_velocity, 0.01);
  EXPECT_EQ(c.tracker.baseline.min_hits, 2);
  EXPECT_DOUBLE_EQ(c.tracker.handcrafted.gate_min_iou, 0.2);
  ASSERT_EQ(c.warnings.size(), 6u);
  EXPECT_EQ(c.warnings[0], "old.yaml:6: tracker.kalman_std_velocity is deprecated and read as tracker.kalman.std_velocity; rename it");
  EXPECT_EQ(c.warnings[2], "old.yaml:3: tracker.mdp_max_lost is deprecated and read as tracker.mdp.max_lost; rename it");
  EXPECT_EQ(c.warnings[3], "old.yaml:4: tracker.mdp_flow_grid is deprecated and read as tracker.mdp.flow.grid; rename it");
  // The same in a feed, and errors name the new key.
  const Config f = parse_config("feeds:\n  - source: {name: a, uri: /a}\n    tracker: {learned_min_prob: 0.4}\n", "t");
  EXPECT_DOUBLE_EQ(f.feeds[0].tracker.learned.min_prob, 0.4);
  EXPECT_EQ(f.warnings.size(), 1u);
  expect_errors({
      {"tracker: {max_age: 0}\n", "test.yaml:1: tracker.baseline.max_age: must be >= 1, got 0"},
      // Both spellings at once: which one was meant is unclear.
      {"tracker: {max_age: 5, baseline: {max_age: 6}}\n", "test.yaml: tracker.max_age: is the old name of tracker.baseline.max_age, which is given too: keep one"},
      {"tracker: {learned_fps: 5, learned: 3}\n", "test.yaml: tracker.learned_fps: is the old name of tracker.learned.fps, but learned is not a mapping"},
      // A key that never was flat stays unknown.
      {"tracker: {flow_grid: 5}\n", "test.yaml:1: tracker.flow_grid: unknown key"},
  });
}

// features.hue_bins and the other histogram keys were flat: read for one release, as features.histogram.*.
TEST(Config, OldFlatHistogramKeysAreReadWithAWarning) {
  const Config c = parse_config("features:\n  kind: histogram\n  hue_bins: 16\n  grain: 2\n", "old.yaml");
  EXPECT_EQ(c.features.histogram.hue_bins, 16);
  EXPECT_EQ(c.features.histogram.grain, 2);
  EXPECT_EQ(c.features.histogram.sat_bins, 4);
  ASSERT_EQ(c.warnings.size(), 2u);
  EXPECT_EQ(c.warnings[0], "old.yaml:3: features.hue_bins is deprecated and read as features.histogram.hue_bins; rename it");
  EXPECT_EQ(c.warnings[1], "old.yaml:4: features.grain is deprecated and read as features.histogram.grain; rename it");
  EXPECT_TRUE(c.features == parse_config("features: {histogram: {hue_bins: 16, grain: 2}}\n", "new.yaml").features);
  expect_errors({
      // Errors name the new key at the old key's line; both spellings at once are refused.
      {"features:\n  val_bins: 0\n", "test.yaml:2: features.histogram.val_bins: must be in [1, 64], got 0"},
      {"features: {sat_bins: 2, histogram: {sat_bins: 3}}\n",
       "test.yaml: features.sat_bins: is the old name of features.histogram.sat_bins, which is given too: keep one"},
      // The section is checked when the histogram runs, as the tracker's are.
      {"features: {kind: none, histogram: {hue_bins: 0}}\n", ""},
  });
}

// detector.darknet_cfg and the other Darknet keys were flat: read for one release, as detector.darknet.*.
TEST(Config, OldFlatDarknetKeysAreReadWithAWarning) {
  const std::string file = (std::filesystem::temp_directory_path() / "cuetrack-config-darknet.cfg").string();
  std::ofstream(file) << "[net]\n";
  const Config c = parse_config("detector:\n  kind: darknet\n  darknet_cfg: " + file + "\n  darknet_weights: " + file +
                                    "\n  darknet_class: 2\n",
                                "old.yaml");
  EXPECT_EQ(c.detector.darknet.cfg, file);
  EXPECT_EQ(c.detector.darknet.weights, file);
  EXPECT_EQ(c.detector.darknet.person_class, 2);
  EXPECT_EQ(c.detector.darknet.input, 320);
  ASSERT_EQ(c.warnings.size(), 3u);
  EXPECT_EQ(c.warnings[0], "old.yaml:3: detector.darknet_cfg is deprecated and read as detector.darknet.cfg; rename it");
  EXPECT_EQ(c.warnings[2], "old.yaml:5: detector.darknet_class is deprecated and read as detector.darknet.class; rename it");
  EXPECT_TRUE(c.detector == parse_config("detector: {kind: darknet, darknet: {cfg: " + file + ", weights: " + file +
                                             ", class: 2}}\n",
                                         "new.yaml")
                                .detector);
  std::filesystem::remove(file);
  // Errors name the new key at the old key's line; both spellings at once are refused.
  EXPECT_EQ(error_of("detector:\n  kind: darknet\n  darknet_input: 100\n"),
            "test.yaml: detector.darknet.cfg: required when detector.kind is 'darknet'");
  EXPECT_EQ(error_of("detector:\n  kind: darknet\n  darknet_cfg: a\n  darknet_weights: b\n  darknet_input: 100\n"),
            "test.yaml:5: detector.darknet.input: must be a positive multiple of 32, got 100");
  EXPECT_EQ(error_of("detector: {darknet_nms: 0.5, darknet: {nms: 0.4}}\n"),
            "test.yaml: detector.darknet_nms: is the old name of detector.darknet.nms, which is given too: keep one");
  // The section is checked when the detector is Darknet, as the builtin's is.
  EXPECT_EQ(error_of("detector: {kind: builtin, darknet: {nms: 0}}\n"), "");
  EXPECT_EQ(error_of("detector: {kind: darknet, darknet: {cfg: a, weights: b, nms: 0}}\n"),
            "test.yaml:1: detector.darknet.nms: must be in (0, 1], got 0");
}

TEST(Config, EqualConfigsCompareEqual) {
  const std::string yaml = "tracker: {lifecycle: mdp, mdp: {max_lost: 20}}\n";
  EXPECT_TRUE(parse_config(yaml, "a").top_feed() == parse_config(yaml, "b").top_feed());
  EXPECT_FALSE(parse_config(yaml, "a").top_feed() == parse_config("tracker: {lifecycle: mdp}\n", "b").top_feed());
  EXPECT_FALSE(parse_config("tracker: {learned: {fps: 5}}\n", "a").top_feed() == parse_config("", "b").top_feed());
}

// Every section is read and checked from its schema: a bad value is named with its key path and the line it is on.
TEST(Config, ValidationErrorsNameKeyAndLine) {
  expect_errors({
      {"source:\n  uri: /x.avi\n  buffers: 1\n", "test.yaml:3: source.buffers: must be in [2, 32], got 1"},
      {"source: {reconnect_initial_ms: 900, reconnect_max_ms: 800}\n", "test.yaml:1: source.reconnect_max_ms: must be >= reconnect_initial_ms (900), got 800"},
      {"source: {kind: tape}\n", "test.yaml:1: source.kind: unknown 'tape' (known: auto, video, images, mot, v4l2, stream)"},
      {"detector:\n  builtin:\n    scale: 2\n", "test.yaml:3: detector.builtin.scale: must be in (0, 1], got 2"},
      {"detector: {kind: magic}\n", "test.yaml:1: detector.kind: unknown 'magic' (known: file, builtin, darknet)"},
      {"detector: {kind: file}\n", "test.yaml: detector.det_file: required when detector.kind is 'file'"},
      {"features: {histogram: {hue_bins: 0}}\n", "test.yaml:1: features.histogram.hue_bins: must be in [1, 64], got 0"},
      {"features: {engine: tpu}\n", "test.yaml:1: features.engine: unknown 'tpu' (known: auto, native, xnnpack, opencv)"},
      {"features: {std: [1, 0, 1]}\n", "test.yaml:1: features.std: values must be finite and non-zero"},
      {"server: {port: 70000}\n", "test.yaml:1: server.port: must be in [0, 65535], got 70000"},
      {"server: {client_queue: -1}\n", "test.yaml:1: server.client_queue: must be >= 0, got '-1'"},
      {"server:\n  host: 0.0.0.0\n", "test.yaml: server.token: required when server.host is not a loopback address (host is \"0.0.0.0\")"},
      {"http: {viewer_max_width: 8}\n", "test.yaml:1: http.viewer_max_width: must be 0 (no limit) or >= 16, got 8"},
      {"mqtt: {qos: 3}\n", "test.yaml:1: mqtt.qos: must be in [0, 2], got 3"},
      {"mqtt: {topic_prefix: a/#}\n", "test.yaml:1: mqtt.topic_prefix: \"a/#\" contains an MQTT wildcard ('+' or '#')"},
      {"state: {interval_s: 0}\n", "test.yaml:1: state.interval_s: must be in [0.05, 3600], got 0"},
      // A feed's value is found at its own line, or at the top-level key it inherited.
      {"feeds:\n  - source: {name: a, uri: /a}\n    detector: {min_score: .nan}\n", "test.yaml:3: feeds[0].detector.min_score: must be a finite number or -inf, got nan"},
      {"features:\n  histogram: {grain: 0}\nfeeds:\n  - source: {name: a, uri: /a}\n", "test.yaml:2: features.histogram.grain: must be >= 1, got 0"},
  });
}

// The names a kind key accepts are its registry's: each one validates (and make_*() builds from the same list).
TEST(Config, KindNamesComeFromTheRegistries) {
  for (const std::string& k : source_kinds()) EXPECT_EQ(error_of("source: {kind: " + k + "}\n"), "") << k;
  const std::string darknet = (std::filesystem::temp_directory_path() / "cuetrack-config-test.cfg").string();
  std::ofstream(darknet) << "[net]\n";  // validation checks the files are there, not what they hold
  for (const std::string& k : detector_kinds())
    EXPECT_EQ(error_of("detector: {kind: " + k + ", det_file: d.txt, darknet: {cfg: " + darknet + ", weights: " + darknet +
                       "}}\n"),
              "")
        << k;
  std::filesystem::remove(darknet);
  for (const std::string& k : appearance_kinds()) EXPECT_EQ(error_of("features: {kind: " + k + "}\n"), "") << k;
  for (const std::string& e : cnn_engines()) EXPECT_EQ(error_of("features: {engine: " + e + "}\n"), "") << e;
  for (const std::string& p : slow_client_policies()) EXPECT_EQ(error_of("server: {slow_client_policy: " + p + "}\n"), "") << p;
  EXPECT_EQ(source_kinds().front(), "auto");
  EXPECT_EQ(detector_kinds(), (std::vector<std::string>{"file", "builtin", "darknet"}));
}

// Reload change detection compares sections with operator== (derived): a change anywhere is seen.
TEST(Config, EverySectionComparesByValue) {
  const Config a = parse_config("", "a");
  for (const char* yaml : {"server: {port: 1}\n", "http: {viewer_fps: 6}\n", "mqtt: {qos: 1}\n", "log: {level: warn}\n",
                           "state: {interval_s: 3}\n"}) {
    const Config b = parse_config(yaml, "b");
    EXPECT_FALSE(a.server == b.server && a.http == b.http && a.mqtt == b.mqtt && a.log == b.log && a.state == b.state)
        << yaml;
  }
  for (const char* yaml : {"source: {fps: 5}\n", "detector: {builtin: {history: 5}}\n", "features: {grain: 2}\n",
                           "pipeline: {threads: 3}\n", "output: {progress: false}\n"})
    EXPECT_FALSE(a.top_feed() == parse_config(yaml, "b").top_feed()) << yaml;
}
