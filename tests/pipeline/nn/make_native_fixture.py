"""Writes data/native_ops.onnx, the fixture of native_cnn_test.cc: one graph with
every op and attribute form the native CNN engine (pipeline/nn/native_cnn.h)
implements, in the forms the project's CNNs do not use (synthetic weights, seed 0,
no data): input 2 x 3 x 17 x 9 (odd sizes),
  BatchNormalization -> Conv 3->20, kernel 3x2, strides (2, 1), pads (1, 0, 0, 1) -> Relu
  -> Conv 20->20, 3x3, pads 1, no bias -> BatchNormalization (not fused by the engine)
  -> Add with the Relu output (not right after a Conv: the element-wise path) -> Relu
  -> Conv 20->20 5x5 stride 3 pads 2 -> Add with itself -> GlobalAveragePool -> Flatten
  -> Gemm (transB 0, alpha 0.5, beta 2) -> Relu -> Gemm (transB 1) -> output (2, 7).
20 and 7 channels are not multiples of the engine's channel padding. OpenCV 4.6
cannot import this Gemm form, so the expected output comes from torch:
data/native_ops_io.ctw holds `input` (2, 3, 17, 9) and `output` (2, 7).

    /usr/bin/python3 tests/pipeline/nn/make_native_fixture.py
"""
import numpy as np
from onnx import TensorProto, helper, numpy_helper

from fixture_common import save_model, torch_reference, weights, write_io


def main():
    r, f = weights()
    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, [2, 3, 17, 9])
    y = helper.make_tensor_value_info("out", TensorProto.FLOAT, [2, 7])
    init = {
        "bn0.s": f(3) + 1, "bn0.b": f(3), "bn0.m": f(3) * 100 + 120, "bn0.v": (f(3) + 1) * 3000,
        "c1.w": f(20, 3, 3, 2), "c1.b": f(20),
        "c2.w": f(20, 20, 3, 3),
        "bn2.s": f(20) + 1, "bn2.b": f(20), "bn2.m": f(20), "bn2.v": f(20) + 1,
        "c3.w": f(20, 20, 5, 5) * 0.2, "c3.b": f(20),
        "g1.w": f(20, 11), "g1.c": f(11),
        "g2.w": f(7, 11), "g2.c": f(7),
    }
    nodes = [
        helper.make_node("BatchNormalization", ["input", "bn0.s", "bn0.b", "bn0.m", "bn0.v"], ["a0"], epsilon=1e-3),
        helper.make_node("Conv", ["a0", "c1.w", "c1.b"], ["a1"], kernel_shape=[3, 2], strides=[2, 1],
                         pads=[1, 0, 0, 1]),
        helper.make_node("Relu", ["a1"], ["a2"]),
        helper.make_node("Conv", ["a2", "c2.w"], ["a3"], kernel_shape=[3, 3], pads=[1, 1, 1, 1]),
        helper.make_node("BatchNormalization", ["a3", "bn2.s", "bn2.b", "bn2.m", "bn2.v"], ["a4"]),
        helper.make_node("Add", ["a4", "a2"], ["a5"]),
        helper.make_node("Relu", ["a5"], ["a6"]),
        helper.make_node("Conv", ["a6", "c3.w", "c3.b"], ["a7"], kernel_shape=[5, 5], strides=[3, 3],
                         pads=[2, 2, 2, 2]),
        helper.make_node("Add", ["a7", "a7"], ["a8"]),
        helper.make_node("GlobalAveragePool", ["a8"], ["a9"]),
        helper.make_node("Flatten", ["a9"], ["a10"], axis=1),
        helper.make_node("Gemm", ["a10", "g1.w", "g1.c"], ["a11"], alpha=0.5, beta=2.0, transB=0),
        helper.make_node("Relu", ["a11"], ["a12"]),
        helper.make_node("Gemm", ["a12", "g2.w", "g2.c"], ["out"], transB=1),
    ]
    save_model("native_ops", nodes, [x], [y], [numpy_helper.from_array(v, k) for k, v in init.items()])

    # The expected output, computed with torch from the same weights.
    torch, F, t, bn = torch_reference(init)
    xin = torch.from_numpy(r.uniform(0, 255, (2, 3, 17, 9)).astype(np.float32))
    a0 = bn(xin.double(), "bn0", 1e-3)
    a2 = F.relu(F.conv2d(F.pad(a0, (0, 1, 1, 0)), t["c1.w"], t["c1.b"], stride=(2, 1)))
    a4 = bn(F.conv2d(a2, t["c2.w"], None, padding=1), "bn2", 1e-5)
    a6 = F.relu(a4 + a2)
    a7 = F.conv2d(a6, t["c3.w"], t["c3.b"], stride=3, padding=2)
    a10 = (a7 + a7).mean(dim=(2, 3))
    a12 = F.relu(0.5 * a10 @ t["g1.w"] + 2.0 * t["g1.c"])
    res = a12 @ t["g2.w"].T + t["g2.c"]
    write_io("native_ops", xin, res)


if __name__ == "__main__":
    main()
