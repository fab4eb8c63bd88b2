// What the tests of the two CNN engines (native_cnn_test.cc,
// xnnpack_cnn_test.cc) share: where the models and fixtures are, random
// inputs, the extractor config of a model, a one-node ONNX model to edit,
// and the loop that cuts and corrupts a good file and checks every load.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <onnx/onnx_pb.h>

#include "pipeline/features/cnn_appearance.h"

namespace cuetrack::testing {

// The committed models (CUETRACK_MODELS_DIR picks another set), the nn
// fixtures, and OSNet from the shared models (absent: its tests skip).
inline const std::string kModels = std::getenv("CUETRACK_MODELS_DIR") ? std::getenv("CUETRACK_MODELS_DIR")
                                                                       : std::string(CUETRACK_SOURCE_DIR) + "/models";
inline const std::string kNnData = std::string(CUETRACK_SOURCE_DIR) + "/tests/pipeline/nn/data/";
inline const std::string kOsnet = std::string(CUETRACK_SHARED_DIR) + "/models/osnet_x0_25_msmt17.onnx";

// The project's CNN files (both model sets, batch 1 and 16) that exist, with their batch.
inline std::vector<std::pair<std::string, int>> project_cnns() {
  std::vector<std::pair<std::string, int>> out;
  for (const std::string& dir : {kModels, kModels + "/cuenet-s2"})
    for (int batch : {1, 16}) {
      const std::string model = dir + "/appearance_cnn_b" + std::to_string(batch) + ".onnx";
      if (std::filesystem::exists(model)) out.emplace_back(model, batch);
    }
  return out;
}

inline std::vector<char> bytes_of(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<char>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline std::vector<float> random_input(std::size_t n, double lo, double hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = float(u(rng));
  return v;
}

inline double max_abs(const std::vector<float>& v) {
  double m = 0;
  for (float x : v) m = std::max(m, double(std::abs(x)));
  return m;
}

inline FeaturesConfig cfg_for(const std::string& model, int w, int h, int batch, const std::string& engine) {
  FeaturesConfig c;
  c.kind = "cnn";
  c.model = model;
  c.input_width = w;
  c.input_height = h;
  c.batch = batch;
  c.engine = engine;
  return c;
}

// A one-node model (Relu, "input" -> "out") built with ONNX's messages, edited by the test.
inline std::vector<char> one_node_model(const std::function<void(onnx::GraphProto&)>& edit) {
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
  const std::string s = m.SerializeAsString();
  return std::vector<char>(s.begin(), s.end());
}

// An edit for one_node_model: the node becomes a Conv on an initializer "w"
// of dimensions 0 x 3 x 1 x 1 and no data (as native_cnn_fuzz's
// found_empty_raw_tensor.onnx: reading it must not touch a null buffer).
inline void empty_weight_conv(onnx::GraphProto& g) {
  onnx::TensorProto& t = *g.add_initializer();
  t.set_name("w");
  t.set_data_type(onnx::TensorProto::FLOAT);
  for (int d : {0, 3, 1, 1}) t.add_dims(d);
  g.mutable_node(0)->set_op_type("Conv");
  g.mutable_node(0)->add_input("w");
}

// `good` loads (load(bytes, &why) returns a pointer-like model, run(model)
// its output on a fixed input). Every `cut_stride`-th cut of it is refused
// with a reason, or (a cut after the graph: the opset list alone lost) is
// the same model, bit for bit; `changes` random byte changes load or are
// refused, never crash.
template <class Load, class Run>
void expect_cuts_and_corruptions_refused(const std::vector<char>& good, std::size_t cut_stride, int changes,
                                         const Load& load, const Run& run) {
  std::string why;
  auto full = load(good, &why);
  ASSERT_TRUE(full) << why;
  const std::vector<float> want = run(*full);
  for (std::size_t n = 0; n < good.size(); n += cut_stride) {
    const std::vector<char> cut(good.begin(), good.begin() + std::ptrdiff_t(n));
    auto m = load(cut, &why);
    if (!m) {
      EXPECT_FALSE(why.empty());
      continue;
    }
    ASSERT_EQ(run(*m), want) << "cut at " << n;
  }
  std::mt19937 rng(1);
  for (int k = 0; k < changes; ++k) {
    auto bad = good;
    for (int j = 0; j < 1 + k % 4; ++j) bad[rng() % bad.size()] = char(rng());
    if (auto m = load(bad, &why)) run(*m);
  }
}

}  // namespace cuetrack::testing
