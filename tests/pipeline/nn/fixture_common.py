"""What make_native_fixture.py and make_xnnpack_fixture.py share: synthetic weights from one seeded
generator, the graph written as an opset-11 ONNX model into data/, the reference computed with torch in
float64 from the same weights, and the input and torch's output written as data/<name>_io.ctw."""
import os
import sys

import numpy as np
import onnx
from onnx import helper

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def weights(seed=0):
    """The seeded generator and f(*shape): uniform weights in [-0.5, 0.5) from it, as float32."""
    r = np.random.RandomState(seed)
    return r, lambda *s: r.uniform(-0.5, 0.5, s).astype(np.float32)


def save_model(name, nodes, inputs, outputs, initializers):
    """data/<name>.onnx: the checked opset-11 model (IR version 6) of the graph; returns its path."""
    g = helper.make_graph(nodes, name, inputs, outputs, initializers)
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 11)], producer_name="cuetrack-test")
    m.ir_version = 6
    onnx.checker.check_model(m)
    out = os.path.join(DATA, name + ".onnx")
    onnx.save(m, out)
    print(out)
    return out


def torch_reference(init):
    """torch, torch.nn.functional, the weights as float64 tensors, and bn(z, prefix, eps): inference batch
    normalisation with the <prefix>.m/.v/.s/.b weights."""
    import torch
    import torch.nn.functional as F
    t = {k: torch.from_numpy(v).double() for k, v in init.items()}
    bn = lambda z, p, eps: F.batch_norm(z, t[p + ".m"], t[p + ".v"], t[p + ".s"], t[p + ".b"], False, 0.0, eps)
    return torch, F, t, bn


def write_io(name, xin, res):
    """data/<name>_io.ctw: `input` and torch's `output` (as float32)."""
    sys.path.insert(0, os.path.join(DATA, "..", "..", "..", ".."))
    from training.common import write_tensors
    io = os.path.join(DATA, name + "_io.ctw")
    write_tensors(io, [("input", xin.numpy()), ("output", res.float().numpy())])
    print(io)
