// A small native inference engine for plain convolutional ONNX graphs (the
// project's CNNs, cuenet-s and cuenet-s2): the faster path of
// features.engine (docs/learned-model.md, "CNN engines").
//
// It reads the ONNX file with ONNX's own library (onnx::ModelProto,
// libonnx-dev, through onnx_graph.h: nodes, attributes, float initializers) and
// runs the graph node by node, in order, on one crop at a time. Supported: BatchNormalization (inference),
// Conv (2-D, group 1, dilation 1, any kernel / stride / padding, with or
// without bias), Relu, Add (same shapes), GlobalAveragePool, Flatten and Gemm
// (a fully connected layer), float32 only. Activations are kept channel-last
// (H x W x C, C padded to 16) so that a convolution is a direct, register-
// blocked product over output channels (AVX-512 or AVX2+FMA as kernel_isa()
// says, isa.h; a portable loop otherwise). Anything else
// in the file (another op, an attribute value it does not implement, a
// shape it cannot infer) makes load() fail with the reason, and the
// extractor then tries XNNPACK (xnnpack_cnn.h), then cv::dnn.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace cuetrack {

class NativeCnn {
 public:
  // Parses an ONNX model held in memory, for one input of 3 x height x width.
  // Returns null and sets *why when the graph is not one this engine runs
  // (or the bytes are not a valid ONNX model); never throws on bad bytes.
  static std::unique_ptr<NativeCnn> load(const std::vector<char>& bytes, int channels, int height, int width,
                                         std::string* why);
  ~NativeCnn();

  // Size of the output row of one crop.
  std::size_t output_size() const;
  // Floats of scratch one forward() needs (allocate once per thread, reuse).
  std::size_t scratch_size() const;
  // One crop: chw (channels x height x width, as the ONNX input) -> out (output_size()).
  // scratch: scratch_size() floats.
  void forward(const float* chw, float* out, float* scratch) const;

  struct Graph;

 private:
  explicit NativeCnn(std::unique_ptr<Graph> g);
  std::unique_ptr<Graph> g_;
};

}  // namespace cuetrack
