#include "config/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"

using namespace cuetrack;

namespace {
std::string error_of(const std::string& yaml) {
  try {
    parse_config(yaml, "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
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
  EXPECT_EQ(c.tracker.learned_cues, d.tracker.learned_cues);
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
      "tracker: {max_age: 12, second_stage: false}\n",
      "t");
  EXPECT_EQ(c.source.max_frames, 10);
  EXPECT_EQ(c.detector.kind, "file");
  EXPECT_DOUBLE_EQ(c.detector.min_score, 0.5);
  EXPECT_DOUBLE_EQ(c.detector.builtin.scale, 0.25);
  EXPECT_EQ(c.tracker.max_age, 12);
  EXPECT_FALSE(c.tracker.second_stage);
}

TEST(Config, UnknownKeyIsNamedWithItsPath) {
  EXPECT_EQ(error_of("tracker:\n  max_agee: 3\n"), "test.yaml: tracker.max_agee: unknown key");
  EXPECT_EQ(error_of("trackr: {}\n"), "test.yaml: trackr: unknown key");
}

TEST(Config, WrongTypeNamesKey) {
  EXPECT_EQ(error_of("tracker: {max_age: lots}\n"), "test.yaml: tracker.max_age: must be a number, got 'lots'");
  EXPECT_EQ(error_of("tracker: {max_age: 2.5}\n"), "test.yaml: tracker.max_age: must be an integer, got '2.5'");
  EXPECT_EQ(error_of("source: {loop: maybe}\n"), "test.yaml: source.loop: must be true or false, got 'maybe'");
  EXPECT_EQ(error_of("tracker: [1, 2]\n"), "test.yaml: tracker: must be a mapping of keys to values");
}

TEST(Config, OutOfRangeValueNamesKey) {
  const std::string e = error_of("tracker: {max_age: 0}\n");
  EXPECT_NE(e.find("tracker.max_age"), std::string::npos) << e;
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

TEST(Config, FeedsOverrideTopLevelSections) {
  Config c = parse_config(
      "tracker: {max_age: 7}\n"
      "feeds:\n"
      "  - source: {name: a, uri: /a.avi}\n"
      "  - source: {name: b, uri: /b.avi}\n"
      "    tracker: {min_hits: 1}\n",
      "t");
  ASSERT_EQ(c.all_feeds().size(), 2u);
  EXPECT_EQ(c.feeds[0].tracker.max_age, 7);
  EXPECT_EQ(c.feeds[1].tracker.max_age, 7);
  EXPECT_EQ(c.feeds[1].tracker.min_hits, 1);
  EXPECT_EQ(c.feeds[0].tracker.min_hits, TrackerConfig{}.min_hits);
  EXPECT_EQ(parse_config("source: {uri: /x}\n", "t").all_feeds().size(), 1u);
}

TEST(Config, FeedErrorsNameTheEntry) {
  EXPECT_EQ(error_of("feeds:\n  - source: {name: a}\n"), "test.yaml: feeds[0].source.uri: required for every feed");
  EXPECT_EQ(error_of("feeds:\n  - source: {name: a, uri: /a}\n  - source: {name: a, uri: /b}\n"),
            "test.yaml: feeds[1].source.name: duplicate feed name 'a'");
  EXPECT_EQ(error_of("feeds:\n  - source: {name: a, uri: /a}\n    trackr: {}\n"), "test.yaml: feeds[0].trackr: unknown key");
  EXPECT_EQ(error_of("feeds: 3\n"), "test.yaml: feeds: must be a list of feeds");
  EXPECT_NE(error_of("feeds:\n  - source: {name: a, uri: /a}\n    tracker: {max_age: 0}\n").find("feeds[0].tracker.max_age"),
            std::string::npos);
}

// Found with tests/fuzz/config_fuzz (corpus/config_fuzz/key_*.yaml): a list or
// mapping used as a key is valid YAML, and the unknown-key check's
// as<std::string>() let a yaml-cpp "bad conversion" escape instead of an
// InputError naming where it is.
TEST(Config, NonScalarKeysAreInputErrors) {
  EXPECT_EQ(error_of("[a]: 1\n"), "test.yaml: line 1: a key must be a plain name, not a list or mapping");
  EXPECT_EQ(error_of("tracker:\n  {x: 1}: 2\n"),
            "test.yaml: tracker: line 2: a key must be a plain name, not a list or mapping");
  EXPECT_EQ(error_of("? [a, b]\n: c\n"), "test.yaml: line 1: a key must be a plain name, not a list or mapping");
  EXPECT_EQ(error_of("feeds:\n  - {source: {name: a, uri: x}, [b]: 1}\n"),
            "test.yaml: feeds[0]: line 2: a key must be a plain name, not a list or mapping");
}

TEST(Config, NonMappingFileNamesNoEmptyKey) {
  EXPECT_EQ(error_of("just text\n"), "test.yaml: must be a mapping of keys to values");
  EXPECT_EQ(error_of("- 1\n- 2\n"), "test.yaml: must be a mapping of keys to values");
}
