"""Plain-numpy forward pass of the CTW1 cue/target model files: the executable
specification of what the C++ (Eigen) side computes. Checks golden files:

    /usr/bin/python3 -m training.reference models/            # compares every models/golden/*.ctw

LSTM (PyTorch layout, gate order i, f, g, o; weight_ih (4H, D), weight_hh (4H, H),
bias = b_ih + b_hh (4H)), h_0 = c_0 = 0:
    z = W_ih x_t + W_hh h_{t-1} + b;  i, f, g, o = z[0:H], z[H:2H], z[2H:3H], z[3H:4H]
    c_t = sigmoid(f) * c_{t-1} + sigmoid(i) * tanh(g);  h_t = sigmoid(o) * tanh(c_t)
"""
import os
import sys

import numpy as np

from .common import read_tensors

HIST = 6


def sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def lstm(W, U, b, xs):
    H = U.shape[1]
    h = np.zeros(H); c = np.zeros(H)
    out = []
    for x in xs:
        z = W @ x + U @ h + b
        i, f, g, o = sigmoid(z[:H]), sigmoid(z[H:2 * H]), np.tanh(z[2 * H:3 * H]), sigmoid(z[3 * H:])
        c = f * c + i * g
        h = o * np.tanh(c)
        out.append(h)
    return np.array(out)


def relu(x):
    return np.maximum(x, 0)


def softmax1(z):
    e = np.exp(z - z.max())
    return (e / e.sum())[1]


def cue_phi(w, p, xs, cand):
    """xs (L, D) history, cand (D,) -> per-step phi (L or 1, k)."""
    xs = np.asarray(xs, np.float64)
    if p + ".lstm.weight_ih" in w:
        h = lstm(w[p + ".lstm.weight_ih"], w[p + ".lstm.weight_hh"], w[p + ".lstm.bias"], xs)
    else:  # FC variant: most recent step first, zero padded to HIST steps
        D = xs.shape[1]
        flat = np.zeros(HIST * D)
        for j in range(min(HIST, len(xs))):
            flat[j * D:(j + 1) * D] = xs[len(xs) - 1 - j]
        h = relu(w[p + ".hist.weight"] @ flat + w[p + ".hist.bias"])[None]
    g = relu(w[p + ".cand.weight"] @ cand + w[p + ".cand.bias"])
    mult = w[p + ".fc.weight"].shape[1] == 2 * len(g) + xs.shape[1]  # A: [h_t; g; x_t * c]
    xr = xs if len(h) == len(xs) else xs[-1:]
    return np.array([relu(w[p + ".fc.weight"] @ (np.concatenate([ht, g, xt * cand]) if mult else np.concatenate([ht, g]))
                          + w[p + ".fc.bias"]) for ht, xt in zip(h, xr)])


A_SCALE = 128 ** 0.5


def cue_inputs(case, c):
    return {"A": (case["app"] * A_SCALE, case["capp"] * A_SCALE), "M": (case["vel"], case["cvel"]),
            "I": (case["grid"], case["cgrid"])}[c]


def run_cue(w, c, case):
    phi = cue_phi(w, c, *cue_inputs(case, c))
    return phi, softmax1(w[c + ".cls.weight"] @ phi[-1] + w[c + ".cls.bias"])


def run_target(w, cues, case):
    phis = {c: cue_phi(w, c, *cue_inputs(case, c)) for c in cues}
    z = np.concatenate([phis[c] for c in cues], 1)
    if "O.lstm.weight_ih" in w:
        q = lstm(w["O.lstm.weight_ih"], w["O.lstm.weight_hh"], w["O.lstm.bias"], z)[-1]
    else:
        q = relu(w["O.fc_in.weight"] @ z[-1] + w["O.fc_in.bias"])
    phi = relu(w["O.fc.weight"] @ q + w["O.fc.bias"])
    return phis, phi, softmax1(w["O.cls.weight"] @ phi + w["O.cls.bias"])


def cases_of(g):
    n = 1 + max(int(k.split(".")[0][4:]) for k in g)
    return [{k.split(".", 1)[1]: v for k, v in g.items() if k.startswith("case%d." % j)} for j in range(n)]


def check_dir(d, tol=1e-4):
    worst = {}
    for f in sorted(os.listdir(os.path.join(d, "golden"))):
        if not f.endswith(".ctw") or f == "appearance_cnn.ctw" or not os.path.exists(os.path.join(d, f)):
            continue
        w = {k: v.astype(np.float64) for k, v in read_tensors(os.path.join(d, f))}
        g = dict(read_tensors(os.path.join(d, "golden", f)))
        err = 0.0
        for case in cases_of(g):
            if f.startswith("cue_"):
                c = f[4]
                phi, p = run_cue(w, c, case)
                err = max(err, np.abs(phi - case[c + ".phi"]).max(), abs(p - case["prob"][0]))
            else:
                cues = "".join(c for c in "AMI" if c + ".fc.weight" in w)
                phis, phi, p = run_target(w, cues, case)
                for c in cues:
                    err = max(err, np.abs(phis[c] - case[c + ".phi"]).max())
                err = max(err, np.abs(phi - case["O.phi"]).max(), abs(p - case["prob"][0]))
        worst[f] = err
    return worst


if __name__ == "__main__":
    d = sys.argv[1] if len(sys.argv) > 1 else "models"
    w = check_dir(d)
    for k, v in w.items():
        print("%-28s max abs diff %.2e %s" % (k, v, "ok" if v < 1e-4 else "FAIL"))
    sys.exit(0 if w and all(v < 1e-4 for v in w.values()) else 1)
