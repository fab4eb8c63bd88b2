// CNN appearance features (features.kind: cnn): preprocessing, batching with
// a padded last batch, L2 normalisation and errors on a tiny synthetic ONNX
// fixture (data/tiny_b4.onnx, made by make_cnn_fixture.py); a user's own
// re-ID model (OSNet, skipped when absent); parity of the project's CNN with
// PyTorch on the golden file (skipped until models/ lands). Each runs on both
// engines (features.engine: opencv, and auto, which takes the native engine
// for these graphs; native_cnn_test.cc covers the native engine itself).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "pipeline/features/appearance.h"
#include "pipeline/features/cnn_appearance.h"
#include "pipeline/nn/ctw.h"
#include "tests/support/input_error.h"

using namespace cuetrack;

namespace {

const std::string kTiny = std::string(CUETRACK_SOURCE_DIR) + "/tests/pipeline/features/data/tiny_b4.onnx";
const std::string kOsnet = std::string(CUETRACK_SHARED_DIR) + "/models/osnet_x0_25_msmt17.onnx";
// The trained models: $CUETRACK_MODELS_DIR, else the repository's models/.
const std::string kModels = std::getenv("CUETRACK_MODELS_DIR") ? std::getenv("CUETRACK_MODELS_DIR")
                                                                : std::string(CUETRACK_SOURCE_DIR) + "/models";

// The fixture: feature = W . mean(normalised input) + B.
const double kW[3][3] = {{1.0, 0.5, -0.25}, {0.0, 2.0, 0.5}, {-1.0, 0.25, 1.5}};
const double kB[3] = {0.1, -0.2, 0.3};

const char* const kEngines[] = {"opencv", "auto"};

FeaturesConfig tiny_cfg(const std::string& engine = "auto") {
  FeaturesConfig c;
  c.kind = "cnn";
  c.engine = engine;
  c.model = kTiny;
  c.input_width = 8;
  c.input_height = 16;
  c.batch = 4;
  c.scale = 1.0 / 255;
  c.mean = {0.5, 0.25, 0.1};
  c.stddev = {0.5, 0.25, 2.0};
  return c;
}

using cuetrack::testing::message_of;

// Expected feature of a crop whose mean colour (B, G, R, 0..255) is `bgr`.
std::vector<double> expected(const FeaturesConfig& c, cv::Vec3d bgr) {
  double in[3], out[3], ss = 0;
  for (int ch = 0; ch < 3; ++ch) {
    const double px = c.rgb ? bgr[2 - ch] : bgr[ch];
    in[ch] = (px * c.scale - c.mean[std::size_t(ch)]) / c.stddev[std::size_t(ch)];
  }
  for (int r = 0; r < 3; ++r) {
    out[r] = kB[r];
    for (int k = 0; k < 3; ++k) out[r] += kW[r][k] * in[k];
    ss += out[r] * out[r];
  }
  return {out[0] / std::sqrt(ss), out[1] / std::sqrt(ss), out[2] / std::sqrt(ss)};
}

// Five solid-colour "people" of 16 x 32 px (the input is 8 x 16: an exact 2x shrink).
cv::Mat scene(std::vector<Detection>& d, std::vector<cv::Vec3d>& colours) {
  cv::Mat img(100, 200, CV_8UC3, cv::Scalar(0, 0, 0));
  colours = {{200, 10, 30}, {0, 255, 0}, {30, 60, 90}, {128, 128, 128}, {250, 100, 5}};
  d.clear();
  for (int i = 0; i < 5; ++i) {
    const cv::Rect r(10 + 36 * i, 20, 16, 32);
    img(r).setTo(cv::Scalar(colours[std::size_t(i)]));
    Detection x;
    x.box = {double(r.x), double(r.y), 16, 32};
    d.push_back(x);
  }
  return img;
}

}  // namespace

TEST(CnnAppearance, BatchesPadsNormalisesAndOrdersChannels) {
  for (const char* engine : kEngines)
  for (bool rgb : {true, false}) {
    FeaturesConfig c = tiny_cfg(engine);
    c.rgb = rgb;
    auto ex = make_appearance_extractor(c);
    ASSERT_EQ(ex->name(), "cnn");
    ASSERT_EQ(ex->dimension(), 3u);
    std::vector<Detection> d;
    std::vector<cv::Vec3d> col;
    const cv::Mat img = scene(d, col);
    ex->extract(img, d);  // 5 crops: one full batch of 4 and one padded batch
    for (std::size_t i = 0; i < d.size(); ++i) {
      ASSERT_EQ(d[i].feature.size(), 3u);
      const auto e = expected(c, col[i]);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(d[i].feature[std::size_t(k)], e[std::size_t(k)], 1e-5) << i << " rgb " << rgb << " " << engine;
    }
  }
}

TEST(CnnAppearance, BoxesOutsideTheImageAreZeroPadded) {
  for (const char* engine : kEngines) {
  FeaturesConfig c = tiny_cfg(engine);
  CnnAppearanceExtractor ex(c);
  EXPECT_EQ(ex.engine(), std::string(engine) == "auto" ? "native" : "opencv");
  cv::Mat img(64, 64, CV_8UC3, cv::Scalar(40, 80, 160));
  std::vector<Detection> d(2);
  d[0].box = {56, 0, 16, 32};   // the right half is outside: mean colour halves
  d[1].box = {-500, -500, 16, 32};  // entirely outside: an all-zero crop
  ex.extract(img, d);
  const auto e0 = expected(c, {20, 40, 80});
  const auto e1 = expected(c, {0, 0, 0});
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(d[0].feature[std::size_t(k)], e0[std::size_t(k)], 1e-5);
    EXPECT_NEAR(d[1].feature[std::size_t(k)], e1[std::size_t(k)], 1e-5);
  }
  }
}

TEST(CnnAppearance, ParallelNetsEqualOneNet) {
  std::vector<std::vector<float>> out[3];
  cv::Mat img(240, 320, CV_8UC3);
  cv::randu(img, 0, 255);
  for (int nets : {1, 2, 3}) {  // 3: the native engine (one crop per task)
    FeaturesConfig c = tiny_cfg(nets == 3 ? "native" : "opencv");
    c.nets = nets;
    CnnAppearanceExtractor ex(c);
    std::vector<Detection> d(23);
    for (std::size_t i = 0; i < d.size(); ++i) d[i].box = {double(i * 13 % 300), double(i * 7 % 200), 20.5, 41.3};
    ex.extract(img, d);
    for (auto& x : d) out[nets - 1].push_back(x.feature);
  }
  for (int e : {1, 2}) {
    ASSERT_EQ(out[0].size(), out[e].size());
    for (std::size_t i = 0; i < out[0].size(); ++i) {
      ASSERT_EQ(out[0][i].size(), 3u);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(out[0][i][std::size_t(k)], out[e][i][std::size_t(k)], 1e-6) << i;
    }
  }
}

// The project's CNN takes any batch: with batch 16, a frame of 7 crops runs
// as one batch of 7 (no 9 zero crops computed), and every feature equals the
// one the crop gets alone.
TEST(CnnAppearance, LastBatchRunsUnpaddedWhenTheNetAllows) {
  const std::string model = kModels + "/appearance_cnn_b16.onnx";
  if (!std::filesystem::exists(model)) GTEST_SKIP() << "model not found: " << model;
  for (const char* engine : kEngines) {
  FeaturesConfig c;
  c.kind = "cnn";
  c.engine = engine;
  c.model = model;
  c.batch = 16;
  c.nets = 1;
  CnnAppearanceExtractor batched(c);
  EXPECT_TRUE(batched.runs_any_batch());
  c.batch = 1;
  CnnAppearanceExtractor alone(c);
  cv::Mat img(240, 320, CV_8UC3);
  cv::randu(img, 0, 255);
  for (std::size_t n : {7u, 16u, 23u}) {
    std::vector<Detection> d(n);
    for (std::size_t i = 0; i < n; ++i) d[i].box = {double(i * 13 % 260), double(i * 7 % 100), 30.5, 80.3};
    std::vector<Detection> one = d;
    batched.extract(img, d);
    alone.extract(img, one);
    for (std::size_t i = 0; i < n; ++i) {
      ASSERT_EQ(d[i].feature.size(), one[i].feature.size());
      for (std::size_t k = 0; k < d[i].feature.size(); ++k)
        ASSERT_NEAR(d[i].feature[k], one[i].feature[k], 1e-5) << n << " crops, crop " << i << " value " << k << " " << engine;
    }
  }
  }
}

TEST(CnnAppearance, BadConfigAndModelFilesThrowInputError) {
  FeaturesConfig c = tiny_cfg();
  c.model = "/nonexistent/reid.onnx";
  EXPECT_NE(message_of([&] { CnnAppearanceExtractor x(c); }).find("/nonexistent/reid.onnx: cannot open"), std::string::npos);
  const std::string junk = (std::filesystem::temp_directory_path() / "cuetrack-junk.onnx").string();
  {
    std::ofstream(junk) << "this is not an onnx file";
  }
  c.model = junk;
  EXPECT_NE(message_of([&] { CnnAppearanceExtractor x(c); }).find(junk + ": not a model cv::dnn can read"), std::string::npos);
  c = tiny_cfg();
  c.input_width = 9;  // the fixture is fixed at 16 x 8: accepted by GAP, so still runs
  EXPECT_NO_THROW(CnnAppearanceExtractor{c});
  c = tiny_cfg();
  c.mean = {0.5};
  EXPECT_NE(message_of([&] { CnnAppearanceExtractor x(c); }).find("features.mean"), std::string::npos);
  c = tiny_cfg();
  c.stddev = {1, 0, 1};
  EXPECT_NE(message_of([&] { CnnAppearanceExtractor x(c); }).find("features.std"), std::string::npos);
  c = tiny_cfg();
  c.batch = 0;
  EXPECT_NE(message_of([&] { CnnAppearanceExtractor x(c); }).find("features.batch"), std::string::npos);
  c = tiny_cfg();
  c.kind = "vgg";
  EXPECT_NE(message_of([&] { make_appearance_extractor(c); }).find("features.kind: unknown 'vgg' (known: histogram, cnn, none)"), std::string::npos);
}

TEST(CnnAppearance, UserOsnetModelThroughConfigKeysAlone) {
  if (!std::filesystem::exists(kOsnet)) GTEST_SKIP() << kOsnet << " absent";
  const std::string val = std::string(CUETRACK_SHARED_DIR) + "/data/reid/CUHK03/labeled/val";
  if (!std::filesystem::exists(val)) GTEST_SKIP() << val << " absent";
  FeaturesConfig c;
  c.kind = "cnn";
  c.model = kOsnet;
  c.input_width = 128;
  c.input_height = 256;
  c.batch = 1;
  c.rgb = true;
  c.scale = 1.0 / 255;
  c.mean = {0.485, 0.456, 0.406};
  c.stddev = {0.229, 0.224, 0.225};
  auto ex = make_appearance_extractor(c);
  ASSERT_EQ(ex->dimension(), 512u);
  // 12 people, one crop from each camera of CUHK03 pair 1 (views 00 and 05).
  std::vector<std::vector<float>> a, b;
  for (int id = 0; id < 12; ++id) {
    char name[32];
    for (int view : {0, 5}) {
      std::snprintf(name, sizeof name, "/%04d_%02d.jpg", id, view);
      const cv::Mat img = cv::imread(val + name);
      ASSERT_FALSE(img.empty()) << name;
      std::vector<Detection> d(1);
      d[0].box = {0, 0, double(img.cols), double(img.rows)};
      ex->extract(img, d);
      ASSERT_EQ(d[0].feature.size(), 512u);
      EXPECT_NEAR(std::inner_product(d[0].feature.begin(), d[0].feature.end(), d[0].feature.begin(), 0.0), 1.0, 1e-4);
      (view ? b : a).push_back(d[0].feature);
    }
  }
  int rank1 = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    std::size_t best = 0;
    double bs = -2;
    for (std::size_t j = 0; j < b.size(); ++j) {
      const double s = std::inner_product(a[i].begin(), a[i].end(), b[j].begin(), 0.0);
      if (s > bs) bs = s, best = j;
    }
    rank1 += best == i;
  }
  EXPECT_GE(rank1, 6) << "rank-1 over 12 cross-camera pairs";  // chance: 1
}

TEST(CnnAppearance, ProjectCnnMatchesPyTorchOnTheGoldenFile) {
  const std::string golden = kModels + "/golden/appearance_cnn.ctw";
  if (!std::filesystem::exists(golden) || !std::filesystem::exists(kModels + "/appearance_cnn_b1.onnx"))
    GTEST_SKIP() << "models/appearance_cnn_b1.onnx or models/golden/appearance_cnn.ctw not there yet";
  const CtwFile g = CtwFile::load(golden);
  const CtwTensor& in = g.get("input", {0, 3, 128, 64});
  const std::size_t n = in.shape[0], per = 3 * 128 * 64;
  const CtwTensor& feat = g.get("feature", {std::uint32_t(n), 0});
  const CtwTensor& emb = g.get("embedding", {std::uint32_t(n), 0});
  const std::size_t D = feat.shape[1];
  for (const char* engine : kEngines)
  for (int batch : {1, 16}) {
    const std::string model = kModels + "/appearance_cnn_b" + std::to_string(batch) + ".onnx";
    if (!std::filesystem::exists(model)) continue;
    FeaturesConfig c;  // the defaults are the project's CNN
    c.kind = "cnn";
    c.engine = engine;
    c.model = model;
    c.batch = batch;
    CnnAppearanceExtractor ex(c);
    ASSERT_EQ(ex.dimension(), D);
    EXPECT_EQ(ex.engine(), std::string(engine) == "auto" ? "native" : "opencv");
    if (batch == 1) {
      for (std::size_t i = 0; i < n; ++i) {
        std::vector<float> raw;
        ex.forward_raw(in.data.data() + i * per, raw);
        for (std::size_t d = 0; d < D; ++d) EXPECT_NEAR(raw[d], feat.data[i * D + d], 1e-4) << i;
      }
    }
    std::vector<std::vector<float>> e;
    ex.embed(in.data.data(), n, e);  // batch 16: one padded batch
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t d = 0; d < D; ++d) EXPECT_NEAR(e[i][d], emb.data[i * D + d], 1e-4) << batch << " " << i;
  }
}
