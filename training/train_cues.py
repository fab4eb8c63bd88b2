"""Training loop and evaluation for the cue networks and the target network."""
import time

import numpy as np
import torch
import torch.nn.functional as F

from . import cues


def to_torch(d):
    out = {}
    for k, v in d.items():
        t = torch.from_numpy(np.ascontiguousarray(v))
        out[k] = t.long() if k in ("app", "capp", "L", "label") else t.float()
    return out


def take(d, idx):
    return {k: v[idx] for k, v in d.items()}


def auc(scores, labels):
    s = np.asarray(scores, np.float64)
    y = np.asarray(labels)
    order = np.argsort(s, kind="mergesort")
    ranks = np.empty(len(s)); ranks[order] = np.arange(1, len(s) + 1)
    # average ranks of ties
    _, inv, cnt = np.unique(s, return_inverse=True, return_counts=True)
    sums = np.bincount(inv, weights=ranks)
    ranks = (sums / cnt)[inv]
    npos = (y == 1).sum(); nneg = len(y) - npos
    if npos == 0 or nneg == 0:
        return float("nan")
    return float((ranks[y == 1].sum() - npos * (npos + 1) / 2) / (npos * nneg))


def forward_fn(model, cue):
    """cue in {A,M,I} for a single CueNet, or None for a TargetNet."""
    if cue is None:
        return lambda b, emb: model(b, emb)

    def f(b, emb):
        x, c = cues.cue_inputs(b, cue, emb)
        return model(x, b["L"], c)
    return f


@torch.no_grad()
def evaluate(model, cue, data, emb, bs=1024):
    model.eval()
    f = forward_fn(model, cue)
    n = len(data["L"])
    ps = []
    for s in range(0, n, bs):
        b = take(data, slice(s, s + bs))
        ps.append(F.softmax(f(b, emb), -1)[:, 1])
    p = torch.cat(ps).numpy()
    y = data["label"].numpy()
    return {"acc": float(((p > 0.5) == (y == 1)).mean() * 100), "auc": float(auc(p, y) * 100), "n": int(n)}


def train(model, cue, train_data, emb, val_sets, epochs, log, lr=0.002, step=10, bs=64, seed=0, name=""):
    """Adam lr 0.002, divided by 10 every `step` epochs, batch 64, cross-entropy."""
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.StepLR(opt, step, 0.1)
    f = forward_fn(model, cue)
    n = len(train_data["L"])
    hist = []
    t0 = time.time()
    for ep in range(epochs):
        model.train()
        perm = torch.randperm(n, generator=gen)
        tl, k = 0.0, 0
        for s in range(0, n - bs + 1, bs):
            b = take(train_data, perm[s:s + bs])
            loss = F.cross_entropy(f(b, emb), b["label"])
            opt.zero_grad()
            loss.backward()
            opt.step()
            tl += loss.item(); k += 1
        sched.step()
        rec = {"epoch": ep + 1, "loss": tl / max(1, k), "time": round(time.time() - t0, 1)}
        for vn, vd in val_sets.items():
            r = evaluate(model, cue, vd, emb)
            rec[vn + "_acc"] = r["acc"]; rec[vn + "_auc"] = r["auc"]
        hist.append(rec)
        log("%s epoch %d %s" % (name, ep + 1, {k: (round(v, 4) if isinstance(v, float) else v) for k, v in rec.items()}))
    model.eval()
    return hist
