#include "pipeline/nn/native_cnn.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>

#include <onnx/onnx_pb.h>

#include "pipeline/nn/isa.h"
#include "pipeline/nn/onnx_graph.h"

#if defined(__x86_64__) && defined(__GNUC__)
#define CUETRACK_NATIVE_CNN_X86 1
#include <immintrin.h>
#endif

namespace cuetrack {
namespace {

// Any graph the engine does not run throws Unsupported (caught by load()).
using onnx_graph::attr;
using onnx_graph::iattr;
using onnx_graph::Tensor;
using onnx_graph::Unsupported;

// ---------------------------------------------------------------- kernels
constexpr int kPad = 16;  // channel padding of activations (a multiple of every vector width used)
int padc(int c) { return (c + kPad - 1) / kPad * kPad; }

// A direct convolution, channel-last: in (Hi x Wi x cs_in, Ci used), out (Ho x Wo x cs_out),
// w packed as [ky][kx][ci][cs_out], bias (cs_out). Padded output channels have zero
// weights and bias, so they come out as 0.
struct ConvJob {
  const float* in;
  float* out;
  const float* w;
  const float* bias;
  const float* zeros;  // >= Ci zeros: the input row of a position in the padding
  const float* residual;  // or null: added to the output (same layout) before the ReLU
  int hi, wi, ci, cs_in;
  int ho, wo, cs_out;
  int kh, kw, sh, sw, pt, pl;
  bool relu;
};

void conv_portable(const ConvJob& j) {
  for (int oy = 0; oy < j.ho; ++oy)
    for (int ox = 0; ox < j.wo; ++ox) {
      float* o = j.out + (std::size_t(oy) * j.wo + ox) * j.cs_out;
      for (int co = 0; co < j.cs_out; ++co) o[co] = j.bias[co];
      for (int ky = 0; ky < j.kh; ++ky) {
        const int iy = oy * j.sh - j.pt + ky;
        if (iy < 0 || iy >= j.hi) continue;
        for (int kx = 0; kx < j.kw; ++kx) {
          const int ix = ox * j.sw - j.pl + kx;
          if (ix < 0 || ix >= j.wi) continue;
          const float* x = j.in + (std::size_t(iy) * j.wi + ix) * j.cs_in;
          const float* wk = j.w + std::size_t(ky * j.kw + kx) * j.ci * j.cs_out;
          for (int ci = 0; ci < j.ci; ++ci) {
            const float xv = x[ci];
            const float* wr = wk + std::size_t(ci) * j.cs_out;
            for (int co = 0; co < j.cs_out; ++co) o[co] += xv * wr[co];
          }
        }
      }
      if (j.residual) {
        const float* r = j.residual + (std::size_t(oy) * j.wo + ox) * j.cs_out;
        for (int co = 0; co < j.cs_out; ++co) o[co] += r[co];
      }
      if (j.relu)
        for (int co = 0; co < j.cs_out; ++co) o[co] = std::max(o[co], 0.f);
    }
}

#ifdef CUETRACK_NATIVE_CNN_X86
// One tile: NP consecutive output positions (in y, x order, across rows) x CB vectors of
// output channels, in registers over the whole kernel window. VT/LANES/... are the ISA's
// vector ops.
#define CUETRACK_CONV_KERNEL(SUFFIX, TGT, VT, LANES, VLOAD, VSTORE, VSET1, VFMA, VMAX, VZERO, VADD)             \
  template <int NP, int CB>                                                                                     \
  __attribute__((target(TGT), always_inline)) inline void tile_##SUFFIX(const ConvJob& j, int p0, int co0) {   \
    VT acc[NP][CB];                                                                                             \
    int oy[NP], ox[NP];                                                                                         \
    _Pragma("GCC unroll 16") for (int p = 0; p < NP; ++p) {                                                     \
      oy[p] = (p0 + p) / j.wo, ox[p] = (p0 + p) % j.wo;                                                         \
      _Pragma("GCC unroll 4") for (int c = 0; c < CB; ++c) acc[p][c] = VLOAD(j.bias + co0 + c * LANES);        \
    }                                                                                                           \
    for (int ky = 0; ky < j.kh; ++ky)                                                                           \
      for (int kx = 0; kx < j.kw; ++kx) {                                                                       \
        const float* xp[NP];                                                                                    \
        _Pragma("GCC unroll 16") for (int p = 0; p < NP; ++p) {                                                 \
          const int iy = oy[p] * j.sh - j.pt + ky, ix = ox[p] * j.sw - j.pl + kx;                               \
          xp[p] = (iy < 0 || iy >= j.hi || ix < 0 || ix >= j.wi)                                                \
                      ? j.zeros                                                                                 \
                      : j.in + (std::size_t(iy) * j.wi + std::size_t(ix)) * j.cs_in;                            \
        }                                                                                                       \
        const float* wk = j.w + std::size_t(ky * j.kw + kx) * j.ci * j.cs_out + co0;                           \
        for (int ci = 0; ci < j.ci; ++ci) {                                                                     \
          VT wv[CB];                                                                                            \
          _Pragma("GCC unroll 4") for (int c = 0; c < CB; ++c) wv[c] = VLOAD(wk + c * LANES);                  \
          wk += j.cs_out;                                                                                       \
          _Pragma("GCC unroll 16") for (int p = 0; p < NP; ++p) {                                               \
            const VT xb = VSET1(xp[p][ci]);                                                                     \
            _Pragma("GCC unroll 4") for (int c = 0; c < CB; ++c) acc[p][c] = VFMA(xb, wv[c], acc[p][c]);       \
          }                                                                                                     \
        }                                                                                                       \
      }                                                                                                         \
    const VT z = VZERO();                                                                                       \
    _Pragma("GCC unroll 16") for (int p = 0; p < NP; ++p) {                                                     \
      const std::size_t at = std::size_t(p0 + p) * j.cs_out + co0;                                              \
      _Pragma("GCC unroll 4") for (int c = 0; c < CB; ++c) {                                                    \
        VT v = acc[p][c];                                                                                       \
        if (j.residual) v = VADD(v, VLOAD(j.residual + at + c * LANES));                                        \
        VSTORE(j.out + at + c * LANES, j.relu ? VMAX(v, z) : v);                                                \
      }                                                                                                         \
    }                                                                                                           \
  }                                                                                                             \
  /* np (1..NP) output positions from p0, in one tile of NP or fewer */                                        \
  template <int CB, int NP>                                                                                     \
  __attribute__((target(TGT), always_inline)) inline void tiles_##SUFFIX(const ConvJob& j, int p0, int np,     \
                                                                        int co0) {                           \
    if (np == NP) return tile_##SUFFIX<NP, CB>(j, p0, co0);                                                     \
    if constexpr (NP > 1) tiles_##SUFFIX<CB, NP - 1>(j, p0, np, co0);                                           \
  }                                                                                                             \
  /* output positions (flattened y, x) in tiles of NP x CB vectors of output channels */                       \
  template <int CB, int NP>                                                                                     \
  __attribute__((target(TGT))) void run_##SUFFIX(const ConvJob& j) {                                           \
    const int n = j.ho * j.wo;                                                                                  \
    for (int co0 = 0; co0 < j.cs_out; co0 += CB * LANES)                                                        \
      for (int p0 = 0; p0 < n; p0 += NP) tiles_##SUFFIX<CB, NP>(j, p0, std::min(NP, n - p0), co0);             \
  }                                                                                                             \
  __attribute__((target(TGT))) void conv_##SUFFIX(const ConvJob& j) {                                          \
    /* accumulators NP x CB: 24 of the 32 (AVX-512) or 12 of the 16 (AVX2) vector registers */                 \
    if (LANES == 16 && j.cs_out % (4 * LANES) == 0) return run_##SUFFIX<4, 6>(j);                               \
    if (j.cs_out % (2 * LANES) == 0) return run_##SUFFIX<2, (LANES == 16 ? 12 : 6)>(j);                         \
    return run_##SUFFIX<1, (LANES == 16 ? 16 : 8)>(j);                                                          \
  }

// max through the zero-masked form: GCC 12 warns (falsely) about _mm512_max_ps's undefined pass-through.
__attribute__((target("avx512f"), always_inline)) inline __m512 max512(__m512 a, __m512 b) {
  return _mm512_maskz_max_ps(__mmask16(0xffff), a, b);
}
CUETRACK_CONV_KERNEL(avx512, "avx512f", __m512, 16, _mm512_loadu_ps, _mm512_storeu_ps, _mm512_set1_ps,
                     _mm512_fmadd_ps, max512, _mm512_setzero_ps, _mm512_add_ps)
CUETRACK_CONV_KERNEL(avx2, "avx2,fma", __m256, 8, _mm256_loadu_ps, _mm256_storeu_ps, _mm256_set1_ps,
                     _mm256_fmadd_ps, _mm256_max_ps, _mm256_setzero_ps, _mm256_add_ps)
#undef CUETRACK_CONV_KERNEL
#endif

void conv(const ConvJob& j) {
#ifdef CUETRACK_NATIVE_CNN_X86
  switch (kernel_isa()) {
    case 2: return conv_avx512(j);
    case 1: return conv_avx2(j);
    default: break;
  }
#endif
  conv_portable(j);
}

// Element-wise steps (the values never overlap: every value has its own region).
void affine(const float* __restrict x, const float* __restrict k, const float* __restrict b, std::size_t cs,
            std::size_t n, bool relu, float* __restrict y) {
  for (std::size_t p = 0; p < n; p += cs)
    for (std::size_t c = 0; c < cs; ++c) {
      const float r = x[p + c] * k[c] + b[c];
      y[p + c] = relu && r < 0.f ? 0.f : r;
    }
}
void add_relu(const float* __restrict a, const float* __restrict b, std::size_t n, bool relu, float* __restrict y) {
  for (std::size_t i = 0; i < n; ++i) {
    const float r = b ? a[i] + b[i] : a[i];
    y[i] = relu && r < 0.f ? 0.f : r;
  }
}

}  // namespace

// ---------------------------------------------------------------- the graph
struct NativeCnn::Graph {
  // A value: C x H x W stored H x W x cs (cs = padc(C)), or a flat vector of
  // `c` floats (h = w = 1, cs = c) after Flatten / Gemm.
  struct Value {
    int c = 0, h = 1, w = 1, cs = 0;
    bool flat = false;
    std::size_t offset = 0;
    std::size_t size() const { return std::size_t(h) * w * cs; }
  };
  enum class Op { kAffine, kConv, kRelu, kAdd, kGap, kFlatten };  // Gemm runs as a 1 x 1 Conv
  struct Step {
    Op op;
    int in0 = -1, in1 = -1, out = -1;
    int residual = -1;  // conv: a following Add of this value, fused
    bool relu = false;  // a following Relu, fused
    std::vector<float> w, b;  // conv: packed weights and bias; affine: scale, shift; gemm: N x K, N
    int kh = 0, kw = 0, sh = 1, sw = 1, pt = 0, pl = 0;
  };
  std::vector<Value> values;
  std::vector<Step> steps;
  int input = -1, output = -1;
  int in_c = 0, in_h = 0, in_w = 0;
  std::size_t scratch = 0;
  std::vector<float> zeros;
};

NativeCnn::NativeCnn(std::unique_ptr<Graph> g) : g_(std::move(g)) {}
NativeCnn::~NativeCnn() = default;

std::size_t NativeCnn::output_size() const {
  const auto& v = g_->values[std::size_t(g_->output)];
  return std::size_t(v.c) * v.h * v.w;
}
std::size_t NativeCnn::scratch_size() const { return g_->scratch; }

std::unique_ptr<NativeCnn> NativeCnn::load(const std::vector<char>& bytes, int channels, int height, int width,
                                           std::string* why) {
  return onnx_graph::read_or_null(why, [&]() -> std::unique_ptr<NativeCnn> {
    onnx::ModelProto model;
    onnx_graph::parse_model(bytes, model);
    const auto& nodes = model.graph().node();
    for (const auto& n : nodes) onnx_graph::check_domain(n);
    std::map<std::string, Tensor> inits;
    std::vector<std::string> inputs, outputs;
    for (const auto& t : model.graph().initializer()) inits[t.name()] = onnx_graph::read_tensor(t);
    for (const auto& i : model.graph().input()) inputs.push_back(i.name());
    for (const auto& o : model.graph().output()) outputs.push_back(o.name());

    auto g = std::make_unique<Graph>();
    g->in_c = channels, g->in_h = height, g->in_w = width;
    std::map<std::string, int> ids;
    std::vector<std::string> real_inputs;
    for (const auto& n : inputs)
      if (!inits.count(n)) real_inputs.push_back(n);
    if (real_inputs.size() != 1) throw Unsupported("the graph needs exactly one input");
    if (outputs.size() != 1) throw Unsupported("the graph needs exactly one output");
    Graph::Value in;
    in.c = channels, in.h = height, in.w = width, in.cs = channels;
    g->values.push_back(in);
    ids[real_inputs[0]] = g->input = 0;

    // Uses of each name, for fusing a Relu into its producer.
    std::map<std::string, int> uses;
    for (const auto& n : nodes)
      for (const auto& i : n.input()) ++uses[i];
    for (const auto& o : outputs) ++uses[o];

    auto value = [&](const std::string& name) -> int {
      auto it = ids.find(name);
      if (it == ids.end()) throw Unsupported("input '" + name + "' is not a computed value");
      return it->second;
    };
    auto init = [&](const std::string& name) -> const Tensor& {
      auto it = inits.find(name);
      if (it == inits.end() || it->second.dtype != 1) throw Unsupported("'" + name + "' is not a float initializer");
      return it->second;
    };
    auto add_value = [&](const std::string& name, Graph::Value v) {
      if (ids.count(name)) throw Unsupported("value '" + name + "' is written twice");
      g->values.push_back(v);
      return ids[name] = int(g->values.size()) - 1;
    };

    for (const onnx::NodeProto& n : nodes) {
      if (n.output_size() != 1) throw Unsupported(n.op_type() + " with " + std::to_string(n.output_size()) + " outputs");
      Graph::Step s;
      const std::string& out = n.output(0);
      if (n.op_type() == "Relu") {
        if (n.input_size() != 1) throw Unsupported("Relu needs 1 input");
        const int x = value(n.input(0));
        // Fuse into the producer when it is the only use of the producer's output.
        if (!g->steps.empty() && g->steps.back().out == x && uses[n.input(0)] == 1 && g->steps.back().op != Graph::Op::kFlatten) {
          g->steps.back().relu = true;
          ids[out] = x;
          continue;
        }
        s.op = Graph::Op::kRelu, s.in0 = x;
        s.out = add_value(out, g->values[std::size_t(x)]);
      } else if (n.op_type() == "Add") {
        if (n.input_size() != 2) throw Unsupported("Add needs 2 inputs");
        const int a = value(n.input(0)), b = value(n.input(1));
        const auto &va = g->values[std::size_t(a)], &vb = g->values[std::size_t(b)];
        if (va.c != vb.c || va.h != vb.h || va.w != vb.w || va.cs != vb.cs || va.flat != vb.flat)
          throw Unsupported("Add of different shapes (broadcasting)");
        // Fuse into the conv that produced one side, when the Add is that output's only use.
        if (!g->steps.empty()) {
          Graph::Step& last = g->steps.back();
          const bool a_last = last.out == a && uses[n.input(0)] == 1, b_last = last.out == b && uses[n.input(1)] == 1;
          if (last.op == Graph::Op::kConv && last.residual < 0 && !last.relu && a != b && (a_last || b_last)) {
            last.residual = a_last ? b : a;
            ids[out] = last.out;
            continue;
          }
        }
        s.op = Graph::Op::kAdd, s.in0 = a, s.in1 = b;
        s.out = add_value(out, va);
      } else if (n.op_type() == "BatchNormalization") {
        if (n.input_size() != 5) throw Unsupported("BatchNormalization needs 5 inputs");
        if (iattr(n, "training_mode", 0) != 0) throw Unsupported("BatchNormalization in training mode");
        const int x = value(n.input(0));
        const auto& v = g->values[std::size_t(x)];
        if (v.flat) throw Unsupported("BatchNormalization of a flat tensor");
        const Tensor &sc = init(n.input(1)), &bi = init(n.input(2)), &mu = init(n.input(3)), &var = init(n.input(4));
        for (const Tensor* t : {&sc, &bi, &mu, &var})
          if (t->count() != std::size_t(v.c)) throw Unsupported("BatchNormalization parameter of the wrong size");
        const auto* e = attr(n, "epsilon");
        const double eps = e ? e->f() : 1e-5;
        s.op = Graph::Op::kAffine, s.in0 = x;
        s.w.assign(std::size_t(v.cs), 0.f), s.b.assign(std::size_t(v.cs), 0.f);
        for (int c = 0; c < v.c; ++c) {
          const double k = double(sc.f[std::size_t(c)]) / std::sqrt(double(var.f[std::size_t(c)]) + eps);
          s.w[std::size_t(c)] = float(k);
          s.b[std::size_t(c)] = float(double(bi.f[std::size_t(c)]) - double(mu.f[std::size_t(c)]) * k);
        }
        s.out = add_value(out, v);
      } else if (n.op_type() == "Conv") {
        if (n.input_size() < 2 || n.input_size() > 3) throw Unsupported("Conv needs 2 or 3 inputs");
        const int x = value(n.input(0));
        const auto v = g->values[std::size_t(x)];
        if (v.flat) throw Unsupported("Conv of a flat tensor");
        const Tensor& w = init(n.input(1));
        if (w.dims.size() != 4) throw Unsupported("Conv that is not 2-D");
        const int co = int(w.dims[0]), ci = int(w.dims[1]), kh = int(w.dims[2]), kw = int(w.dims[3]);
        if (iattr(n, "group", 1) != 1) throw Unsupported("grouped Conv");
        if (ci != v.c) throw Unsupported("Conv weight does not match its input channels");
        if (const auto* a = attr(n, "auto_pad"); a && !a->s().empty() && a->s() != "NOTSET") throw Unsupported("Conv auto_pad");
        if (const auto* a = attr(n, "dilations"))
          for (auto d : a->ints())
            if (d != 1) throw Unsupported("dilated Conv");
        if (const auto* a = attr(n, "kernel_shape"); a && (a->ints().size() != 2 || a->ints()[0] != kh || a->ints()[1] != kw))
          throw Unsupported("Conv kernel_shape does not match the weight");
        auto small = [](std::int64_t v) { return int(std::clamp<std::int64_t>(v, -1, 1 << 20)); };
        int sh = 1, sw = 1, pt = 0, pl = 0, pb = 0, pr = 0;
        if (const auto* a = attr(n, "strides")) {
          if (a->ints().size() != 2) throw Unsupported("Conv strides");
          sh = small(a->ints()[0]), sw = small(a->ints()[1]);
        }
        if (const auto* a = attr(n, "pads")) {
          if (a->ints().size() != 4) throw Unsupported("Conv pads");
          pt = small(a->ints()[0]), pl = small(a->ints()[1]), pb = small(a->ints()[2]), pr = small(a->ints()[3]);
        }
        auto in_range = [](int v, int lo, int hi) { return v >= lo && v <= hi; };
        if (!in_range(sh, 1, 1024) || !in_range(sw, 1, 1024) || !in_range(pt, 0, 1024) || !in_range(pl, 0, 1024) ||
            !in_range(pb, 0, 1024) || !in_range(pr, 0, 1024) || !in_range(kh, 1, 1024) || !in_range(kw, 1, 1024) ||
            !in_range(co, 1, 1 << 16))
          throw Unsupported("Conv geometry");
        Graph::Value o;
        o.c = co;
        o.cs = padc(co);
        o.h = (v.h + pt + pb - kh) / sh + 1;
        o.w = (v.w + pl + pr - kw) / sw + 1;
        if (o.h < 1 || o.w < 1) throw Unsupported("Conv output is empty");
        s.op = Graph::Op::kConv, s.in0 = x;
        s.kh = kh, s.kw = kw, s.sh = sh, s.sw = sw, s.pt = pt, s.pl = pl;
        s.w.assign(std::size_t(kh) * kw * ci * o.cs, 0.f);
        for (int a = 0; a < co; ++a)
          for (int b = 0; b < ci; ++b)
            for (int y = 0; y < kh; ++y)
              for (int z = 0; z < kw; ++z)
                s.w[((std::size_t(y) * kw + z) * ci + b) * o.cs + a] =
                    w.f[((std::size_t(a) * ci + b) * kh + y) * kw + z];
        s.b.assign(std::size_t(o.cs), 0.f);
        if (n.input_size() == 3 && !n.input(2).empty()) {
          const Tensor& b = init(n.input(2));
          if (b.count() != std::size_t(co)) throw Unsupported("Conv bias of the wrong size");
          std::copy(b.f.begin(), b.f.end(), s.b.begin());
        }
        if (g->zeros.size() < std::size_t(ci)) g->zeros.assign(std::size_t(ci), 0.f);
        s.out = add_value(out, o);
      } else if (n.op_type() == "GlobalAveragePool") {
        if (n.input_size() != 1) throw Unsupported("GlobalAveragePool needs 1 input");
        const int x = value(n.input(0));
        Graph::Value o = g->values[std::size_t(x)];
        if (o.flat) throw Unsupported("GlobalAveragePool of a flat tensor");
        o.h = o.w = 1;
        s.op = Graph::Op::kGap, s.in0 = x;
        s.out = add_value(out, o);
      } else if (n.op_type() == "Flatten") {
        if (n.input_size() != 1) throw Unsupported("Flatten needs 1 input");
        if (iattr(n, "axis", 1) != 1) throw Unsupported("Flatten with axis != 1");
        const int x = value(n.input(0));
        const auto& v = g->values[std::size_t(x)];
        const std::int64_t flat = std::int64_t(v.c) * v.h * v.w;
        if (flat > (std::int64_t(1) << 26)) throw Unsupported("Flatten of more than 2^26 values");
        Graph::Value o;
        o.flat = true;
        o.c = o.cs = int(flat);
        s.op = Graph::Op::kFlatten, s.in0 = x;
        s.out = add_value(out, o);
      } else if (n.op_type() == "Gemm") {
        if (n.input_size() < 2 || n.input_size() > 3) throw Unsupported("Gemm needs 2 or 3 inputs");
        if (iattr(n, "transA", 0) != 0) throw Unsupported("Gemm with transA");
        const int x = value(n.input(0));
        const auto& v = g->values[std::size_t(x)];
        if (!v.flat) throw Unsupported("Gemm of a 4-D tensor");
        const Tensor& b = init(n.input(1));
        if (b.dims.size() != 2) throw Unsupported("Gemm weight is not 2-D");
        const bool tb = iattr(n, "transB", 0) != 0;
        const int K = int(tb ? b.dims[1] : b.dims[0]), N = int(tb ? b.dims[0] : b.dims[1]);
        if (K != v.c) throw Unsupported("Gemm weight does not match its input");
        const auto* al = attr(n, "alpha");
        const auto* be = attr(n, "beta");
        const float alpha = al ? al->f() : 1.f, beta = be ? be->f() : 1.f;
        // A 1 x 1 convolution of a 1 x 1 image: weights packed [k][padded n].
        const int NP = padc(N);
        s.op = Graph::Op::kConv, s.in0 = x;
        s.kh = s.kw = 1;
        s.w.assign(std::size_t(K) * NP, 0.f);
        for (int r = 0; r < N; ++r)
          for (int k = 0; k < K; ++k)
            s.w[std::size_t(k) * NP + r] = alpha * (tb ? b.f[std::size_t(r) * K + k] : b.f[std::size_t(k) * N + r]);
        s.b.assign(std::size_t(NP), 0.f);
        if (g->zeros.size() < std::size_t(K)) g->zeros.assign(std::size_t(K), 0.f);
        if (n.input_size() == 3 && !n.input(2).empty()) {
          const Tensor& c = init(n.input(2));
          if (c.count() == std::size_t(N))
            for (int r = 0; r < N; ++r) s.b[std::size_t(r)] = beta * c.f[std::size_t(r)];
          else if (c.count() == 1)
            for (int r = 0; r < N; ++r) s.b[std::size_t(r)] = beta * c.f[0];
          else
            throw Unsupported("Gemm bias of the wrong size");
        }
        Graph::Value o;
        o.flat = true;
        o.c = N;
        o.cs = NP;
        s.out = add_value(out, o);
      } else {
        throw Unsupported("op " + n.op_type());
      }
      g->steps.push_back(std::move(s));
    }
    g->output = value(outputs[0]);
    if (g->output == g->input) throw Unsupported("the output is the input");
    // Every value its own scratch region (the project's CNNs need under 1 MB).
    std::size_t off = 0;
    for (auto& v : g->values) {
      if (v.size() > (std::size_t(1) << 26)) throw Unsupported("a tensor of more than 2^26 values");
      v.offset = off;
      off += (v.size() + 15) / 16 * 16;
    }
    g->scratch = off;
    return std::unique_ptr<NativeCnn>(new NativeCnn(std::move(g)));
  });
}

void NativeCnn::forward(const float* chw, float* out, float* scratch) const {
  const Graph& g = *g_;
  auto at = [&](int id) { return scratch + g.values[std::size_t(id)].offset; };
  {  // input: CHW -> HWC
    const auto& v = g.values[std::size_t(g.input)];
    float* x = at(g.input);
    const std::size_t plane = std::size_t(v.h) * v.w;
    for (std::size_t p = 0; p < plane; ++p)
      for (int c = 0; c < v.c; ++c) x[p * std::size_t(v.cs) + std::size_t(c)] = chw[std::size_t(c) * plane + p];
  }
  for (const auto& s : g.steps) {
    const auto& vi = g.values[std::size_t(s.in0)];
    const auto& vo = g.values[std::size_t(s.out)];
    const float* x = at(s.in0);
    float* y = at(s.out);
    const std::size_t n = vo.size();
    switch (s.op) {
      case Graph::Op::kConv: {
        ConvJob j{x, y, s.w.data(), s.b.data(), g.zeros.data(), s.residual >= 0 ? at(s.residual) : nullptr,
                  vi.h, vi.w, vi.c, vi.cs, vo.h, vo.w, vo.cs, s.kh, s.kw, s.sh, s.sw, s.pt, s.pl, s.relu};
        conv(j);
        break;
      }
      case Graph::Op::kAffine:
        affine(x, s.w.data(), s.b.data(), std::size_t(vo.cs), n, s.relu, y);
        break;
      case Graph::Op::kRelu:
        add_relu(x, nullptr, n, true, y);
        break;
      case Graph::Op::kAdd:
        add_relu(x, at(s.in1), n, s.relu, y);
        break;
      case Graph::Op::kGap: {
        const std::size_t plane = std::size_t(vi.h) * vi.w;
        for (int c = 0; c < vo.cs; ++c) y[c] = 0.f;
        for (std::size_t p = 0; p < plane; ++p)
          for (int c = 0; c < vo.cs; ++c) y[c] += x[p * std::size_t(vi.cs) + std::size_t(c)];
        const float inv = 1.f / float(plane);
        for (int c = 0; c < vo.cs; ++c) y[c] = s.relu ? std::max(y[c] * inv, 0.f) : y[c] * inv;
        break;
      }
      case Graph::Op::kFlatten: {  // ONNX order: c, y, x
        const std::size_t plane = std::size_t(vi.h) * vi.w;
        for (int c = 0; c < vi.c; ++c)
          for (std::size_t p = 0; p < plane; ++p)
            y[std::size_t(c) * plane + p] = vi.flat ? x[std::size_t(c)] : x[p * std::size_t(vi.cs) + std::size_t(c)];
        break;
      }
    }
  }
  const auto& vo = g.values[std::size_t(g.output)];
  const float* r = at(g.output);
  const std::size_t plane = std::size_t(vo.h) * vo.w;
  for (int c = 0; c < vo.c; ++c)
    for (std::size_t p = 0; p < plane; ++p)
      out[std::size_t(c) * plane + p] = vo.flat ? r[std::size_t(c)] : r[p * std::size_t(vo.cs) + std::size_t(c)];
}

}  // namespace cuetrack
