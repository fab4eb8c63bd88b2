// Fuzzes the native CNN engine's ONNX reader (pipeline/features/native_cnn.h):
// a model file named in the config (features.model) is outside input.
//
// Contract: NativeCnn::load never throws and never crashes on any bytes: it
// returns a model, or null with the reason in *why (printable: names from the
// file have their control bytes written out). A model it returns runs
// forward() on a small crop within the scratch it asked for (ASan checks the
// bounds) and gives as many outputs as it says.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include "pipeline/features/native_cnn.h"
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
  if (!net) {
    FUZZ_CHECK(!why.empty(), "a refused model with no reason");
    for (const unsigned char c : why) FUZZ_CHECK(c >= 0x20 && c != 0x7f, "a control byte in the reason: %s", why.c_str());
    return 0;
  }
  const std::size_t n_out = net->output_size();
  FUZZ_CHECK(n_out > 0, "a model with no output");
  // Exactly the sizes it asked for, so ASan sees any access past them.
  std::vector<float> in(std::size_t(kC) * kH * kW);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = float(i % 17) - 8.0f;
  std::vector<float> scratch(net->scratch_size()), out(n_out);
  net->forward(in.data(), out.data(), scratch.data());
  return 0;
}
