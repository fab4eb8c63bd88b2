// The CNN on XNNPACK (Debian's libxnnpack-dev, the CPU kernels behind
// TensorFlow Lite and PyTorch Mobile), the ONNX file read with ONNX's own
// library (libonnx-dev, onnx::ModelProto): the default path of
// features.engine (docs/learned-model.md, "CNN engines").
//
// load() translates the ONNX graph into an XNNPACK subgraph (activations
// channel-last, N x H x W x C, as XNNPACK wants them; the input and a 4-D
// output are transposed from and to the ONNX layout). Supported, float32:
//   Conv (2-D, any group: plain, grouped, depthwise; dilation, stride, pads,
//   auto_pad VALID), BatchNormalization (inference; folded into the Conv /
//   Gemm / MatMul that feeds it when it is that output's only use), Relu,
//   Clip, LeakyRelu, Sigmoid, HardSwish, PRelu, Add / Sub / Mul / Div / Max
//   / Min (broadcasting to the shape of one side, the other side computed or
//   a constant), GlobalAveragePool, GlobalMaxPool, MaxPool, AveragePool
//   (padding excluded from the average), Flatten / Reshape / Squeeze of a
//   1 x 1 map, Gemm, MatMul with a constant matrix, Identity, Dropout,
//   Constant.
// Anything else (another op, an attribute value it does not implement, a
// shape it cannot infer, an initializer with external data) makes load()
// fail with the reason, and the extractor then uses cv::dnn.
//
// forward() runs a batch of any size: each batch size gets its own XNNPACK
// runtimes (made on first use, then pooled), one per caller at a time, all
// on the calling thread (no XNNPACK thread pool): callers run crops or
// batches in parallel with oneTBB.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace cuetrack {

class XnnpackCnn {
 public:
  // Reads an ONNX model held in memory, for inputs of channels x height x width.
  // Returns null and sets *why when the graph is not one this path runs (or
  // the bytes are not an ONNX model); never throws on bad bytes.
  static std::unique_ptr<XnnpackCnn> load(const std::vector<char>& bytes, int channels, int height, int width,
                                          std::string* why);
  ~XnnpackCnn();

  // Size of the output row of one crop.
  std::size_t output_size() const;
  // n crops, each channels x height x width (the ONNX input layout), to
  // n x output_size() floats. Thread-safe. Throws std::runtime_error if
  // XNNPACK fails (out of memory making a runtime for a new batch size).
  void forward(const float* nchw, std::size_t n, float* out) const;

  struct Graph;

 private:
  explicit XnnpackCnn(std::unique_ptr<Graph> g);
  std::unique_ptr<Graph> g_;
};

}  // namespace cuetrack
