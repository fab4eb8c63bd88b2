#include "pipeline/nn/xnnpack_cnn.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>

#include <onnx/onnx_pb.h>
#include <xnnpack.h>

#include "pipeline/nn/onnx_graph.h"

namespace cuetrack {
namespace {

using onnx_graph::attr;
using onnx_graph::fattr;
using onnx_graph::iattr;
using onnx_graph::ints;
using onnx_graph::Unsupported;
using Const = onnx_graph::Tensor;  // an initializer or Constant

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr std::size_t kMaxValue = std::size_t(1) << 26;  // floats in one tensor of one crop
constexpr std::int64_t kBatch = std::numeric_limits<std::int64_t>::min() / 2;  // the batch size in a Shape
constexpr std::size_t kMaxTotal = std::size_t(1) << 27;  // floats in all activations of one crop

void check_status(xnn_status s, const char* what) {
  if (s != xnn_status_success) throw Unsupported(std::string("XNNPACK refused ") + what + " (status " + std::to_string(int(s)) + ")");
}

bool xnnpack_ready() {
  static const bool ok = xnn_initialize(nullptr) == xnn_status_success;
  return ok;
}

}  // namespace

// The graph as XNNPACK ops, independent of the batch size; and the runtimes made from it.
struct XnnpackCnn::Graph {
  // A tensor of one crop: 4-D (c x h x w in ONNX, h x w x c in XNNPACK) or 2-D (c).
  struct Value {
    int rank = 4;
    int c = 0, h = 1, w = 1;
    std::size_t size() const { return std::size_t(c) * h * w; }
  };
  enum class Kind { kConv, kFc, kClamp, kSigmoid, kLeaky, kHardSwish, kPrelu, kBinary, kGap, kMaxPool, kAvgPool, kReshape };
  enum class Bin { kAdd, kSub, kMul, kDiv, kMax, kMin };
  struct Op {
    Kind kind;
    int in0 = -1, in1 = -1, out = -1;  // in1 < 0 for a binary op with a constant side (cst)
    int kh = 1, kw = 1, sh = 1, sw = 1, dh = 1, dw = 1, pt = 0, pl = 0, pb = 0, pr = 0, groups = 1;
    std::vector<float> w, b;     // conv: [co][kh][kw][ci/g]; fc: [out][in]; prelu slope / binary constant
    std::vector<std::size_t> cdims;  // the constant's XNNPACK dims (prelu, binary)
    bool cst_first = false;      // binary: the constant is the first operand
    Bin bin = Bin::kAdd;
    float lo = -kInf, hi = kInf, alpha = 0;
  };
  int in_c = 0, in_h = 0, in_w = 0;
  std::vector<Value> values;
  std::vector<Op> ops;          // only those the output depends on
  std::vector<bool> used;       // by value: read or written by one of ops (the input and output included)
  int input = 0, output = -1;

  struct Runtime {
    xnn_runtime_t rt = nullptr;
    std::vector<float> in, out;
    ~Runtime() {
      if (rt) xnn_delete_runtime(rt);
    }
  };
  mutable std::mutex mu;
  mutable std::map<std::size_t, std::vector<std::unique_ptr<Runtime>>> idle;  // by batch size

  std::vector<std::size_t> dims(const Value& v, std::size_t n) const {
    if (v.rank == 2) return {n, std::size_t(v.c)};
    return {n, std::size_t(v.h), std::size_t(v.w), std::size_t(v.c)};
  }

  // Builds the XNNPACK subgraph for batches of n and makes a runtime from it.
  std::unique_ptr<Runtime> make(std::size_t n) const {
    xnn_subgraph_t sg = nullptr;
    check_status(xnn_create_subgraph(2, 0, &sg), "a subgraph");
    struct Del {
      xnn_subgraph_t s;
      ~Del() { xnn_delete_subgraph(s); }
    } del{sg};
    std::vector<std::uint32_t> id(values.size(), XNN_INVALID_VALUE_ID);
    for (std::size_t v = 0; v < values.size(); ++v) {
      if (!used[v]) continue;  // a value nothing that reaches the output reads or writes
      const auto d = dims(values[v], n);
      const bool in = int(v) == input, out = int(v) == output;
      check_status(xnn_define_tensor_value(sg, xnn_datatype_fp32, d.size(), d.data(), nullptr,
                                           in ? 0 : out ? 1 : XNN_INVALID_VALUE_ID,
                                           in ? XNN_VALUE_FLAG_EXTERNAL_INPUT : out ? XNN_VALUE_FLAG_EXTERNAL_OUTPUT : 0,
                                           &id[v]),
                   "a tensor");
    }
    auto constant = [&](const std::vector<float>& data, std::vector<std::size_t> d) {
      std::uint32_t c = XNN_INVALID_VALUE_ID;
      check_status(xnn_define_tensor_value(sg, xnn_datatype_fp32, d.size(), d.data(), data.data(), XNN_INVALID_VALUE_ID,
                                           0, &c),
                   "a constant");
      return c;
    };
    for (const Op& o : ops) {
      const std::uint32_t x = id[std::size_t(o.in0)], y = id[std::size_t(o.out)];
      switch (o.kind) {
        case Kind::kConv: {
          const Value& vi = values[std::size_t(o.in0)];
          const Value& vo = values[std::size_t(o.out)];
          const std::size_t gi = std::size_t(vi.c / o.groups), go = std::size_t(vo.c / o.groups);
          const std::uint32_t f = constant(o.w, {std::size_t(vo.c), std::size_t(o.kh), std::size_t(o.kw), gi});
          const std::uint32_t b = constant(o.b, {std::size_t(vo.c)});
          check_status(xnn_define_convolution_2d(sg, std::uint32_t(o.pt), std::uint32_t(o.pr), std::uint32_t(o.pb),
                                                 std::uint32_t(o.pl), std::uint32_t(o.kh), std::uint32_t(o.kw),
                                                 std::uint32_t(o.sh), std::uint32_t(o.sw), std::uint32_t(o.dh),
                                                 std::uint32_t(o.dw), std::uint32_t(o.groups), gi, go, o.lo, o.hi, x, f,
                                                 b, y, 0),
                       "a Conv");
          break;
        }
        case Kind::kFc: {
          const std::size_t K = std::size_t(values[std::size_t(o.in0)].c), N = std::size_t(values[std::size_t(o.out)].c);
          const std::uint32_t f = constant(o.w, {N, K}), b = constant(o.b, {N});
          check_status(xnn_define_fully_connected(sg, o.lo, o.hi, x, f, b, y, 0), "a Gemm");
          break;
        }
        case Kind::kClamp: check_status(xnn_define_clamp(sg, o.lo, o.hi, x, y, 0), "a Relu/Clip"); break;
        case Kind::kSigmoid: check_status(xnn_define_sigmoid(sg, x, y, 0), "a Sigmoid"); break;
        case Kind::kLeaky: check_status(xnn_define_leaky_relu(sg, o.alpha, x, y, 0), "a LeakyRelu"); break;
        case Kind::kHardSwish: check_status(xnn_define_hardswish(sg, x, y, 0), "a HardSwish"); break;
        case Kind::kPrelu: check_status(xnn_define_prelu(sg, x, constant(o.w, o.cdims), y, 0), "a PRelu"); break;
        case Kind::kBinary: {
          std::uint32_t a = x, b = o.in1 >= 0 ? id[std::size_t(o.in1)] : constant(o.w, o.cdims);
          if (o.cst_first) std::swap(a, b);
          xnn_status s = xnn_status_success;
          switch (o.bin) {
            case Bin::kAdd: s = xnn_define_add2(sg, -kInf, kInf, a, b, y, 0); break;
            case Bin::kSub: s = xnn_define_subtract(sg, -kInf, kInf, a, b, y, 0); break;
            case Bin::kMul: s = xnn_define_multiply2(sg, -kInf, kInf, a, b, y, 0); break;
            case Bin::kDiv: s = xnn_define_divide(sg, -kInf, kInf, a, b, y, 0); break;
            case Bin::kMax: s = xnn_define_maximum2(sg, a, b, y, 0); break;
            case Bin::kMin: s = xnn_define_minimum2(sg, a, b, y, 0); break;
          }
          check_status(s, "an element-wise op");
          break;
        }
        case Kind::kGap: check_status(xnn_define_global_average_pooling_2d(sg, -kInf, kInf, x, y, 0), "a GlobalAveragePool"); break;
        case Kind::kMaxPool:
          check_status(xnn_define_max_pooling_2d(sg, std::uint32_t(o.pt), std::uint32_t(o.pr), std::uint32_t(o.pb),
                                                 std::uint32_t(o.pl), std::uint32_t(o.kh), std::uint32_t(o.kw),
                                                 std::uint32_t(o.sh), std::uint32_t(o.sw), std::uint32_t(o.dh),
                                                 std::uint32_t(o.dw), -kInf, kInf, x, y, 0),
                       "a MaxPool");
          break;
        case Kind::kAvgPool:
          check_status(xnn_define_average_pooling_2d(sg, std::uint32_t(o.pt), std::uint32_t(o.pr), std::uint32_t(o.pb),
                                                     std::uint32_t(o.pl), std::uint32_t(o.kh), std::uint32_t(o.kw),
                                                     std::uint32_t(o.sh), std::uint32_t(o.sw), -kInf, kInf, x, y, 0),
                       "an AveragePool");
          break;
        case Kind::kReshape: {
          const auto d = dims(values[std::size_t(o.out)], n);
          check_status(xnn_define_static_reshape(sg, d.size(), d.data(), x, y, 0), "a Flatten/Reshape");
          break;
        }
      }
    }
    auto r = std::make_unique<Runtime>();
    check_status(xnn_create_runtime_v2(sg, nullptr, 0, &r->rt), "the graph (creating a runtime)");
    const std::size_t extra = XNN_EXTRA_BYTES / sizeof(float);
    r->in.assign(n * values[std::size_t(input)].size() + extra, 0.f);
    r->out.assign(n * values[std::size_t(output)].size() + extra, 0.f);
    const xnn_external_value ext[2] = {{0, r->in.data()}, {1, r->out.data()}};
    check_status(xnn_setup_runtime(r->rt, 2, ext), "the graph (setting up a runtime)");
    return r;
  }
};

XnnpackCnn::XnnpackCnn(std::unique_ptr<Graph> g) : g_(std::move(g)) {}
XnnpackCnn::~XnnpackCnn() = default;

std::size_t XnnpackCnn::output_size() const { return g_->values[std::size_t(g_->output)].size(); }

std::unique_ptr<XnnpackCnn> XnnpackCnn::load(const std::vector<char>& bytes, int channels, int height, int width,
                                             std::string* why) {
  using G = Graph;
  return onnx_graph::read_or_null(why, [&]() -> std::unique_ptr<XnnpackCnn> {
    if (!xnnpack_ready()) throw Unsupported("XNNPACK does not run on this CPU");
    onnx::ModelProto model;
    onnx_graph::parse_model(bytes, model);
    const onnx::GraphProto& graph = model.graph();
    for (const auto& op : model.opset_import())
      if (!op.domain().empty() && op.domain() != "ai.onnx") throw Unsupported("op domain '" + op.domain() + "'");

    std::map<std::string, Const> consts;
    for (const auto& t : graph.initializer()) consts[t.name()] = onnx_graph::read_tensor(t);

    auto g = std::make_unique<G>();
    g->in_c = channels, g->in_h = height, g->in_w = width;
    std::vector<const onnx::ValueInfoProto*> real_inputs;
    for (const auto& i : graph.input())
      if (!consts.count(i.name())) real_inputs.push_back(&i);
    if (real_inputs.size() != 1) throw Unsupported("the graph needs exactly one input");
    if (graph.output_size() != 1) throw Unsupported("the graph needs exactly one output");
    if (real_inputs[0]->type().has_tensor_type()) {
      const auto& tt = real_inputs[0]->type().tensor_type();
      if (tt.elem_type() != onnx::TensorProto::FLOAT) throw Unsupported("the input is not float32");
      if (tt.has_shape()) {
        const auto& s = tt.shape();
        if (s.dim_size() != 4) throw Unsupported("the input is not N x C x H x W");
        if (s.dim(1).has_dim_value() && s.dim(1).dim_value() != channels)
          throw Unsupported("the input has " + std::to_string(s.dim(1).dim_value()) + " channels, not " +
                            std::to_string(channels));
      }
    }
    std::int64_t declared_batch = 1;  // a fixed batch size in the input's shape
    if (real_inputs[0]->type().tensor_type().shape().dim_size() > 0 &&
        real_inputs[0]->type().tensor_type().shape().dim(0).has_dim_value())
      declared_batch = real_inputs[0]->type().tensor_type().shape().dim(0).dim_value();
    std::map<std::string, int> ids;
    G::Value in;
    in.c = channels, in.h = height, in.w = width;
    g->values.push_back(in);
    ids[real_inputs[0]->name()] = g->input = 0;

    // Uses of each name, for folding a BatchNormalization into its producer.
    std::map<std::string, int> uses;
    for (const auto& n : graph.node())
      for (const auto& i : n.input()) ++uses[i];
    for (const auto& o : graph.output()) ++uses[o.name()];
    std::vector<int> producer;  // op index of each value, -1 for the input
    producer.push_back(-1);
    std::vector<bool> aliased{false};  // a value that has a second name (Identity, ...)
    auto alias = [&](const std::string& name, int x) {
      if (ids.count(name) || consts.count(name)) throw Unsupported("value '" + name + "' is written twice");
      ids[name] = x;
      aliased[std::size_t(x)] = true;
    };

    auto value = [&](const std::string& name) -> int {
      auto it = ids.find(name);
      if (it == ids.end()) throw Unsupported("input '" + name + "' is not a computed value");
      return it->second;
    };
    auto cst = [&](const std::string& name) -> const Const* {
      auto it = consts.find(name);
      return it == consts.end() ? nullptr : &it->second;
    };
    auto fconst = [&](const std::string& name) -> const Const& {
      const Const* c = cst(name);
      if (!c || c->dtype != onnx::TensorProto::FLOAT) throw Unsupported("'" + name + "' is not a float initializer");
      return *c;
    };
    auto add_value = [&](const std::string& name, G::Value v) {
      if (ids.count(name) || consts.count(name)) throw Unsupported("value '" + name + "' is written twice");
      if (v.c < 1 || v.h < 1 || v.w < 1) throw Unsupported("an empty tensor '" + name + "'");
      if (std::size_t(v.c) * v.h * v.w > kMaxValue) throw Unsupported("a tensor of more than 2^26 values");
      g->values.push_back(v);
      producer.push_back(int(g->ops.size()));
      aliased.push_back(false);
      return ids[name] = int(g->values.size()) - 1;
    };
    auto push = [&](G::Op&& o, const std::string& out, G::Value v) {
      o.out = add_value(out, v);
      g->ops.push_back(std::move(o));
    };
    auto define_const = [&](const std::string& name, Const c) {
      if (ids.count(name) || consts.count(name)) throw Unsupported("value '" + name + "' is written twice");
      consts[name] = std::move(c);
    };
    auto small = [](std::int64_t v) { return int(std::clamp<std::int64_t>(v, -1, 1 << 20)); };
    auto in_range = [](int v, int lo, int hi) { return v >= lo && v <= hi; };
    // Kernel, strides, dilations and pads of a Conv or a pooling op (kernel from the weight when known).
    auto window = [&](const onnx::NodeProto& n, G::Op& o, int kh, int kw, const G::Value& v) {
      if (const auto k = ints(n, "kernel_shape"); !k.empty()) {
        if (k.size() != 2 || (kh > 0 && (k[0] != kh || k[1] != kw))) throw Unsupported(n.op_type() + " kernel_shape");
        kh = small(k[0]), kw = small(k[1]);
      }
      if (kh <= 0) throw Unsupported(n.op_type() + " without kernel_shape");
      o.kh = kh, o.kw = kw;
      if (const auto s = ints(n, "strides"); !s.empty()) {
        if (s.size() != 2) throw Unsupported(n.op_type() + " strides");
        o.sh = small(s[0]), o.sw = small(s[1]);
      }
      if (const auto d = ints(n, "dilations"); !d.empty()) {
        if (d.size() != 2) throw Unsupported(n.op_type() + " dilations");
        o.dh = small(d[0]), o.dw = small(d[1]);
      }
      const std::string ap = onnx_graph::sattr(n, "auto_pad", "");
      if (!ap.empty() && ap != "NOTSET" && ap != "VALID") throw Unsupported(n.op_type() + " auto_pad " + ap);
      if (const auto p = ints(n, "pads"); !p.empty() && ap != "VALID") {
        if (p.size() != 4) throw Unsupported(n.op_type() + " pads");
        o.pt = small(p[0]), o.pl = small(p[1]), o.pb = small(p[2]), o.pr = small(p[3]);
      }
      if (!in_range(o.kh, 1, 1024) || !in_range(o.kw, 1, 1024) || !in_range(o.sh, 1, 1024) || !in_range(o.sw, 1, 1024) ||
          !in_range(o.dh, 1, 1024) || !in_range(o.dw, 1, 1024) || !in_range(o.pt, 0, 1024) || !in_range(o.pl, 0, 1024) ||
          !in_range(o.pb, 0, 1024) || !in_range(o.pr, 0, 1024))
        throw Unsupported(n.op_type() + " geometry");
      G::Value r = v;
      const std::int64_t eh = std::int64_t(o.dh) * (o.kh - 1) + 1, ew = std::int64_t(o.dw) * (o.kw - 1) + 1;
      const std::int64_t hh = std::int64_t(v.h) + o.pt + o.pb - eh, ww = std::int64_t(v.w) + o.pl + o.pr - ew;
      if (hh < 0 || ww < 0) throw Unsupported(n.op_type() + " output is empty");
      r.h = int(hh / o.sh + 1), r.w = int(ww / o.sw + 1);
      if (iattr(n, "ceil_mode", 0) != 0 && (hh % o.sh != 0 || ww % o.sw != 0)) throw Unsupported(n.op_type() + " ceil_mode");
      return r;
    };
    // Scales output row r of the last op (a Conv or Gemm whose output is `x`) by k[r] and adds c[r].
    auto fold_into_producer = [&](int x, const std::string& name, const std::vector<double>& k,
                                  const std::vector<double>& c) {
      const int p = producer[std::size_t(x)];
      if (p < 0 || uses[name] != 1 || aliased[std::size_t(x)]) return false;
      G::Op& o = g->ops[std::size_t(p)];
      if ((o.kind != G::Kind::kConv && o.kind != G::Kind::kFc) || o.lo != -kInf || o.hi != kInf) return false;
      const std::size_t rows = k.size(), per = o.w.size() / rows;
      for (std::size_t r = 0; r < rows; ++r) {
        for (std::size_t j = 0; j < per; ++j) o.w[r * per + j] = float(o.w[r * per + j] * k[r]);
        o.b[r] = float(o.b[r] * k[r] + c[r]);
      }
      return true;
    };
    // A constant operand of an element-wise op against value v, as XNNPACK dims and data (NHWC for 4-D).
    auto broadcast_const = [&](const Const& c, const G::Value& v, G::Op& o) {
      if (c.dtype != onnx::TensorProto::FLOAT) throw Unsupported("an element-wise op with a non-float constant");
      std::vector<std::int64_t> d = c.dims;
      if (int(d.size()) > v.rank) throw Unsupported("an element-wise op with a constant of higher rank");
      while (int(d.size()) < v.rank) d.insert(d.begin(), 1);
      const std::vector<std::int64_t> full =
          v.rank == 4 ? std::vector<std::int64_t>{1, v.c, v.h, v.w} : std::vector<std::int64_t>{1, v.c};
      for (std::size_t i = 0; i < d.size(); ++i)
        if (d[i] != 1 && d[i] != full[i]) throw Unsupported("an element-wise op that broadcasts the computed side");
      if (v.rank == 2) {
        o.cdims = {std::size_t(d[0]), std::size_t(d[1])};
        o.w = c.f;
        return;
      }
      const std::size_t C = std::size_t(d[1]), H = std::size_t(d[2]), W = std::size_t(d[3]);
      o.cdims = {std::size_t(d[0]), H, W, C};
      o.w.resize(C * H * W);
      for (std::size_t ch = 0; ch < C; ++ch)
        for (std::size_t p = 0; p < H * W; ++p) o.w[p * C + ch] = c.f[ch * H * W + p];
    };

    for (const auto& n : graph.node()) {
      const std::string& op = n.op_type();
      onnx_graph::check_domain(n);
      if (n.output_size() < 1) throw Unsupported(op + " without an output");
      const std::string& out = n.output(0);
      auto nin = [&](int lo, int hi) {
        if (n.input_size() < lo || n.input_size() > hi)
          throw Unsupported(op + " needs " + std::to_string(lo) + (hi > lo ? ".." + std::to_string(hi) : "") + " inputs");
      };
      if (op != "Dropout" && n.output_size() != 1) throw Unsupported(op + " with " + std::to_string(n.output_size()) + " outputs");
      if (op == "Constant") {
        const auto* a = attr(n, "value");
        if (!a || !a->has_t()) throw Unsupported("Constant without a tensor value");
        define_const(out, onnx_graph::read_tensor(a->t()));
        continue;
      }
      // Shape arithmetic on constants (torch's x.view(x.size(0), -1)): Shape -> Gather -> Unsqueeze -> Concat -> Reshape.
      if (op == "Shape") {
        nin(1, 1);
        const G::Value& v = g->values[std::size_t(value(n.input(0)))];
        Const c;
        c.dtype = onnx::TensorProto::INT64;
        c.i = v.rank == 4 ? std::vector<std::int64_t>{kBatch, v.c, v.h, v.w} : std::vector<std::int64_t>{kBatch, v.c};
        c.dims = {std::int64_t(c.i.size())};
        define_const(out, std::move(c));
        continue;
      }
      if (op == "Gather" || op == "Unsqueeze" || op == "Concat") {
        auto int_const = [&](const std::string& name) -> const Const& {
          const Const* c = cst(name);
          if (!c || c->dtype != onnx::TensorProto::INT64 || c->dims.size() > 1)
            throw Unsupported(op + " of anything but a constant shape");
          return *c;
        };
        Const c;
        c.dtype = onnx::TensorProto::INT64;
        if (op == "Gather") {
          nin(2, 2);
          if (iattr(n, "axis", 0) != 0) throw Unsupported("Gather on another axis than 0");
          const Const &d = int_const(n.input(0)), &ix = int_const(n.input(1));
          for (std::int64_t k : ix.i) {
            if (k < 0) k += std::int64_t(d.i.size());
            if (k < 0 || k >= std::int64_t(d.i.size())) throw Unsupported("Gather index out of range");
            c.i.push_back(d.i[std::size_t(k)]);
          }
          c.dims = ix.dims;
        } else if (op == "Unsqueeze") {
          nin(1, 2);
          const Const& d = int_const(n.input(0));
          if (!d.dims.empty()) throw Unsupported("Unsqueeze of anything but a scalar shape");
          c.i = d.i, c.dims = {std::int64_t(c.i.size())};
        } else {
          nin(1, 64);
          if (iattr(n, "axis", 0) != 0) throw Unsupported("Concat on another axis than 0");
          for (const auto& i : n.input()) {
            const Const& d = int_const(i);
            if (d.dims.size() != 1) throw Unsupported("Concat of a scalar shape");
            c.i.insert(c.i.end(), d.i.begin(), d.i.end());
          }
          c.dims = {std::int64_t(c.i.size())};
        }
        define_const(out, std::move(c));
        continue;
      }
      if (op == "Identity" || op == "Dropout") {
        nin(1, 3);
        for (int k = 1; k < n.output_size(); ++k)
          if (uses[n.output(k)] > 0) throw Unsupported("Dropout's mask is used");
        alias(out, value(n.input(0)));
        continue;
      }
      G::Op o;
      if (op == "Relu" || op == "Clip") {
        nin(1, 3);
        o.kind = G::Kind::kClamp, o.in0 = value(n.input(0));
        if (op == "Relu") {
          o.lo = 0;
        } else {
          o.lo = fattr(n, "min", -kInf), o.hi = fattr(n, "max", kInf);
          for (int k = 1; k < n.input_size(); ++k) {
            if (n.input(k).empty()) continue;
            const Const& c = fconst(n.input(k));
            if (c.f.size() != 1) throw Unsupported("Clip bound that is not a scalar");
            (k == 1 ? o.lo : o.hi) = c.f[0];
          }
          if (!(o.lo <= o.hi)) throw Unsupported("Clip with min > max");
        }
        push(std::move(o), out, g->values[std::size_t(o.in0)]);
      } else if (op == "Sigmoid" || op == "HardSwish" || op == "LeakyRelu") {
        nin(1, 1);
        o.kind = op == "Sigmoid" ? G::Kind::kSigmoid : op == "HardSwish" ? G::Kind::kHardSwish : G::Kind::kLeaky;
        o.in0 = value(n.input(0));
        o.alpha = fattr(n, "alpha", 0.01f);
        if (!std::isfinite(o.alpha)) throw Unsupported("LeakyRelu alpha");
        push(std::move(o), out, g->values[std::size_t(o.in0)]);
      } else if (op == "PRelu") {
        nin(2, 2);
        o.kind = G::Kind::kPrelu, o.in0 = value(n.input(0));
        const G::Value v = g->values[std::size_t(o.in0)];
        const Const& s = fconst(n.input(1));
        if (s.count() != std::size_t(v.c)) throw Unsupported("PRelu slope that is not one per channel");
        o.w = s.f, o.cdims = {std::size_t(v.c)};
        push(std::move(o), out, v);
      } else if (op == "Add" || op == "Sub" || op == "Mul" || op == "Div" || op == "Max" || op == "Min") {
        nin(2, 2);
        o.kind = G::Kind::kBinary;
        o.bin = op == "Add" ? G::Bin::kAdd : op == "Sub" ? G::Bin::kSub : op == "Mul" ? G::Bin::kMul
              : op == "Div" ? G::Bin::kDiv : op == "Max" ? G::Bin::kMax : G::Bin::kMin;
        const Const* c0 = cst(n.input(0));
        const Const* c1 = cst(n.input(1));
        if (c0 && c1) throw Unsupported(op + " of two constants");
        G::Value v;
        if (c0 || c1) {
          o.in0 = value(n.input(c0 ? 1 : 0));
          o.cst_first = c0 != nullptr;
          v = g->values[std::size_t(o.in0)];
          broadcast_const(c0 ? *c0 : *c1, v, o);
        } else {
          o.in0 = value(n.input(0)), o.in1 = value(n.input(1));
          const G::Value &a = g->values[std::size_t(o.in0)], &b = g->values[std::size_t(o.in1)];
          if (a.rank != b.rank) throw Unsupported(op + " of tensors of different ranks");
          auto one = [](int x, int y) { return x == y || x == 1 || y == 1; };
          if (!one(a.c, b.c) || !one(a.h, b.h) || !one(a.w, b.w)) throw Unsupported(op + " of shapes that do not broadcast");
          v = a;
          v.c = std::max(a.c, b.c), v.h = std::max(a.h, b.h), v.w = std::max(a.w, b.w);
        }
        push(std::move(o), out, v);
      } else if (op == "BatchNormalization") {
        nin(5, 5);
        if (iattr(n, "training_mode", 0) != 0) throw Unsupported("BatchNormalization in training mode");
        const int x = value(n.input(0));
        const G::Value v = g->values[std::size_t(x)];
        const Const &sc = fconst(n.input(1)), &bi = fconst(n.input(2)), &mu = fconst(n.input(3)), &var = fconst(n.input(4));
        for (const Const* t : {&sc, &bi, &mu, &var})
          if (t->count() != std::size_t(v.c)) throw Unsupported("BatchNormalization parameter of the wrong size");
        const double eps = fattr(n, "epsilon", 1e-5f);
        std::vector<double> k(std::size_t(v.c)), c(std::size_t(v.c));
        for (std::size_t ch = 0; ch < k.size(); ++ch) {
          k[ch] = double(sc.f[ch]) / std::sqrt(double(var.f[ch]) + eps);
          c[ch] = double(bi.f[ch]) - double(mu.f[ch]) * k[ch];
        }
        if (fold_into_producer(x, n.input(0), k, c)) {
          ids.erase(n.input(0));  // its only use was this
          alias(out, x);
          aliased[std::size_t(x)] = false;
          continue;
        }
        // Otherwise x * k + c, per channel (a depthwise 1 x 1 convolution on a 4-D tensor).
        if (v.rank == 4) {
          o.kind = G::Kind::kConv, o.in0 = x, o.groups = v.c;
          o.w.assign(k.begin(), k.end()), o.b.assign(c.begin(), c.end());
          push(std::move(o), out, v);
        } else {
          o.kind = G::Kind::kFc, o.in0 = x;  // a diagonal matrix: BatchNorm1d is small
          o.w.assign(std::size_t(v.c) * v.c, 0.f), o.b.assign(c.begin(), c.end());
          for (std::size_t ch = 0; ch < k.size(); ++ch) o.w[ch * k.size() + ch] = float(k[ch]);
          push(std::move(o), out, v);
        }
      } else if (op == "Conv") {
        nin(2, 3);
        o.kind = G::Kind::kConv, o.in0 = value(n.input(0));
        const G::Value v = g->values[std::size_t(o.in0)];
        if (v.rank != 4) throw Unsupported("Conv of a flat tensor");
        const Const& w = fconst(n.input(1));
        if (w.dims.size() != 4) throw Unsupported("Conv that is not 2-D");
        const std::int64_t groups = iattr(n, "group", 1);
        if (groups < 1 || groups > v.c || v.c % groups != 0) throw Unsupported("Conv group");
        o.groups = int(groups);
        const int co = int(w.dims[0]), gi = int(w.dims[1]), kh = int(w.dims[2]), kw = int(w.dims[3]);
        if (std::int64_t(gi) * groups != v.c) throw Unsupported("Conv weight does not match its input channels");
        if (co < 1 || co % o.groups != 0) throw Unsupported("Conv output channels are not a multiple of its groups");
        G::Value r = window(n, o, kh, kw, v);
        r.c = co;
        o.w.resize(w.f.size());
        for (int a = 0; a < co; ++a)
          for (int b = 0; b < gi; ++b)
            for (int y = 0; y < kh; ++y)
              for (int z = 0; z < kw; ++z)
                o.w[((std::size_t(a) * kh + y) * kw + z) * gi + b] = w.f[((std::size_t(a) * gi + b) * kh + y) * kw + z];
        o.b.assign(std::size_t(co), 0.f);
        if (n.input_size() == 3 && !n.input(2).empty()) {
          const Const& b = fconst(n.input(2));
          if (b.count() != std::size_t(co)) throw Unsupported("Conv bias of the wrong size");
          o.b = b.f;
        }
        push(std::move(o), out, r);
      } else if (op == "MaxPool" || op == "AveragePool") {
        nin(1, 1);
        if (n.output_size() != 1) throw Unsupported(op + " with indices");
        if (iattr(n, "storage_order", 0) != 0) throw Unsupported("MaxPool storage_order");
        o.kind = op == "MaxPool" ? G::Kind::kMaxPool : G::Kind::kAvgPool, o.in0 = value(n.input(0));
        const G::Value v = g->values[std::size_t(o.in0)];
        if (v.rank != 4) throw Unsupported(op + " of a flat tensor");
        const G::Value r = window(n, o, -1, -1, v);
        if (o.kind == G::Kind::kAvgPool && (o.dh != 1 || o.dw != 1)) throw Unsupported("dilated AveragePool");
        if (o.kind == G::Kind::kAvgPool && iattr(n, "count_include_pad", 0) != 0 && (o.pt || o.pl || o.pb || o.pr))
          throw Unsupported("AveragePool with count_include_pad");
        if (o.kh * o.kw == 1 && o.sh == 1 && o.sw == 1 && !(o.pt || o.pl || o.pb || o.pr)) {  // the identity
          alias(out, o.in0);
          continue;
        }
        push(std::move(o), out, r);
      } else if (op == "GlobalAveragePool" || op == "GlobalMaxPool") {
        nin(1, 1);
        o.in0 = value(n.input(0));
        G::Value v = g->values[std::size_t(o.in0)];
        if (v.rank != 4) throw Unsupported(op + " of a flat tensor");
        if (op == "GlobalAveragePool") {
          o.kind = G::Kind::kGap;
        } else {
          if (v.h * v.w == 1) {
            alias(out, o.in0);
            continue;
          }
          o.kind = G::Kind::kMaxPool, o.kh = v.h, o.kw = v.w, o.sh = v.h, o.sw = v.w;
        }
        v.h = v.w = 1;
        push(std::move(o), out, v);
      } else if (op == "Flatten" || op == "Reshape" || op == "Squeeze") {
        nin(1, 2);
        o.kind = G::Kind::kReshape, o.in0 = value(n.input(0));
        G::Value v = g->values[std::size_t(o.in0)];
        if (op == "Flatten" && iattr(n, "axis", 1) != 1) throw Unsupported("Flatten with axis != 1");
        if (op == "Reshape") {
          const Const* s = n.input_size() == 2 ? cst(n.input(1)) : nullptr;
          if (!s || s->dtype != onnx::TensorProto::INT64 || s->i.size() != 2) throw Unsupported("Reshape to anything but N x C");
          const std::int64_t flat = std::int64_t(v.c) * v.h * v.w;
          if (s->i[1] != -1 && s->i[1] != flat) throw Unsupported("Reshape to anything but N x C");
          const bool batch = s->i[0] == kBatch || s->i[0] == 0 || s->i[0] == declared_batch || (s->i[0] == -1 && s->i[1] != -1);
          if (!batch) throw Unsupported("Reshape to anything but N x C");
        }
        if (op == "Squeeze") {
          auto ax = ints(n, "axes");
          if (n.input_size() == 2) {
            const Const* s = cst(n.input(1));
            if (!s || s->dtype != onnx::TensorProto::INT64) throw Unsupported("Squeeze with computed axes");
            ax = s->i;
          }
          std::sort(ax.begin(), ax.end());
          if (ax != std::vector<std::int64_t>{2, 3} && ax != std::vector<std::int64_t>{-2, -1})
            throw Unsupported("Squeeze of other axes than 2 and 3");
        }
        if (v.rank == 4 && v.h * v.w != 1) throw Unsupported(op + " of a map larger than 1 x 1 (its order is NCHW)");
        if (v.rank == 2) {  // already flat
          alias(out, o.in0);
          continue;
        }
        v.rank = 2, v.h = v.w = 1;
        push(std::move(o), out, v);
      } else if (op == "Gemm" || op == "MatMul") {
        nin(2, op == "Gemm" ? 3 : 2);
        if (iattr(n, "transA", 0) != 0) throw Unsupported("Gemm with transA");
        o.kind = G::Kind::kFc, o.in0 = value(n.input(0));
        G::Value v = g->values[std::size_t(o.in0)];
        if (v.rank != 2) throw Unsupported(op + " of a 4-D tensor");
        const Const& b = fconst(n.input(1));
        if (b.dims.size() != 2) throw Unsupported(op + " weight is not 2-D");
        const bool tb = iattr(n, "transB", 0) != 0;
        const int K = int(tb ? b.dims[1] : b.dims[0]), N = int(tb ? b.dims[0] : b.dims[1]);
        if (K != v.c) throw Unsupported(op + " weight does not match its input");
        if (N < 1) throw Unsupported(op + " with no output");
        const float alpha = fattr(n, "alpha", 1.f), beta = fattr(n, "beta", 1.f);
        o.w.resize(std::size_t(K) * N);
        for (int r = 0; r < N; ++r)
          for (int k = 0; k < K; ++k)
            o.w[std::size_t(r) * K + k] = alpha * (tb ? b.f[std::size_t(r) * K + k] : b.f[std::size_t(k) * N + r]);
        o.b.assign(std::size_t(N), 0.f);
        if (n.input_size() == 3 && !n.input(2).empty()) {
          const Const& c = fconst(n.input(2));
          if (c.count() == std::size_t(N))
            for (int r = 0; r < N; ++r) o.b[std::size_t(r)] = beta * c.f[std::size_t(r)];
          else if (c.count() == 1)
            for (int r = 0; r < N; ++r) o.b[std::size_t(r)] = beta * c.f[0];
          else
            throw Unsupported("Gemm bias of the wrong size");
        }
        v.c = N;
        push(std::move(o), out, v);
      } else {
        throw Unsupported("op " + op);
      }
    }
    g->output = value(graph.output(0).name());
    if (g->output == g->input) throw Unsupported("the output is the input");
    // Only what the output depends on is built: XNNPACK leaves the result of a node that reaches no output
    // without a shape and aborts on its own assertion (a dead MaxPool did, found by native_cnn_fuzz).
    {
      std::vector<bool> live(g->values.size(), false);
      live[std::size_t(g->output)] = live[std::size_t(g->input)] = true;
      std::vector<G::Op> kept;
      for (auto it = g->ops.rbegin(); it != g->ops.rend(); ++it) {
        if (!live[std::size_t(it->out)]) continue;
        live[std::size_t(it->in0)] = true;
        if (it->in1 >= 0) live[std::size_t(it->in1)] = true;
        kept.push_back(std::move(*it));
      }
      std::reverse(kept.begin(), kept.end());
      g->ops = std::move(kept);
      g->used = std::move(live);
    }
    std::size_t total = 0;
    for (const auto& v : g->values) total += v.size();
    if (total > kMaxTotal) throw Unsupported("the activations of one crop exceed 2^27 values");
    // XNNPACK's kernels may read up to XNN_EXTRA_BYTES past a tensor, constants included.
    for (G::Op& o : g->ops) {
      o.w.resize(o.w.size() + XNN_EXTRA_BYTES / sizeof(float), 0.f);
      o.b.resize(o.b.size() + XNN_EXTRA_BYTES / sizeof(float), 0.f);
    }
    // XNNPACK checks the shapes of every node here; a runtime for one crop is kept.
    auto first = g->make(1);
    g->idle[1].push_back(std::move(first));
    return std::unique_ptr<XnnpackCnn>(new XnnpackCnn(std::move(g)));
  });
}

void XnnpackCnn::forward(const float* nchw, std::size_t n, float* out) const {
  const Graph& g = *g_;
  if (n == 0) return;
  std::unique_ptr<Graph::Runtime> r;
  {
    std::lock_guard lk(g.mu);
    auto& free = g.idle[n];
    if (!free.empty()) r = std::move(free.back()), free.pop_back();
  }
  if (!r) {
    try {
      r = g.make(n);
    } catch (const Unsupported& e) {
      throw std::runtime_error(std::string("XNNPACK: ") + e.what());
    }
  }
  struct Back {  // the runtime goes back to the pool however this returns
    const Graph& g;
    std::size_t n;
    std::unique_ptr<Graph::Runtime>& r;
    ~Back() {
      std::lock_guard lk(g.mu);
      g.idle[n].push_back(std::move(r));
    }
  } back{g, n, r};
  const Graph::Value& vi = g.values[std::size_t(g.input)];
  const std::size_t plane = std::size_t(vi.h) * vi.w, C = std::size_t(vi.c), per = plane * C;
  for (std::size_t i = 0; i < n; ++i) {  // CHW -> HWC
    const float* src = nchw + i * per;
    float* dst = r->in.data() + i * per;
    for (std::size_t c = 0; c < C; ++c)
      for (std::size_t p = 0; p < plane; ++p) dst[p * C + c] = src[c * plane + p];
  }
  if (xnn_invoke_runtime(r->rt) != xnn_status_success) throw std::runtime_error("XNNPACK: running the graph failed");
  const Graph::Value& vo = g.values[std::size_t(g.output)];
  const std::size_t op = std::size_t(vo.h) * vo.w, oc = std::size_t(vo.c), oper = op * oc;
  if (vo.rank == 2 || op == 1) {
    std::memcpy(out, r->out.data(), n * oper * sizeof(float));
    return;
  }
  for (std::size_t i = 0; i < n; ++i)  // HWC -> CHW
    for (std::size_t c = 0; c < oc; ++c)
      for (std::size_t p = 0; p < op; ++p) out[i * oper + c * op + p] = r->out[i * oper + p * oc + c];
}

}  // namespace cuetrack
