"""Writes data/tiny_b4.onnx, the tiny ONNX fixture of cnn_appearance_test.cc
(synthetic weights, no data): input "input" 4 x 3 x 16 x 8 (fixed batch 4),
1x1 Conv (3 -> 3, weights W, bias B below) -> GlobalAveragePool -> Flatten,
output (4, 3). So feature = W . mean_pixel(normalised input) + B.

    /usr/bin/python3 tests/pipeline/features/make_cnn_fixture.py
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

W = np.array([[1.0, 0.5, -0.25], [0.0, 2.0, 0.5], [-1.0, 0.25, 1.5]], np.float32)
B = np.array([0.1, -0.2, 0.3], np.float32)


def main():
    x = helper.make_tensor_value_info("input", TensorProto.FLOAT, [4, 3, 16, 8])
    y = helper.make_tensor_value_info("feature", TensorProto.FLOAT, [4, 3])
    nodes = [helper.make_node("Conv", ["input", "w", "b"], ["c"], kernel_shape=[1, 1]),
             helper.make_node("GlobalAveragePool", ["c"], ["p"]),
             helper.make_node("Flatten", ["p"], ["feature"], axis=1)]
    init = [numpy_helper.from_array(W.reshape(3, 3, 1, 1), "w"), numpy_helper.from_array(B, "b")]
    g = helper.make_graph(nodes, "tiny", [x], [y], init)
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 11)], producer_name="cuetrack-test")
    m.ir_version = 6
    onnx.checker.check_model(m)
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "tiny_b4.onnx")
    onnx.save(m, out)
    print(out)


if __name__ == "__main__":
    main()
