// Fuzzes the CNN loaders (a model file named in the config, features.model,
// is outside input): ONNX's reader (libonnx) and the graph checks of the
// native engine (pipeline/nn/native_cnn.h) and of the XNNPACK path
// (pipeline/nn/xnnpack_cnn.h), on the same bytes.
//
// Contract: NativeCnn::load and XnnpackCnn::load never throw and never crash
// on any bytes: they return a model, or null with the reason in *why
// (printable: names from the file have their control bytes written out). A
// native model runs forward() on a small crop within the scratch it asked for
// (ASan checks the bounds) and gives as many outputs as it says; an XNNPACK
// model runs a batch of 2 crops into exactly 2 x output_size() floats.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include "pipeline/nn/native_cnn.h"
#include "pipeline/nn/xnnpack_cnn.h"
#include "tests/fuzz/fuzz_check.h"

using namespace cuetrack;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<char> bytes(reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size);
  // A small input (3 x 16 x 8) keeps a valid graph's forward pass cheap.
  constexpr int kC = 3, kH = 16, kW = 8;
  std::string why;
  std::unique_ptr<NativeCnn> net;
  try {
    net = NativeCnn::load(bytes, kC, kH, kW, &why);
  } catch (const std::exception& e) {
    FUZZ_CHECK(false, "load threw: %s", e.what());
  }
  auto check_reason = [&] {
    FUZZ_CHECK(!why.empty(), "a refused model with no reason");
    for (const unsigned char c : why) FUZZ_CHECK(c >= 0x20 && c != 0x7f, "a control byte in the reason: %s", why.c_str());
  };
  // Exactly the sizes asked for, so ASan sees any access past them.
  std::vector<float> in(std::size_t(2) * kC * kH * kW);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = float(i % 17) - 8.0f;
  if (!net) {
    check_reason();
  } else {
    const std::size_t n_out = net->output_size();
    FUZZ_CHECK(n_out > 0, "a model with no output");
    std::vector<float> scratch(net->scratch_size()), out(n_out);
    net->forward(in.data(), out.data(), scratch.data());
  }
  why.clear();
  std::unique_ptr<XnnpackCnn> xnn;
  try {
    xnn = XnnpackCnn::load(bytes, kC, kH, kW, &why);
  } catch (const std::exception& e) {
    FUZZ_CHECK(false, "XNNPACK load threw: %s", e.what());
  }
  if (!xnn) {
    check_reason();
    return 0;
  }
  const std::size_t n_out = xnn->output_size();
  FUZZ_CHECK(n_out > 0, "an XNNPACK model with no output");
  std::vector<float> out(2 * n_out);
  xnn->forward(in.data(), 2, out.data());
  return 0;
}
