// Reading ONNX graphs for the CNN engines (native_cnn.h, xnnpack_cnn.h): the
// model parsed with ONNX's own library (onnx::ModelProto, libonnx-dev),
// initializers and Constant values as float or int64 arrays, node
// attributes, and the one error an engine throws while it translates a
// graph it does not run (caught by its load(), which returns the reason).
#pragma once

#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include <onnx/onnx_pb.h>

namespace cuetrack::onnx_graph {

// Names in the messages come from the file: control bytes (a NUL would cut
// the message short, even to nothing) are written as \xNN.
std::string printable(const std::string& s);

// A graph an engine does not run, or bytes that are not one: the reason, printable.
struct Unsupported : std::runtime_error {
  explicit Unsupported(const std::string& why) : std::runtime_error(printable(why)) {}
};

// Parses an ONNX model held in memory. Throws Unsupported when the bytes are
// over 2 GB, are not an ONNX model, or hold no graph with a node.
void parse_model(const std::vector<char>& bytes, onnx::ModelProto& model);

// Throws Unsupported for a node of another op domain than ONNX's own.
void check_domain(const onnx::NodeProto& n);

// An initializer or Constant value: float (f) or int64 (i) data in ONNX order;
// other types keep their dims only (an op that needs their data refuses them).
struct Tensor {
  std::vector<std::int64_t> dims;
  int dtype = 0;  // onnx::TensorProto::DataType
  std::vector<float> f;
  std::vector<std::int64_t> i;
  std::size_t count() const {
    std::size_t n = 1;
    for (auto d : dims) n *= std::size_t(d);
    return n;
  }
};
// Throws Unsupported for external data, a bad or too large shape, or data that does not match it.
Tensor read_tensor(const onnx::TensorProto& t);

// The attribute called name (the first, if the node repeats it), or null.
const onnx::AttributeProto* attr(const onnx::NodeProto& n, const char* name);
// Its int, float or string value, or def when the node has no such attribute.
std::int64_t iattr(const onnx::NodeProto& n, const char* name, std::int64_t def);
float fattr(const onnx::NodeProto& n, const char* name, float def);
std::string sattr(const onnx::NodeProto& n, const char* name, const std::string& def);
// Its ints, empty when absent.
std::vector<std::int64_t> ints(const onnx::NodeProto& n, const char* name);

// Runs read (an engine's translation of a graph) and returns what it returns;
// on any failure returns null (nullptr) with the reason in *why: Unsupported's
// message, "out of memory while reading the graph", or any other exception's
// message after "cannot read the graph: " (e.g. a length_error from a size no
// check caught). Never throws.
template <class Read>
auto read_or_null(std::string* why, Read&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const Unsupported& e) {
    if (why) *why = e.what();
  } catch (const std::bad_alloc&) {
    if (why) *why = "out of memory while reading the graph";
  } catch (const std::exception& e) {
    if (why) *why = printable(std::string("cannot read the graph: ") + e.what());
  }
  return nullptr;
}

}  // namespace cuetrack::onnx_graph
