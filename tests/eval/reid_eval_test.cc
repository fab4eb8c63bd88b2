// `cuetrack reid-eval` logic: identity/camera parsing, CMC and mAP on
// hand-computed cases, the same-camera and same-file exclusions, the
// command on synthetic crop folders (colour histograms), errors, and a
// user ONNX model on CUHK03 crops (skipped when the shared data is absent).
#include "eval/reid_eval.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"

namespace cuetrack {
namespace {
namespace fs = std::filesystem;

TEST(ReidEval, IdentityAndCameraFromNames) {
  EXPECT_EQ(reid_identity("0001_c1s1_001051_00.jpg", ""), "0001");
  EXPECT_EQ(reid_camera("0001_c1s1_001051_00.jpg", ""), "1");
  EXPECT_EQ(reid_camera("0042_cam3_7.png", ""), "3");
  EXPECT_EQ(reid_camera("0042_07.jpg", ""), "");
  EXPECT_EQ(reid_camera("0042_07.jpg", "_(\\d)\\d\\."), "0");
  EXPECT_EQ(reid_identity("person_0007.png", "person_(\\d+)"), "0007");
  EXPECT_EQ(reid_identity("abc123.png", "\\d+"), "123");
  EXPECT_THROW(reid_identity("noprefix.jpg", ""), InputError);
  EXPECT_THROW(reid_identity("x.jpg", "("), InputError);
  EXPECT_THROW(reid_identity("x.jpg", "\\d"), InputError);
}

TEST(ReidEval, CmcAndMapOnAHandComputedCase) {
  // 2-d features; gallery: a0 (0.9), b (0.8), a1 (0.1), c (-1) as similarities to query a.
  auto v = [](double s) { return std::vector<float>{float(s), float(std::sqrt(1 - s * s))}; };
  const std::vector<std::vector<float>> probe = {{1, 0}};
  std::vector<std::vector<float>> gal = {v(0.8), v(0.1), v(0.9), v(-1.0)};
  const std::vector<std::string> gid = {"b", "a", "a", "c"}, none(4, "");
  ReidMetrics m = reid_metrics(probe, {"a"}, {""}, gal, gid, none);
  EXPECT_EQ(m.queries, 1);
  EXPECT_DOUBLE_EQ(m.rank[0], 100);  // a0 first
  EXPECT_NEAR(m.map, 100 * (1.0 / 1 + 2.0 / 3) / 2, 1e-9);  // hits at ranks 1 and 3
  // Same camera: a0 (cam 1, as the query) is excluded; first true match at rank 2.
  m = reid_metrics(probe, {"a"}, {"1"}, gal, gid, {"2", "2", "1", "2"});
  EXPECT_DOUBLE_EQ(m.rank[0], 0);
  EXPECT_DOUBLE_EQ(m.rank[1], 100);
  EXPECT_NEAR(m.map, 50, 1e-9);
  // The query's own file excluded.
  m = reid_metrics(probe, {"a"}, {""}, gal, gid, none, {2});
  EXPECT_NEAR(m.map, 50, 1e-9);
  // No true match: skipped.
  m = reid_metrics(probe, {"z"}, {""}, gal, gid, none);
  EXPECT_EQ(m.queries, 0);
  EXPECT_EQ(m.skipped, 1);
}

fs::path make_folder(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("cuetrack-reid-" + std::to_string(::getpid())) / name;
  fs::create_directories(d);
  return d;
}

// Person i: a shirt colour and a trouser colour, with noise.
void write_person(const fs::path& dir, int id, int view, int cam) {
  cv::Mat img(64, 32, CV_8UC3);
  const cv::Scalar top((id * 70) % 256, (id * 150 + 40) % 256, (id * 30 + 200) % 256);
  const cv::Scalar bottom((id * 110 + 90) % 256, (id * 20 + 10) % 256, (id * 60) % 256);
  img(cv::Rect(0, 0, 32, 32)).setTo(top);
  img(cv::Rect(0, 32, 32, 32)).setTo(bottom);
  cv::Mat noise(img.size(), CV_8UC3);
  cv::randu(noise, 0, 12);
  img += noise;
  char name[64];
  std::snprintf(name, sizeof name, "%04d_c%ds1_%02d.png", id, cam, view);
  cv::imwrite((dir / name).string(), img);
}

TEST(ReidEval, CommandOnSyntheticFolders) {
  const fs::path probe = make_folder("probe"), gallery = make_folder("gallery");
  for (int id = 0; id < 8; ++id) {
    write_person(probe, id, 0, 1);
    write_person(gallery, id, 1, 2);
    write_person(gallery, id, 2, 1);  // same camera as the probe: excluded
  }
  ReidEvalOptions o;
  o.probe = probe.string();
  o.gallery = gallery.string();
  o.features.kind = "histogram";
  std::ostringstream out, err;
  ASSERT_EQ(run_reid_eval(o, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("8 images, 8 identities"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("16 images, 8 identities"), std::string::npos);
  EXPECT_NE(out.str().find("queries  8 (0 without"), std::string::npos);
  EXPECT_NE(out.str().find("rank-1 100.0"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("mAP 100.0"), std::string::npos);
  // One folder as both probe and gallery: each query's own file is excluded.
  o.gallery = o.probe;
  std::ostringstream out2, err2;
  EXPECT_EQ(run_reid_eval(o, out2, err2), 1);  // no identity has a second image
  EXPECT_NE(err2.str().find("no query has a true match"), std::string::npos);
}

TEST(ReidEval, BadInputNamesTheFolderOrKey) {
  ReidEvalOptions o;
  o.probe = "/nonexistent/probe";
  o.gallery = "/nonexistent/gallery";
  o.features.kind = "histogram";
  std::ostringstream out, err;
  EXPECT_EQ(run_reid_eval(o, out, err), 1);
  EXPECT_NE(err.str().find("/nonexistent/probe: not a folder (--probe)"), std::string::npos) << err.str();
  const fs::path empty = make_folder("empty");
  o.probe = o.gallery = empty.string();
  std::ostringstream e2;
  EXPECT_EQ(run_reid_eval(o, out, e2), 1);
  EXPECT_NE(e2.str().find("no images"), std::string::npos);
  const fs::path probe = make_folder("p2");
  write_person(probe, 1, 0, 1);
  o.probe = o.gallery = probe.string();
  o.features.kind = "cnn";
  o.model = "/nonexistent/m.onnx";
  std::ostringstream e3;
  EXPECT_EQ(run_reid_eval(o, out, e3), 1);
  EXPECT_NE(e3.str().find("/nonexistent/m.onnx: cannot open"), std::string::npos) << e3.str();
}

TEST(ReidEval, UserOnnxModelOnCuhk03) {
  const std::string osnet = std::string(CUETRACK_SHARED_DIR) + "/models/osnet_x0_25_msmt17.onnx";
  const fs::path val = fs::path(CUETRACK_SHARED_DIR) / "data/reid/CUHK03/labeled/val";
  if (!fs::exists(osnet) || !fs::exists(val)) GTEST_SKIP() << "OSNet or CUHK03 absent";
  // 15 people: view 00 (camera 1) as probe, view 05 (camera 2) as gallery, through symlinks.
  const fs::path probe = make_folder("cuhk_p"), gallery = make_folder("cuhk_g");
  for (int id = 0; id < 15; ++id) {
    char a[32], b[32];
    std::snprintf(a, sizeof a, "%04d_00.jpg", id);
    std::snprintf(b, sizeof b, "%04d_05.jpg", id);
    fs::remove(probe / a);
    fs::remove(gallery / b);
    fs::create_symlink(val / a, probe / a);
    fs::create_symlink(val / b, gallery / b);
  }
  ReidEvalOptions o;
  o.probe = probe.string();
  o.gallery = gallery.string();
  o.model = osnet;
  o.features.input_width = 128;
  o.features.input_height = 256;
  o.features.batch = 1;
  o.features.scale = 1.0 / 255;
  o.features.mean = {0.485, 0.456, 0.406};
  o.features.stddev = {0.229, 0.224, 0.225};
  std::ostringstream out, err;
  ASSERT_EQ(run_reid_eval(o, out, err), 0) << err.str();
  EXPECT_NE(out.str().find("(512-d)"), std::string::npos) << out.str();
  const auto p = out.str().find("rank-1 ");
  ASSERT_NE(p, std::string::npos);
  EXPECT_GE(std::stod(out.str().substr(p + 7)), 40.0) << out.str();  // chance: 6.7
}

}  // namespace
}  // namespace cuetrack
