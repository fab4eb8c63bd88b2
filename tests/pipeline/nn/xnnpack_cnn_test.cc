// The XNNPACK path (pipeline/nn/xnnpack_cnn.h, features.engine): equal to
// torch on a fixture with every op form it implements beyond the project's CNNs
// (data/xnnpack_ops.onnx and data/xnnpack_ops_io.ctw, make_xnnpack_fixture.py;
// OpenCV cannot import it) and on the native engine's fixture; equal to cv::dnn
// on the project's CNNs and on OSNet x0.25, which auto runs on it; any batch
// size, from several threads at once; cut or corrupted files refused, never a crash.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iterator>
#include <random>
#include <thread>

#include <onnx/onnx_pb.h>

#include "core/error.h"
#include "pipeline/features/cnn_appearance.h"
#include "pipeline/nn/ctw.h"
#include "pipeline/nn/xnnpack_cnn.h"
#include "tests/pipeline/nn/cnn_test_util.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using namespace cuetrack::testing;

namespace {

const std::string& kData = kNnData;

FeaturesConfig osnet_cfg(const std::string& engine) {
  FeaturesConfig c = cfg_for(kOsnet, 128, 256, 1, engine);
  c.scale = 1.0 / 255;
  c.mean = {0.485, 0.456, 0.406};
  c.stddev = {0.229, 0.224, 0.225};
  return c;
}

// A fixture (its input and torch's output) through the XNNPACK path at the fixture's batch.
void expect_matches_torch(const std::string& onnx, const std::string& ctw, std::vector<unsigned> in_dims,
                          std::vector<unsigned> out_dims) {
  const CtwFile io = CtwFile::load(kData + ctw);
  const CtwTensor& in = io.get("input", in_dims);
  const CtwTensor& want = io.get("output", out_dims);
  CnnAppearanceExtractor x(cfg_for(kData + onnx, int(in_dims[3]), int(in_dims[2]), int(in_dims[0]), "xnnpack"));
  ASSERT_EQ(x.engine(), "xnnpack");
  EXPECT_TRUE(x.runs_any_batch());
  std::vector<float> got;
  x.forward_raw(in.data.data(), got);
  ASSERT_EQ(got.size(), want.data.size());
  const double scale = max_abs(want.data);
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want.data[i], 1e-5 * (1 + scale)) << onnx << " " << i;
}

// Raw outputs of one batch on cv::dnn and on XNNPACK: max |diff| within tol of max |ref|.
void expect_same_as_cvdnn(const FeaturesConfig& base, double lo, double hi, double tol) {
  FeaturesConfig c = base;
  c.engine = "opencv";
  CnnAppearanceExtractor ref(c);
  const auto in = random_input(std::size_t(c.batch) * 3 * c.input_height * c.input_width, lo, hi, 7);
  std::vector<float> want, got;
  ref.forward_raw(in.data(), want);
  c.engine = "xnnpack";
  CnnAppearanceExtractor x(c);
  ASSERT_EQ(x.engine(), "xnnpack");
  x.forward_raw(in.data(), got);
  ASSERT_EQ(got.size(), want.size()) << c.model;
  const double scale = max_abs(want);
  ASSERT_GT(scale, 0) << c.model;
  double worst = 0;
  for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(double(got[i]) - want[i]));
  EXPECT_LE(worst, tol * (1 + scale)) << c.model << " batch " << c.batch << " max |ref| " << scale;
}

}  // namespace

TEST(XnnpackCnn, EveryOpFormMatchesTorch) {
  expect_matches_torch("xnnpack_ops.onnx", "xnnpack_ops_io.ctw", {2, 3, 19, 11}, {2, 5});
  // The native engine's fixture (odd sizes, unfused BatchNormalization, Gemm forms) too.
  expect_matches_torch("native_ops.onnx", "native_ops_io.ctw", {2, 3, 17, 9}, {2, 7});
  // auto: the native engine does not run it and cv::dnn cannot read it to check XNNPACK against.
  EXPECT_THROW(CnnAppearanceExtractor(cfg_for(kData + "xnnpack_ops.onnx", 11, 19, 2, "auto")), InputError);
}

TEST(XnnpackCnn, ProjectCnnsMatchCvDnn) {
  const auto cnns = project_cnns();
  if (cnns.empty()) GTEST_SKIP() << "no project CNN under " << kModels;
  for (const auto& [model, batch] : cnns) expect_same_as_cvdnn(cfg_for(model, 64, 128, batch, "opencv"), 0, 255, 2e-5);
}

TEST(XnnpackCnn, AutoRunsOsnetOnXnnpackWithCvDnnFeatures) {
  if (!std::filesystem::exists(kOsnet)) GTEST_SKIP() << kOsnet << " absent";
  EXPECT_EQ(CnnAppearanceExtractor(osnet_cfg("auto")).engine(), "xnnpack");
  expect_same_as_cvdnn(osnet_cfg("opencv"), -2, 2, 1e-4);
  std::string msg = message_of([&] { CnnAppearanceExtractor x(osnet_cfg("native")); });
  EXPECT_NE(msg.find(kOsnet + ": features.engine: native cannot run this graph (op "), std::string::npos) << msg;
}

TEST(XnnpackCnn, AnyBatchSizeGivesEachCropItsOwnRowFromAnyThread) {
  std::string why;
  auto net = XnnpackCnn::load(bytes_of(kData + "xnnpack_ops.onnx"), 3, 19, 11, &why);
  ASSERT_TRUE(net) << why;
  const std::size_t per = 3 * 19 * 11, d = net->output_size();
  ASSERT_EQ(d, 5u);
  const auto in = random_input(23 * per, 0, 255, 5);
  std::vector<float> alone(23 * d);
  for (std::size_t i = 0; i < 23; ++i) net->forward(in.data() + i * per, 1, alone.data() + i * d);
  for (std::size_t n : {2, 7, 16, 23}) {
    std::vector<float> got(n * d);
    net->forward(in.data(), n, got.data());
    for (std::size_t i = 0; i < n * d; ++i) EXPECT_NEAR(got[i], alone[i], 1e-5 * (1 + std::abs(alone[i]))) << n;
  }
  // Four threads share the net (each takes its own runtime from the pool).
  std::vector<std::vector<float>> outs(4, std::vector<float>(23 * d));
  std::vector<std::thread> ts;
  for (std::size_t t = 0; t < outs.size(); ++t)
    ts.emplace_back([&, t] {
      for (int rep = 0; rep < 5; ++rep)
        for (std::size_t i = 0; i < 23; ++i) net->forward(in.data() + i * per, 1, outs[t].data() + i * d);
    });
  for (auto& t : ts) t.join();
  for (const auto& o : outs) EXPECT_EQ(o, alone);
}

TEST(XnnpackCnn, CutOrCorruptedFilesAreRefusedNotCrashed) {
  const auto good = bytes_of(kData + "xnnpack_ops.onnx");
  ASSERT_GT(good.size(), 1000u);
  const auto in = random_input(3 * 19 * 11, 0, 255, 3);
  // Every 7th cut and 500 changes (each load builds XNNPACK runtimes).
  expect_cuts_and_corruptions_refused(
      good, 7, 500, [](const std::vector<char>& b, std::string* why) { return XnnpackCnn::load(b, 3, 19, 11, why); },
      [&](const XnnpackCnn& m) {
        std::vector<float> got(m.output_size());
        m.forward(in.data(), 1, got.data());
        return got;
      });
  std::string why;
  EXPECT_FALSE(XnnpackCnn::load(std::vector<char>{'x', 'y'}, 3, 19, 11, &why));  // a valid message of nothing
  EXPECT_EQ(why, "no graph");
  EXPECT_FALSE(XnnpackCnn::load(std::vector<char>{'\x3a', '\x7f'}, 3, 19, 11, &why));  // a graph longer than the file
  EXPECT_EQ(why, "not an ONNX model (protobuf parse failed)");
}

// Names from the file appear in the reason with their control bytes written out,
// and a tensor with a zero dimension and no data is read without touching a null buffer.
TEST(XnnpackCnn, RefusalsNameTheCauseInPrintableText) {
  std::string why;
  EXPECT_TRUE(XnnpackCnn::load(one_node_model([](onnx::GraphProto&) {}), 3, 8, 4, &why)) << why;
  EXPECT_FALSE(XnnpackCnn::load(one_node_model([](onnx::GraphProto& g) {
                                  g.mutable_node(0)->set_op_type(std::string("Ab\0\x01", 4));
                                }), 3, 8, 4, &why));
  EXPECT_EQ(why, "op Ab\\x00\\x01");
  EXPECT_FALSE(XnnpackCnn::load(one_node_model(empty_weight_conv), 3, 8, 4, &why));
  EXPECT_EQ(why, "Conv output channels are not a multiple of its groups");
  EXPECT_FALSE(XnnpackCnn::load(one_node_model([](onnx::GraphProto& g) {
                                  onnx::TensorProto& t = *g.add_initializer();
                                  t.set_name("w");
                                  t.set_data_type(onnx::TensorProto::FLOAT);
                                  t.add_dims(2);
                                  t.set_data_location(onnx::TensorProto::EXTERNAL);
                                }), 3, 8, 4, &why));
  EXPECT_EQ(why, "tensor 'w' has external data");
  EXPECT_FALSE(XnnpackCnn::load(one_node_model([](onnx::GraphProto& g) { g.mutable_output(0)->set_name("input"); }), 3, 8,
                                4, &why));
  EXPECT_EQ(why, "the output is the input");
}

// native_cnn_fuzz found a graph whose MaxPool result reaches no output: XNNPACK left that node's output without
// a shape and aborted on its own assertion while making the runtime. Only what the output depends on is built.
TEST(XnnpackCnn, ADeadNodeIsNotBuiltAndDoesNotAbort) {
  std::string why;
  const std::string f = std::string(CUETRACK_SOURCE_DIR) + "/tests/fuzz/corpus/native_cnn_fuzz/found_dead_maxpool.onnx";
  auto net = XnnpackCnn::load(bytes_of(f), 3, 16, 8, &why);
  ASSERT_TRUE(net) << why;
  const std::size_t per = 3 * 16 * 8, d = net->output_size();
  ASSERT_EQ(d, 5u);
  const auto in = random_input(2 * per, 0, 255, 7);
  std::vector<float> out(2 * d);
  net->forward(in.data(), 2, out.data());
  for (float v : out) EXPECT_TRUE(std::isfinite(v));
}
