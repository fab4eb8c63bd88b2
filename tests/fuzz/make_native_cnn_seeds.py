"""Writes the seed corpus of native_cnn_fuzz (tests/fuzz/corpus/native_cnn_fuzz/):
small ONNX graphs for a 1 x 3 x 16 x 8 input in the forms the native CNN
engine reads (pipeline/nn/native_cnn.h), plus one it refuses.

    /usr/bin/python3 tests/fuzz/make_native_cnn_seeds.py
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "native_cnn_fuzz")


def model(nodes, init, out_shape):
    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 16, 8])
    y = helper.make_tensor_value_info("out", TensorProto.FLOAT, out_shape)
    g = helper.make_graph(nodes, "seed", [x], [y], [numpy_helper.from_array(v, k) for k, v in init.items()])
    return helper.make_model(g, opset_imports=[helper.make_opsetid("", 11)])


def main():
    r = np.random.RandomState(0)
    f = lambda *s: r.uniform(-0.5, 0.5, s).astype(np.float32)
    os.makedirs(OUT, exist_ok=True)
    seeds = {
        # Conv -> Relu -> GlobalAveragePool -> Flatten -> Gemm
        "conv_gemm.onnx": model([
            helper.make_node("Conv", ["input", "w", "b"], ["a"], kernel_shape=[3, 3], strides=[2, 2], pads=[1, 1, 1, 1]),
            helper.make_node("Relu", ["a"], ["r"]),
            helper.make_node("GlobalAveragePool", ["r"], ["p"]),
            helper.make_node("Flatten", ["p"], ["fl"], axis=1),
            helper.make_node("Gemm", ["fl", "gw", "gb"], ["out"], transB=1),
        ], {"w": f(4, 3, 3, 3), "b": f(4), "gw": f(2, 4), "gb": f(2)}, [1, 2]),
        # BatchNormalization -> Conv (no bias) -> residual Add -> Relu -> pool
        "bn_residual.onnx": model([
            helper.make_node("BatchNormalization", ["input", "s", "c", "m", "v"], ["n"], epsilon=1e-5),
            helper.make_node("Conv", ["n", "w1"], ["a"], kernel_shape=[1, 1]),
            helper.make_node("Conv", ["a", "w2", "b2"], ["c2"], kernel_shape=[3, 3], pads=[1, 1, 1, 1]),
            helper.make_node("Add", ["a", "c2"], ["s2"]),
            helper.make_node("Relu", ["s2"], ["r"]),
            helper.make_node("GlobalAveragePool", ["r"], ["p"]),
            helper.make_node("Flatten", ["p"], ["out"], axis=1),
        ], {"s": f(3) + 1, "c": f(3), "m": f(3), "v": f(3) + 1, "w1": f(5, 3, 1, 1), "w2": f(5, 5, 3, 3), "b2": f(5)},
            [1, 5]),
        # An op the engine does not run: refused with its name.
        "maxpool_refused.onnx": model([
            helper.make_node("MaxPool", ["input"], ["mp"], kernel_shape=[2, 2], strides=[2, 2]),
            helper.make_node("GlobalAveragePool", ["mp"], ["p"]),
            helper.make_node("Flatten", ["p"], ["out"], axis=1),
        ], {}, [1, 3]),
    }
    for name, m in seeds.items():
        onnx.checker.check_model(m)
        with open(os.path.join(OUT, name), "wb") as fh:
            fh.write(m.SerializeToString())


if __name__ == "__main__":
    main()
