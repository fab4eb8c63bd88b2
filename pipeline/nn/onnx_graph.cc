#include "pipeline/nn/onnx_graph.h"

#include <climits>
#include <cstring>

namespace cuetrack::onnx_graph {

std::string printable(const std::string& s) {
  std::string r;
  for (const unsigned char c : s) {
    if (c >= 0x20 && c != 0x7f) {
      r += char(c);
    } else {
      static const char* hex = "0123456789abcdef";
      r += "\\x";
      r += hex[c >> 4];
      r += hex[c & 15];
    }
  }
  return r;
}

void parse_model(const std::vector<char>& bytes, onnx::ModelProto& model) {
  if (bytes.size() > std::size_t(INT_MAX)) throw Unsupported("the file is larger than 2 GB");
  if (!model.ParseFromArray(bytes.data(), int(bytes.size()))) throw Unsupported("not an ONNX model (protobuf parse failed)");
  if (!model.has_graph() || model.graph().node_size() == 0) throw Unsupported("no graph");
}

void check_domain(const onnx::NodeProto& n) {
  if (!n.domain().empty() && n.domain() != "ai.onnx") throw Unsupported("op domain '" + n.domain() + "'");
}

namespace {

// Copies the n elements of a typed field or of raw_data (little-endian, as ONNX writes it).
template <class T, class Field>
void copy_data(const onnx::TensorProto& t, const Field& field, std::size_t n, std::vector<T>& out) {
  if (!t.raw_data().empty() || field.size() == 0) {
    if (t.raw_data().size() != n * sizeof(T)) throw Unsupported("tensor '" + t.name() + "': raw_data size does not match");
    out.resize(n);
    if (n) std::memcpy(out.data(), t.raw_data().data(), n * sizeof(T));
  } else {
    if (std::size_t(field.size()) != n) throw Unsupported("tensor '" + t.name() + "': data size does not match");
    out.assign(field.begin(), field.end());
  }
}

}  // namespace

Tensor read_tensor(const onnx::TensorProto& t) {
  Tensor c;
  if (t.data_location() == onnx::TensorProto::EXTERNAL) throw Unsupported("tensor '" + t.name() + "' has external data");
  std::size_t n = 1;
  for (const auto d : t.dims()) {
    if (d < 0 || d > (1 << 24)) throw Unsupported("tensor '" + t.name() + "' has a bad dimension");
    c.dims.push_back(d);
    n *= std::size_t(d);
    if (n > (std::size_t(1) << 28)) throw Unsupported("tensor '" + t.name() + "' is too large");
  }
  c.dtype = t.data_type();
  if (c.dtype == onnx::TensorProto::FLOAT) copy_data(t, t.float_data(), n, c.f);
  else if (c.dtype == onnx::TensorProto::INT64) copy_data(t, t.int64_data(), n, c.i);
  return c;
}

const onnx::AttributeProto* attr(const onnx::NodeProto& n, const char* name) {
  for (const auto& a : n.attribute())
    if (a.name() == name) return &a;
  return nullptr;
}
std::int64_t iattr(const onnx::NodeProto& n, const char* name, std::int64_t def) {
  const auto* a = attr(n, name);
  return a ? a->i() : def;
}
float fattr(const onnx::NodeProto& n, const char* name, float def) {
  const auto* a = attr(n, name);
  return a ? a->f() : def;
}
std::string sattr(const onnx::NodeProto& n, const char* name, const std::string& def) {
  const auto* a = attr(n, name);
  return a ? a->s() : def;
}
std::vector<std::int64_t> ints(const onnx::NodeProto& n, const char* name) {
  const auto* a = attr(n, name);
  return a ? std::vector<std::int64_t>(a->ints().begin(), a->ints().end()) : std::vector<std::int64_t>{};
}

}  // namespace cuetrack::onnx_graph
