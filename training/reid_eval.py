"""Re-identification figures: CUHK03 classic (pair-1 part of the clean classic test set
data.CLASSIC_SPLIT, single-shot CMC over 10 draws), CUHK03-NP restricted to pair 1 (rank-1, mAP),
and the held-out PRID 2011 single shot (data.HELD_OUT: the 200 persons of camera A against all 749
camera-B images), for any feature function; plus the colour-histogram baseline."""
import glob
import os
import re

import numpy as np

from . import common

from . import data


def colour_hist(crops):
    """Baseline: 6 horizontal stripes x joint RGB histogram 4x4x4 -> 384-d,
    each stripe L1-normalised, square-rooted (Hellinger), whole vector L2-normalised."""
    n, h, w, _ = crops.shape
    q = (crops // 64).astype(np.int64)
    code = q[..., 0] * 16 + q[..., 1] * 4 + q[..., 2]
    out = np.zeros((n, 6, 64))
    sh = h // 6
    for s in range(6):
        c = code[:, s * sh:(s + 1) * sh].reshape(n, -1)
        for i in range(n):
            out[i, s] = np.bincount(c[i], minlength=64)
    out /= out.sum(2, keepdims=True) + 1e-9
    out = np.sqrt(out).reshape(n, -1)
    return (out / np.linalg.norm(out, axis=1, keepdims=True)).astype(np.float32)


def _dist(a, b):
    return np.sqrt(np.maximum(0, (a * a).sum(1)[:, None] + (b * b).sum(1)[None] - 2 * a @ b.T))


CLASSIC_DRAWS = 10  # single-shot draws of one probe / gallery image per person, averaged


def prid_files():
    """PRID 2011 single shot: [(path, person, camera)] of the 200 camera-A persons seen by both
    cameras (probes) and of every camera-B image (749, gallery)."""
    root = os.path.join(common.REID, "PRID2011", "prid_2011", "single_shot")
    out = []
    for cam, c in (("cam_a", 0), ("cam_b", 1)):
        for p in sorted(glob.glob(os.path.join(root, cam, "*.png"))):
            n = int(re.findall(r"\d+", os.path.basename(p))[0])
            if c == 1 or n <= 200:
                out.append((p, n, c))
    return out


_prid_crops = []


def prid_figures(feat_fn):
    """Held-out cross-camera test: rank-1/5/10/20 and mAP (one true match per probe)."""
    files = prid_files()
    if len(_prid_crops) != len(files):
        _prid_crops[:] = [data.load_crop(p) for p, _, _ in files]
    crops = np.stack(_prid_crops)
    person = np.array([n for _, n, _ in files]); cam = np.array([c for _, _, c in files])
    feats = feat_fn(crops)
    q, g = np.where(cam == 0)[0], np.where(cam == 1)[0]
    d = _dist(feats[q], feats[g])
    match = person[g][None, :] == person[q][:, None]
    true_d = np.where(match, d, np.inf).min(1)
    ranks = (d < true_d[:, None]).sum(1)
    out = {"prid_r%d" % r: 100 * float(np.mean(ranks < r)) for r in (1, 5, 10, 20)}
    out["prid_map"] = 100 * float(np.mean(1.0 / (ranks + 1)))
    return out


def cuhk03_figures(feat_fn, seed=0):
    ev = data.cuhk03_eval_crops()
    feats = feat_fn(ev["crops"])
    person, cam = ev["person"], ev["cam"]
    rng = np.random.RandomState(seed)
    cmc = []
    ts = data.cuhk03_classic_testsets()[data.CLASSIC_SPLIT]
    for _ in range(CLASSIC_DRAWS):
        pi, gi = [], []
        for p in ts:
            a = np.where((person == p) & (cam == 0))[0]
            b = np.where((person == p) & (cam == 1))[0]
            if len(a) == 0 or len(b) == 0:
                continue
            pi.append(rng.choice(a)); gi.append(rng.choice(b))
        d = _dist(feats[pi], feats[gi])
        ranks = (d < np.diag(d)[:, None]).sum(1)
        cmc.append([np.mean(ranks < r) for r in (1, 5, 10)])
    cmc = np.mean(cmc, 0) * 100
    # CUHK03-NP pair 1
    rows = data.cuhk03np_rows()
    idx = {p: i for i, p in enumerate(ev["path"])}
    q = [(idx[r["staged_path"]], int(r["np_label"]), int(r["camid"])) for r in rows if r["np_role"] == "query"]
    g = [(idx[r["staged_path"]], int(r["np_label"]), int(r["camid"])) for r in rows if r["np_role"] == "gallery"]
    qi, ql, qc = map(np.array, zip(*q))
    gi, gl, gc = map(np.array, zip(*g))
    d = _dist(feats[qi], feats[gi])
    r1, aps = [], []
    for k in range(len(qi)):
        keep = ~((gl == ql[k]) & (gc == qc[k]))
        order = np.argsort(d[k][keep], kind="stable")
        match = (gl[keep] == ql[k])[order]
        if not match.any():
            continue
        r1.append(match[0])
        hits = np.cumsum(match)
        prec = hits[match] / (np.where(match)[0] + 1)
        aps.append(prec.mean())
    return {"classic_r1": cmc[0], "classic_r5": cmc[1], "classic_r10": cmc[2],
            "np_r1": 100 * np.mean(r1), "np_map": 100 * np.mean(aps), "np_queries": len(r1)}
