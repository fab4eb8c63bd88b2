"""Writes data/xnnpack_ops.onnx, the fixture of xnnpack_cnn_test.cc: one graph with
the op forms the XNNPACK path (pipeline/nn/xnnpack_cnn.h) implements beyond
the project's plain CNNs (synthetic weights, seed 0, no data): input 2 x 3 x 19 x 11,
  BatchNormalization (unfolded: on the input) -> Conv 3->12 3x3 stride 2 pads (1,0,1,1)
  -> BatchNormalization (folded into the Conv) -> Clip(0, 6) -> MaxPool 3x3 stride 2 pad 1
  -> Conv 12->12 depthwise 3x3 dilation 2 pads 2 -> LeakyRelu(0.1)
  -> Conv 12->24 grouped (3 groups) 1x1 -> PRelu (per channel)
  -> gate: GlobalAveragePool -> Conv 24->6 1x1 -> Relu -> Conv 6->24 1x1 -> Sigmoid -> Mul
  -> Sub a constant of shape (24, 1, 1) -> Div by a constant (1, 24, 1, 1) -> Max with the gate input
  -> AveragePool 2x2 stride 1 pads (0,0,1,1) (padding excluded) -> Dropout -> Identity
  -> GlobalMaxPool -> Shape -> Gather(0) -> Unsqueeze -> Concat with [-1] -> Reshape
  -> Gemm (transB 0, alpha 0.5, beta 2) -> BatchNormalization (1-D, folded) -> Relu
  -> MatMul (a constant 9 x 5) -> Add a constant (5) -> output (2, 5).
The expected output comes from torch (float64), on the same weights:
data/xnnpack_ops_io.ctw holds `input` (2, 3, 19, 11) and `output` (2, 5).

    /usr/bin/python3 tests/pipeline/nn/make_xnnpack_fixture.py
"""
import numpy as np
from onnx import TensorProto, helper, numpy_helper

from fixture_common import save_model, torch_reference, weights, write_io


def main():
    r, f = weights()
    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, ["batch", 3, 19, 11])
    y = helper.make_tensor_value_info("out", TensorProto.FLOAT, ["batch", 5])
    init = {
        "bn0.s": f(3) + 1, "bn0.b": f(3), "bn0.m": f(3) * 100 + 120, "bn0.v": (f(3) + 1) * 3000,
        "c1.w": f(12, 3, 3, 3), "c1.b": f(12),
        "bn1.s": f(12) + 1, "bn1.b": f(12), "bn1.m": f(12), "bn1.v": f(12) + 1,
        "dw.w": f(12, 1, 3, 3), "dw.b": f(12),
        "gc.w": f(24, 4, 1, 1), "gc.b": f(24),
        "pr.s": f(24, 1, 1),
        "f1.w": f(6, 24, 1, 1), "f1.b": f(6),
        "f2.w": f(24, 6, 1, 1), "f2.b": f(24),
        "sub.c": f(24, 1, 1),
        "div.c": f(1, 24, 1, 1) + 1.5,
        "g1.w": f(24, 9), "g1.c": f(9),
        "bn2.s": f(9) + 1, "bn2.b": f(9), "bn2.m": f(9), "bn2.v": f(9) + 1,
        "mm.w": f(9, 5), "add.c": f(5),
    }
    tensors = [numpy_helper.from_array(v, k) for k, v in init.items()]
    tensors += [numpy_helper.from_array(np.array(0.0, np.float32), "clip.lo"),
                numpy_helper.from_array(np.array(6.0, np.float32), "clip.hi"),
                numpy_helper.from_array(np.array(0, np.int64), "zero"),
                numpy_helper.from_array(np.array([-1], np.int64), "minus1")]
    nodes = [
        helper.make_node("BatchNormalization", ["input", "bn0.s", "bn0.b", "bn0.m", "bn0.v"], ["a0"], epsilon=1e-3),
        helper.make_node("Conv", ["a0", "c1.w", "c1.b"], ["a1"], kernel_shape=[3, 3], strides=[2, 2],
                         pads=[1, 0, 1, 1]),
        helper.make_node("BatchNormalization", ["a1", "bn1.s", "bn1.b", "bn1.m", "bn1.v"], ["a2"]),
        helper.make_node("Clip", ["a2", "clip.lo", "clip.hi"], ["a3"]),
        helper.make_node("MaxPool", ["a3"], ["a4"], kernel_shape=[3, 3], strides=[2, 2], pads=[1, 1, 1, 1]),
        helper.make_node("Conv", ["a4", "dw.w", "dw.b"], ["a5"], kernel_shape=[3, 3], group=12,
                         dilations=[2, 2], pads=[2, 2, 2, 2]),
        helper.make_node("LeakyRelu", ["a5"], ["a6"], alpha=0.1),
        helper.make_node("Conv", ["a6", "gc.w", "gc.b"], ["a7"], kernel_shape=[1, 1], group=3),
        helper.make_node("PRelu", ["a7", "pr.s"], ["a8"]),
        helper.make_node("GlobalAveragePool", ["a8"], ["g0"]),
        helper.make_node("Conv", ["g0", "f1.w", "f1.b"], ["g1"], kernel_shape=[1, 1]),
        helper.make_node("Relu", ["g1"], ["g2"]),
        helper.make_node("Conv", ["g2", "f2.w", "f2.b"], ["g3"], kernel_shape=[1, 1]),
        helper.make_node("Sigmoid", ["g3"], ["g4"]),
        helper.make_node("Mul", ["a8", "g4"], ["a9"]),
        helper.make_node("Sub", ["a9", "sub.c"], ["a10"]),
        helper.make_node("Div", ["a10", "div.c"], ["a11"]),
        helper.make_node("Max", ["a11", "a8"], ["a12"]),
        helper.make_node("AveragePool", ["a12"], ["a13"], kernel_shape=[2, 2], pads=[0, 0, 1, 1]),
        helper.make_node("Dropout", ["a13"], ["a14"]),
        helper.make_node("Identity", ["a14"], ["a15"]),
        helper.make_node("GlobalMaxPool", ["a15"], ["a16"]),
        helper.make_node("Shape", ["a16"], ["s0"]),
        helper.make_node("Gather", ["s0", "zero"], ["s1"], axis=0),
        helper.make_node("Unsqueeze", ["s1"], ["s2"], axes=[0]),
        helper.make_node("Concat", ["s2", "minus1"], ["s3"], axis=0),
        helper.make_node("Reshape", ["a16", "s3"], ["a17"]),
        helper.make_node("Gemm", ["a17", "g1.w", "g1.c"], ["a18"], alpha=0.5, beta=2.0, transB=0),
        helper.make_node("BatchNormalization", ["a18", "bn2.s", "bn2.b", "bn2.m", "bn2.v"], ["a19"]),
        helper.make_node("Relu", ["a19"], ["a20"]),
        helper.make_node("MatMul", ["a20", "mm.w"], ["a21"]),
        helper.make_node("Add", ["a21", "add.c"], ["out"]),
    ]
    save_model("xnnpack_ops", nodes, [x], [y], tensors)

    torch, F, t, bn = torch_reference(init)
    xin = torch.from_numpy(r.uniform(0, 255, (2, 3, 19, 11)).astype(np.float32))
    a0 = bn(xin.double(), "bn0", 1e-3)
    a1 = F.conv2d(F.pad(a0, (0, 1, 1, 1)), t["c1.w"], t["c1.b"], stride=2)
    a3 = bn(a1, "bn1", 1e-5).clamp(0, 6)
    a4 = F.max_pool2d(a3, 3, stride=2, padding=1)
    a6 = F.leaky_relu(F.conv2d(a4, t["dw.w"], t["dw.b"], padding=2, dilation=2, groups=12), 0.1)
    a8 = F.prelu(F.conv2d(a6, t["gc.w"], t["gc.b"], groups=3), t["pr.s"].reshape(-1))
    g = torch.sigmoid(F.conv2d(F.relu(F.conv2d(a8.mean(dim=(2, 3), keepdim=True), t["f1.w"], t["f1.b"])),
                               t["f2.w"], t["f2.b"]))
    a12 = torch.maximum((a8 * g - t["sub.c"]) / t["div.c"], a8)
    a13 = F.avg_pool2d(F.pad(a12, (0, 1, 0, 1)), 2, stride=1)
    # the average excludes the padding: divide by the count of real pixels in each window
    cnt = F.avg_pool2d(F.pad(torch.ones_like(a12[:1, :1]), (0, 1, 0, 1)), 2, stride=1)
    a13 = a13 / cnt
    a17 = a13.amax(dim=(2, 3))
    a18 = 0.5 * a17 @ t["g1.w"] + 2.0 * t["g1.c"]
    a20 = F.relu(F.batch_norm(a18, t["bn2.m"], t["bn2.v"], t["bn2.s"], t["bn2.b"], False, 0.0, 1e-5))
    res = a20 @ t["mm.w"] + t["add.c"]
    write_io("xnnpack_ops", xin, res)


if __name__ == "__main__":
    main()
