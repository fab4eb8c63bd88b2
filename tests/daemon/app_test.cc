// daemon/app: what cuetrack and cuetrackd share: the one pass that resolves a
// feed (source name, a MOTChallenge folder's det.txt, the learned cue's
// frame rate, which similarity and model run), building a pipeline that runs, and the run summary in words
// and as JSON.
#include "daemon/app.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "tests/support/input_error.h"
#include "tests/support/mot_sequence.h"

using namespace cuetrack;
namespace fs = std::filesystem;

namespace {

// A det-only MOTChallenge folder `name` of n frames.
fs::path make_sequence(const std::string& name, int n) {
  const fs::path dir = testing_util::scratch_dir("app_test", name);
  testing_util::write_mot_sequence(dir, n, 14, false);
  return dir;
}

TEST(ResolveFeed, AMotFolderNamesTheFeedAndBringsItsDetections) {
  const fs::path dir = make_sequence("seq-a", 3);
  FeedConfig c;
  c.source.uri = dir.string();
  const std::string what = resolve_feed(c);
  EXPECT_EQ(c.source.name, "seq-a");
  EXPECT_EQ(c.detector.kind, "file");
  EXPECT_EQ(c.detector.det_file, (dir / "det" / "det.txt").string());
  EXPECT_NE(what.find("detections from " + c.detector.det_file), std::string::npos) << what;
  // Again: nothing else changes; a given name is kept.
  FeedConfig again = c;
  resolve_feed(again);
  EXPECT_EQ(again.detector.det_file, c.detector.det_file);
  FeedConfig named;
  named.source.uri = dir.string();
  named.source.name = "entrance";
  resolve_feed(named);
  EXPECT_EQ(named.source.name, "entrance");
}

TEST(ResolveFeed, TheLearnedCueTakesTheSourceRateUnlessTheConfigGivesOne) {
  FeedConfig c;
  c.source.uri = make_sequence("seq-b", 2).string();
  c.tracker.learned.fps = 0;
  resolve_feed(c);  // the rate is not known yet
  EXPECT_EQ(c.tracker.learned.fps, 0);
  resolve_feed(c, 14);
  EXPECT_EQ(c.tracker.learned.fps, 14);
  resolve_feed(c, 30);  // given (or resolved once): kept
  EXPECT_EQ(c.tracker.learned.fps, 14);
}

// The feed's line says which similarity runs; under the learned one, which model file: the pixel-free one
// where the source has no pixels.
TEST(ResolveFeed, SaysWhichSimilarityRunsAndWithoutPixelsThePixelFreeModel) {
  const fs::path models = testing_util::scratch_dir("app_test", "models");
  std::ofstream(models / "target_AMI.ctw") << "x";
  FeedConfig c;
  c.tracker.similarity = "learned";
  c.tracker.learned.model_dir = models.string();
  c.source.uri = make_sequence("seq-no-pixels", 2).string();
  FeedConfig none = c;
  std::string what = resolve_feed(none);
  EXPECT_NE(what.find("; similarity learned, the source has no pixels: no pixel-free model"), std::string::npos)
      << what;
  std::ofstream(models / "target_MI.ctw") << "x";
  FeedConfig found = c;
  what = resolve_feed(found);
  EXPECT_NE(what.find("; similarity learned, the source has no pixels: pixel-free model " +
                      (models / "target_MI.ctw").string()),
            std::string::npos)
      << what;
  EXPECT_EQ(found.tracker.similarity, "learned");  // nothing changes: the learned similarity picks the model

  const fs::path images = testing_util::scratch_dir("app_test", "seq-images");
  testing_util::write_mot_sequence(images, 2, 14, true);
  FeedConfig with = c;
  with.source.uri = images.string();
  what = resolve_feed(with);
  EXPECT_NE(what.find("; similarity learned: " + (models / "target_AMI.ctw").string()), std::string::npos) << what;
  EXPECT_EQ(what.find("pixel-free"), std::string::npos) << what;

  FeedConfig hand = c;
  hand.tracker.similarity = "handcrafted";
  what = resolve_feed(hand);
  EXPECT_NE(what.find("; similarity handcrafted"), std::string::npos) << what;
  EXPECT_EQ(what.find("pixel-free"), std::string::npos) << what;
}

TEST(BuildPipeline, RunsAResolvedFeedAndRefusesABadOneNamingTheKey) {
  FeedConfig c;
  c.source.uri = make_sequence("seq-c", 12).string();
  auto p = build_pipeline(c, {});
  std::atomic<bool> stop{false};
  const RunSummary s = p->run(stop);
  EXPECT_EQ(s.frames, 12);
  EXPECT_EQ(s.last_frame, 12);
  c.tracker.baseline.max_age = 0;
  const std::string msg = cuetrack::testing::message_of([&] { build_pipeline(c, {}); });
  EXPECT_NE(msg.find("tracker.baseline.max_age"), std::string::npos) << msg;
}

TEST(Summary, InWordsAndAsJson) {
  RunSummary s;
  s.frames = 10;
  s.last_frame = 10;
  s.seconds = 2;
  s.hz = 5;
  s.dropped = 3;
  for (int k = 1; k <= 10; ++k) s.latency.total.add(double(k));
  std::ostringstream out;
  print_summary(out, s);
  EXPECT_NE(out.str().find("frames 10 in 2.00 s: 5.0 Hz (3 live frames dropped)"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("  total "), std::string::npos) << out.str();
  const auto j = nlohmann::json::parse(summary_json(s, "cam"));
  EXPECT_EQ(j["source"], "cam");
  EXPECT_EQ(j["frames"], 10);
  EXPECT_EQ(j["dropped"], 3);
  EXPECT_DOUBLE_EQ(j["hz"].get<double>(), 5.0);
  EXPECT_DOUBLE_EQ(j["latency_ms"]["total"]["max"].get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(j["latency_ms"]["total"]["mean"].get<double>(), 5.5);
  for (int i = 0; i < kStageCount; ++i) EXPECT_TRUE(j["latency_ms"].contains(stage_name(i))) << stage_name(i);
}

}  // namespace
