// similarity: learned end to end on a validation sequence with the committed
// model and CNN (models/target_AMI.ctw, models/appearance_cnn_b1.onnx): a
// quality floor a little under the measured MOTA 47.4 / IDF1 56.4
// (docs/learned-model.md). Skips without the models or the data.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "pipeline/features/cnn_appearance.h"
#include "tests/pipeline/association/mot_replay.h"

namespace cuetrack {
namespace {

TEST(LearnedTracking, TudCampusWithTheCommittedModel) {
  const char* e = std::getenv("CUETRACK_MODELS_DIR");
  const std::string models = e ? e : std::string(CUETRACK_SOURCE_DIR) + "/models";
  const std::string seq = std::string(CUETRACK_SHARED_DIR) + "/data/mot/TUD-Campus";
  if (!std::filesystem::exists(models + "/target_AMI.ctw") || !std::filesystem::exists(models + "/appearance_cnn_b1.onnx"))
    GTEST_SKIP() << "no trained model in " << models;
  if (!std::filesystem::exists(seq + "/img1")) GTEST_SKIP() << seq << " absent";
  FeaturesConfig fc;
  fc.kind = "cnn";
  fc.model = models + "/appearance_cnn_b1.onnx";
  CnnAppearanceExtractor cnn(fc);
  TrackerConfig cfg;
  cfg.similarity = "learned";
  cfg.learned.model_dir = models;
  cfg.learned.model_no_appearance = "none";  // every frame has pixels
  cfg.learned.fps = 25;                      // TUD-Campus seqinfo
  cfg.learned.min_prob = 0.6;  // the floor below was measured at 0.6 (the default, 0.8, is the MDP's: 43.5 MOTA here)
  const auto r = motcheck::replay(seq, cfg, -1e300, [&](FramePacket& p) {
    char name[32];
    std::snprintf(name, sizeof name, "/img1/%06d.jpg", p.frame);
    p.image = cv::imread(seq + name);
    ASSERT_FALSE(p.image.empty()) << name;
    cnn.extract(p.image, p.detections);
  });
  const auto s = motcheck::score_mot(seq + "/gt/gt.txt", r.rows);
  EXPECT_GE(s.mota, 0.44) << "MOTA";
  EXPECT_GE(s.idf1, 0.52) << "IDF1";
  EXPECT_LE(s.idsw, 22);
}

}  // namespace
}  // namespace cuetrack
