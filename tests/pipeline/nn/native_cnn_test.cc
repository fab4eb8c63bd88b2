// The native CNN engine (pipeline/nn/native_cnn.h, features.engine):
// equal to cv::dnn on the project's two committed CNNs, and to torch on a
// fixture with every op form it implements (data/native_ops.onnx and its
// expected output data/native_ops_io.ctw, make_native_fixture.py; OpenCV
// cannot import it), with every kernel (AVX-512, AVX2, portable); auto picks XNNPACK for a graph
// it does not run (OSNet); cut or corrupted files are refused, never crash.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iterator>
#include <random>

#include <onnx/onnx_pb.h>

#include "core/error.h"
#include "pipeline/features/cnn_appearance.h"
#include "pipeline/nn/ctw.h"
#include "pipeline/nn/isa.h"
#include "pipeline/nn/native_cnn.h"
#include "tests/pipeline/nn/cnn_test_util.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using namespace cuetrack::testing;

namespace {

const std::string kFixture = kNnData + "native_ops.onnx";

// Raw outputs of one batch through both engines, every native kernel; max |diff| relative to max |ref|.
void expect_same_as_cvdnn(const std::string& model, int w, int h, int batch, double lo, double hi) {
  CnnAppearanceExtractor ref(cfg_for(model, w, h, batch, "opencv"));
  ASSERT_EQ(ref.engine(), "opencv");
  const auto in = random_input(std::size_t(batch) * 3 * h * w, lo, hi, 7);
  std::vector<float> want;
  ref.forward_raw(in.data(), want);
  const double scale = max_abs(want);
  ASSERT_GT(scale, 0) << model;
  for (int level : {2, 1, 0}) {
    limit_kernel_isa(level);
    CnnAppearanceExtractor nat(cfg_for(model, w, h, batch, "native"));
    ASSERT_EQ(nat.engine(), "native");
    std::vector<float> got;
    nat.forward_raw(in.data(), got);
    ASSERT_EQ(got.size(), want.size()) << model;
    double worst = 0;
    for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(double(got[i]) - want[i]));
    EXPECT_LE(worst, 2e-5 * (1 + scale)) << model << " kernel " << kernel_isa_name() << " max |ref| " << scale;
  }
  limit_kernel_isa(2);
}

}  // namespace

TEST(NativeCnn, EveryOpFormMatchesTorchWithEveryKernel) {
  const CtwFile io = CtwFile::load(kNnData + "native_ops_io.ctw");
  const CtwTensor& in = io.get("input", {2, 3, 17, 9});
  const CtwTensor& want = io.get("output", {2, 7});
  const double scale = max_abs(want.data);
  for (int level : {2, 1, 0}) {
    limit_kernel_isa(level);
    CnnAppearanceExtractor nat(cfg_for(kFixture, 9, 17, 2, "native"));
    EXPECT_TRUE(nat.runs_any_batch());
    std::vector<float> got;
    nat.forward_raw(in.data.data(), got);
    ASSERT_EQ(got.size(), want.data.size());
    for (std::size_t i = 0; i < got.size(); ++i)
      EXPECT_NEAR(got[i], want.data[i], 1e-5 * (1 + scale)) << i << " kernel " << kernel_isa_name();
  }
  limit_kernel_isa(2);
  // auto: cv::dnn cannot read it, so the extractor fails as it did before the native engine.
  EXPECT_THROW(CnnAppearanceExtractor(cfg_for(kFixture, 9, 17, 2, "auto")), InputError);
}

TEST(NativeCnn, BothProjectCnnsMatchCvDnnWithEveryKernel) {
  const auto cnns = project_cnns();
  if (cnns.empty()) GTEST_SKIP() << "no project CNN under " << kModels;
  for (const auto& [model, batch] : cnns) expect_same_as_cvdnn(model, 64, 128, batch, 0, 255);
}

TEST(NativeCnn, AutoTakesNativeForTheProjectCnnAndXnnpackForOtherGraphs) {
  const std::string model = kModels + "/appearance_cnn_b1.onnx";
  if (std::filesystem::exists(model)) {
    EXPECT_EQ(CnnAppearanceExtractor(cfg_for(model, 64, 128, 1, "auto")).engine(), "native");
    EXPECT_EQ(CnnAppearanceExtractor(cfg_for(model, 64, 128, 1, "opencv")).engine(), "opencv");
  }
  if (!std::filesystem::exists(kOsnet)) GTEST_SKIP() << kOsnet << " absent";
  FeaturesConfig c = cfg_for(kOsnet, 128, 256, 1, "auto");
  c.scale = 1.0 / 255;
  c.mean = {0.485, 0.456, 0.406};
  c.stddev = {0.229, 0.224, 0.225};
  EXPECT_EQ(CnnAppearanceExtractor(c).engine(), "xnnpack");  // depthwise convolutions, pooling, gates
  c.engine = "native";
  std::string msg = message_of([&] { CnnAppearanceExtractor x(c); });
  EXPECT_NE(msg.find(kOsnet + ": features.engine: native cannot run this graph (op "), std::string::npos) << msg;
  c.engine = "tensorrt";
  msg = message_of([&] { CnnAppearanceExtractor x(c); });
  EXPECT_NE(msg.find("features.engine: unknown 'tensorrt' (known: auto, native, xnnpack, opencv)"), std::string::npos) << msg;
}

TEST(NativeCnn, CutOrCorruptedFilesAreRefusedNotCrashed) {
  const auto good = bytes_of(kFixture);
  ASSERT_GT(good.size(), 1000u);
  const auto in = random_input(3 * 17 * 9, 0, 255, 3);
  // Every cut and 3000 changes.
  expect_cuts_and_corruptions_refused(
      good, 1, 3000, [](const std::vector<char>& b, std::string* why) { return NativeCnn::load(b, 3, 17, 9, why); },
      [&](const NativeCnn& m) {
        std::vector<float> got(m.output_size()), scratch(m.scratch_size());
        m.forward(in.data(), got.data(), scratch.data());
        return got;
      });
  std::string why;
  EXPECT_FALSE(NativeCnn::load(std::vector<char>{'x', 'y'}, 3, 17, 9, &why));
}

// Found by native_cnn_fuzz (tests/fuzz/corpus/native_cnn_fuzz/found_nul_op_name.onnx):
// a node whose op name is NUL bytes gave an empty reason, because the name
// cut the message short. Control bytes from the file are written out.
TEST(NativeCnn, ControlBytesInNamesAreWrittenOutInTheReason) {
  std::string why;
  EXPECT_TRUE(NativeCnn::load(one_node_model([](onnx::GraphProto&) {}), 3, 16, 8, &why)) << why;
  EXPECT_EQ(NativeCnn::load(one_node_model([](onnx::GraphProto& g) { g.mutable_node(0)->set_op_type(std::string(3, '\0')); }),
                            3, 16, 8, &why),
            nullptr);
  EXPECT_EQ(why, "op \\x00\\x00\\x00");
  EXPECT_EQ(NativeCnn::load(one_node_model([](onnx::GraphProto& g) { g.mutable_node(0)->clear_output(); }), 3, 16, 8, &why),
            nullptr);
  EXPECT_EQ(why, "Relu with 0 outputs");
}

// Found by native_cnn_fuzz (corpus/native_cnn_fuzz/found_empty_raw_tensor.onnx):
// an initializer with a zero dimension and empty raw_data passed a null
// buffer to memcpy (undefined behaviour, fatal under the UBSan suite).
TEST(NativeCnn, AnEmptyRawTensorIsReadWithoutUndefinedBehaviour) {
  std::string why;
  EXPECT_EQ(NativeCnn::load(one_node_model(empty_weight_conv), 3, 16, 8, &why), nullptr);
  EXPECT_EQ(why, "Conv geometry");
  // Both fuzz finds are refused by ONNX's reader itself.
  for (const char* f : {"found_nul_op_name.onnx", "found_empty_raw_tensor.onnx"}) {
    const auto bytes = bytes_of(std::string(CUETRACK_SOURCE_DIR) + "/tests/fuzz/corpus/native_cnn_fuzz/" + f);
    ASSERT_FALSE(bytes.empty()) << f;
    EXPECT_EQ(NativeCnn::load(bytes, 3, 16, 8, &why), nullptr);
    EXPECT_FALSE(why.empty());
  }
}
