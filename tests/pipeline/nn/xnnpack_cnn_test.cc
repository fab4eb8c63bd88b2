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

using namespace cuetrack;

namespace {

const std::string kModels = std::getenv("CUETRACK_MODELS_DIR") ? std::getenv("CUETRACK_MODELS_DIR")
                                                                : std::string(CUETRACK_SOURCE_DIR) + "/models";
const std::string kData = std::string(CUETRACK_SOURCE_DIR) + "/tests/pipeline/nn/data/";
const std::string kOsnet = std::string(CUETRACK_SHARED_DIR) + "/models/osnet_x0_25_msmt17.onnx";

std::vector<char> bytes_of(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<char>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

std::vector<float> random_input(std::size_t n, double lo, double hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = float(u(rng));
  return v;
}

FeaturesConfig cfg_for(const std::string& model, int w, int h, int batch, const std::string& engine) {
  FeaturesConfig c;
  c.kind = "cnn";
  c.model = model;
  c.input_width = w;
  c.input_height = h;
  c.batch = batch;
  c.engine = engine;
  return c;
}

FeaturesConfig osnet_cfg(const std::string& engine) {
  FeaturesConfig c = cfg_for(kOsnet, 128, 256, 1, engine);
  c.scale = 1.0 / 255;
  c.mean = {0.485, 0.456, 0.406};
  c.stddev = {0.229, 0.224, 0.225};
  return c;
}

double max_abs(const std::vector<float>& v) {
  double m = 0;
  for (float x : v) m = std::max(m, double(std::abs(x)));
  return m;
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
  int found = 0;
  for (const std::string& dir : {kModels, kModels + "/cuenet-s2"})
    for (int batch : {1, 16}) {
      const std::string model = dir + "/appearance_cnn_b" + std::to_string(batch) + ".onnx";
      if (!std::filesystem::exists(model)) continue;
      ++found;
      expect_same_as_cvdnn(cfg_for(model, 64, 128, batch, "opencv"), 0, 255, 2e-5);
    }
  if (!found) GTEST_SKIP() << "no project CNN under " << kModels;
}

TEST(XnnpackCnn, AutoRunsOsnetOnXnnpackWithCvDnnFeatures) {
  if (!std::filesystem::exists(kOsnet)) GTEST_SKIP() << kOsnet << " absent";
  EXPECT_EQ(CnnAppearanceExtractor(osnet_cfg("auto")).engine(), "xnnpack");
  expect_same_as_cvdnn(osnet_cfg("opencv"), -2, 2, 1e-4);
  std::string msg;
  try {
    CnnAppearanceExtractor x(osnet_cfg("native"));
  } catch (const InputError& e) {
    msg = e.what();
  }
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
  std::string why;
  auto full = XnnpackCnn::load(good, 3, 19, 11, &why);
  ASSERT_TRUE(full) << why;
  const auto in = random_input(3 * 19 * 11, 0, 255, 3);
  std::vector<float> want(full->output_size());
  full->forward(in.data(), 1, want.data());
  // Every 7th cut (each one builds XNNPACK runtimes when it loads): refused, or the same model.
  for (std::size_t n = 0; n < good.size(); n += 7) {
    const std::vector<char> cut(good.begin(), good.begin() + std::ptrdiff_t(n));
    auto m = XnnpackCnn::load(cut, 3, 19, 11, &why);
    if (!m) {
      EXPECT_FALSE(why.empty());
      continue;
    }
    ASSERT_EQ(m->output_size(), want.size()) << n;
    std::vector<float> got(m->output_size());
    m->forward(in.data(), 1, got.data());
    for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i], want[i]) << "cut at " << n;
  }
  std::mt19937 rng(1);
  for (int k = 0; k < 500; ++k) {
    auto bad = good;
    for (int j = 0; j < 1 + k % 4; ++j) bad[rng() % bad.size()] = char(rng());
    auto m = XnnpackCnn::load(bad, 3, 19, 11, &why);
    if (m) {
      std::vector<float> got(m->output_size());
      m->forward(in.data(), 1, got.data());
    }
  }
  EXPECT_FALSE(XnnpackCnn::load(std::vector<char>{'x', 'y'}, 3, 19, 11, &why));  // a valid message of nothing
  EXPECT_EQ(why, "no graph");
  EXPECT_FALSE(XnnpackCnn::load(std::vector<char>{'\x3a', '\x7f'}, 3, 19, 11, &why));  // a graph longer than the file
  EXPECT_EQ(why, "not an ONNX model (protobuf parse failed)");
}

// Names from the file appear in the reason with their control bytes written out,
// and a tensor with a zero dimension and no data is read without touching a null buffer.
TEST(XnnpackCnn, RefusalsNameTheCauseInPrintableText) {
  auto model_with = [](const std::function<void(onnx::GraphProto&)>& edit) {
    onnx::ModelProto m;
    m.set_ir_version(6);
    m.add_opset_import()->set_version(11);
    onnx::GraphProto& g = *m.mutable_graph();
    g.add_input()->set_name("input");
    g.add_output()->set_name("out");
    onnx::NodeProto& n = *g.add_node();
    n.set_op_type("Relu");
    n.add_input("input");
    n.add_output("out");
    edit(g);
    std::string s = m.SerializeAsString();
    return std::vector<char>(s.begin(), s.end());
  };
  std::string why;
  EXPECT_TRUE(XnnpackCnn::load(model_with([](onnx::GraphProto&) {}), 3, 8, 4, &why)) << why;
  EXPECT_FALSE(XnnpackCnn::load(model_with([](onnx::GraphProto& g) {
                                  g.mutable_node(0)->set_op_type(std::string("Ab\0\x01", 4));
                                }), 3, 8, 4, &why));
  EXPECT_EQ(why, "op Ab\\x00\\x01");
  EXPECT_FALSE(XnnpackCnn::load(model_with([](onnx::GraphProto& g) {
                                  onnx::TensorProto& t = *g.add_initializer();
                                  t.set_name("w");
                                  t.set_data_type(onnx::TensorProto::FLOAT);
                                  for (int d : {0, 3, 1, 1}) t.add_dims(d);
                                  g.mutable_node(0)->set_op_type("Conv");
                                  g.mutable_node(0)->add_input("w");
                                }), 3, 8, 4, &why));
  EXPECT_EQ(why, "Conv output channels are not a multiple of its groups");
  EXPECT_FALSE(XnnpackCnn::load(model_with([](onnx::GraphProto& g) {
                                  onnx::TensorProto& t = *g.add_initializer();
                                  t.set_name("w");
                                  t.set_data_type(onnx::TensorProto::FLOAT);
                                  t.add_dims(2);
                                  t.set_data_location(onnx::TensorProto::EXTERNAL);
                                }), 3, 8, 4, &why));
  EXPECT_EQ(why, "tensor 'w' has external data");
  EXPECT_FALSE(XnnpackCnn::load(model_with([](onnx::GraphProto& g) { g.mutable_output(0)->set_name("input"); }), 3, 8,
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
