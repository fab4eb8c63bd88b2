#!/usr/bin/python3
"""The MDP's Active policy (Xiang, Alahi, Savarese, "Learning to Track", ICCV 2015): a logistic model on
detection features that decides whether an Active target becomes Tracked, learned per detector family
from ground truth on training sequences.

    training/active_policy.py [--family NAME ...] [--out-dir models/active]
    training/active_policy.py --family NAME --seq DIR [--seq DIR ...] [--out FILE]   # a new detector
    training/active_policy.py --ablation [--family NAME ...]   # the feature sets' cross-validation

Without --seq, every family of FAMILIES below is trained on its training sequences (under CUETRACK_DATA/mot)
and written to models/active/<family>.json. With --seq, the named family is trained on those MOTChallenge
folders (each needs gt/gt.txt, det/det.txt and seqinfo.ini; det.txt holds the new detector's boxes and
scores on the frames of the gt). Validation sequences (TUD-Campus, PETS09-S3MF1, MOT17-02, MOT17-10) are
refused. Seconds per family; numpy and scipy only.

Samples: every detection of a training sequence. Label: 1 when it is matched one-to-one (Hungarian,
IoU >= 0.5) to a ground-truth pedestrian of its frame, 0 otherwise (false alarms, duplicates, boxes
between people); a detection that only overlaps an ignored box (MOT17: consider 0, or a distractor
class) by IoU >= 0.5 is left out. Features (FEATURES, the same code path as
pipeline/association/active_policy.cc; all causal, from the detections up to the current frame):

    quantile       the score's rank among the last `quantile_window` scores of the source (this frame's
                   included): (#lower + #equal / 2) / n, so an unknown score scale still works
    score          the raw score, on the detector's own scale
    log_height     log(box height / image height)
    log_aspect     log(box width / box height)
    bottom         box bottom / image height
    overlap_frame  the largest IoU with another detection of the frame (neighbours, duplicates)
    overlap_higher the largest IoU with a detection of the frame that scores higher (NMS leftovers)
    support_prev   the largest IoU with a detection of the previous frame (0 when none)

Model: features standardised (training mean and deviation), L2-regularised logistic regression fitted by
Newton's method. Threshold: at run time the tracker accepts an Active target when the mean probability
of its Active frames is >= threshold; the threshold maximises, over out-of-fold predictions
(leave-one-sequence-out, or contiguous frame blocks with a single sequence), the number of positive
detections accepted minus negative ones accepted (a detection's net effect on MOTA: a found person
minus a false positive).
"""
import argparse
import bisect
import json
import math
import os
import sys

import numpy as np
from scipy.optimize import linear_sum_assignment

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.environ.get("CUETRACK_DATA") or next(
    (p for p in (os.path.join(os.path.dirname(REPO), "shared", "data"), "/work/shared/data") if os.path.isdir(p)),
    "/work/shared/data")
MOT = os.path.join(DATA, "mot")

FORMAT = "cuetrack active policy 1"
FEATURES = ["quantile", "score", "log_height", "log_aspect", "bottom", "overlap_frame", "overlap_higher",
            "support_prev"]
QUANTILE_WINDOW = 4096
L2 = 1.0  # ridge on the standardised weights (a prior of unit variance per weight, against n samples)
THRESHOLDS = [round(0.05 * i, 2) for i in range(1, 20)]
VALIDATION = ["TUD-Campus", "PETS09-S3MF1", "MOT17-02", "MOT17-10"]
IGNORED_CLASSES = {2, 7, 8, 12}  # MOT17 distractors: person on vehicle, static person, distractor, reflection

# The features every shipped policy uses, chosen by the cross-validation of `--ablation` on the training
# sequences: the raw score adds nothing measurable over its quantile (and would tie a policy to one score
# scale), and the box geometry (height, shape, bottom row) is scene-specific: it helps within a sequence and
# hurts on a held-out one (MOT17-05 against MOT17-04 and -13).
DEFAULT_FEATURES = ["quantile", "overlap_frame", "overlap_higher", "support_prev"]
ABLATION = [FEATURES, DEFAULT_FEATURES, ["quantile", "score"] + DEFAULT_FEATURES[1:],
            DEFAULT_FEATURES + ["log_height"], DEFAULT_FEATURES + ["log_height", "log_aspect", "bottom"],
            ["quantile"], ["score"], ["quantile", "score"]]

# family -> (training sequences, note). PETS09-S2L1 (MOT15 ACF) has no ground truth here; the FRCNN-mini
# folders are the first 4-8 frames of MOT17-04/05/13 with an unstated modern detector's boxes.
FAMILIES = {
    "acf": (["TUD-Stadtmitte"],
            "MOT15 public ACF boxes; PETS09-S2L1 is MOT15 training too but has no ground truth here"),
    "dpm": (["MOT17-04-DPM", "MOT17-05-DPM", "MOT17-13-DPM"],
            "MOT17 public DPM boxes; MOT17-09 and -11 have no ground truth"),
    "frcnn": (["MOT17-04-FRCNN-mini", "MOT17-05-FRCNN-mini", "MOT17-13-FRCNN-mini"],
              "MOT17 FRCNN-style boxes (the first 4-8 frames of each sequence only)"),
    "generic": (["TUD-Stadtmitte", "MOT17-04-DPM", "MOT17-05-DPM", "MOT17-13-DPM", "MOT17-04-FRCNN-mini",
                 "MOT17-05-FRCNN-mini", "MOT17-13-FRCNN-mini"],
                "every family's training sequences pooled: the fallback for a detector without a policy of its "
                "own (the built-in detector included: no training sequence has both images for it and ground "
                "truth)"),
}


# ---------------------------------------------------------------------------------------------- data
def seqinfo(path):
    d = {}
    with open(os.path.join(path, "seqinfo.ini")) as f:
        for line in f:
            if "=" in line:
                k, v = line.strip().split("=", 1)
                d[k.strip()] = v.strip()
    return {"width": int(d["imWidth"]), "height": int(d["imHeight"]), "length": int(d.get("seqLength", 0))}


def read_dets(path):
    """det.txt -> {frame: [(l, t, w, h, score), ...]} in file order (boxes with w or h <= 0 dropped, as the tracker)."""
    out = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            p = line.strip().split(",")
            if len(p) < 7:
                if line.strip():
                    raise ValueError("%s:%d: expected at least 7 columns" % (path, n))
                continue
            fr, l, t, w, h, s = int(float(p[0])), float(p[2]), float(p[3]), float(p[4]), float(p[5]), float(p[6])
            if not (w > 0 and h > 0 and math.isfinite(s)):
                continue
            out.setdefault(fr, []).append((l, t, w, h, s))
    return out


def read_gt(path):
    """gt.txt -> {frame: (positive boxes, ignored boxes)}, boxes as (l, t, w, h).
    9-column MOT17 rows: class 1 with consider 1 is a pedestrian; consider 0 or a distractor class is ignored
    (other classes, e.g. cars, are background). Shorter MOT15 rows: conf != 0 is a pedestrian."""
    out = {}
    with open(path) as f:
        for line in f:
            p = line.strip().split(",")
            if len(p) < 6:
                continue
            fr = int(float(p[0]))
            box = tuple(float(x) for x in p[2:6])
            pos, ign = out.setdefault(fr, ([], []))
            if len(p) == 9:
                consider, cls = int(float(p[6])), int(float(p[7]))
                if cls == 1 and consider == 1:
                    pos.append(box)
                elif cls == 1 or cls in IGNORED_CLASSES:
                    ign.append(box)
            elif len(p) < 7 or float(p[6]) != 0:
                pos.append(box)
    return out


def iou_matrix(a, b):
    """IoU of (l, t, w, h) boxes: len(a) x len(b)."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    a, b = np.asarray(a, float)[:, :4], np.asarray(b, float)[:, :4]
    ax2, ay2, bx2, by2 = a[:, 0] + a[:, 2], a[:, 1] + a[:, 3], b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax2[:, None], bx2[None]) - np.maximum(a[:, 0][:, None], b[:, 0][None]), 0, None)
    ih = np.clip(np.minimum(ay2[:, None], by2[None]) - np.maximum(a[:, 1][:, None], b[:, 1][None]), 0, None)
    inter = iw * ih
    return inter / (a[:, 2:3] * a[:, 3:4] + (b[:, 2] * b[:, 3])[None] - inter)


# ------------------------------------------------------------------------------------------ features
class QuantileWindow:
    """The online score quantile of active_policy.cc: the last `window` scores of the source, each frame's
    scores added in ascending order before its detections are ranked."""

    def __init__(self, window=QUANTILE_WINDOW):
        self.window, self.ring, self.sorted = window, [], []
        self.head = 0

    def add_frame(self, scores):
        for s in sorted(scores):
            if len(self.ring) < self.window:
                self.ring.append(s)
            else:
                old = self.ring[self.head]
                del self.sorted[bisect.bisect_left(self.sorted, old)]
                self.ring[self.head] = s
                self.head = (self.head + 1) % self.window
            bisect.insort(self.sorted, s)

    def quantile(self, s):
        lo, hi = bisect.bisect_left(self.sorted, s), bisect.bisect_right(self.sorted, s)
        return (lo + 0.5 * (hi - lo)) / len(self.sorted)


def frame_features(dets, prev, width, height, qwin):
    """All FEATURES of every detection of one frame (after qwin.add_frame of its scores): len(dets) x 8."""
    n = len(dets)
    out = np.zeros((n, len(FEATURES)))
    if n == 0:
        return out
    iou = iou_matrix(dets, dets)
    np.fill_diagonal(iou, 0.0)
    sc = np.array([d[4] for d in dets])
    higher = sc[None, :] > sc[:, None]
    sup = iou_matrix(dets, prev).max(axis=1) if len(prev) else np.zeros(n)
    for i, (l, t, w, h, s) in enumerate(dets):
        out[i] = [qwin.quantile(s), s, math.log(h / height), math.log(w / h), (t + h) / height,
                  iou[i].max() if n > 1 else 0.0, (iou[i] * higher[i]).max() if n > 1 else 0.0, sup[i]]
    return out


def sequence_samples(seq_dir):
    """Features, labels and frame numbers of every labelled detection of a sequence folder."""
    info = seqinfo(seq_dir)
    dets = read_dets(os.path.join(seq_dir, "det", "det.txt"))
    gt = read_gt(os.path.join(seq_dir, "gt", "gt.txt"))
    qwin = QuantileWindow()
    X, y, fr, prev = [], [], [], []
    stats = {"detections": 0, "positives": 0, "ignored": 0}
    last = max(list(dets) + [0])
    for f in range(1, last + 1):
        d = dets.get(f, [])
        qwin.add_frame([x[4] for x in d])
        feats = frame_features(d, prev, info["width"], info["height"], qwin)
        prev = d
        if not d or f not in gt:
            continue  # frames beyond the annotated ones (FRCNN-mini) are not labelled
        pos, ign = gt[f]
        lab = np.zeros(len(d))
        if pos:
            m = iou_matrix(d, pos)
            r, c = linear_sum_assignment(-m)
            for i, j in zip(r, c):
                if m[i, j] >= 0.5:
                    lab[i] = 1
        ig = iou_matrix(d, ign).max(axis=1) if ign else np.zeros(len(d))
        for i in range(len(d)):
            stats["detections"] += 1
            if lab[i] == 0 and ig[i] >= 0.5:
                stats["ignored"] += 1
                continue
            X.append(feats[i])
            y.append(lab[i])
            fr.append(f)
            stats["positives"] += int(lab[i])
    return np.array(X).reshape(-1, len(FEATURES)), np.array(y), np.array(fr), stats


# ---------------------------------------------------------------------------------------------- model
def fit(X, y, l2=L2):
    """Standardise, then L2 logistic regression by Newton's method -> (mean, scale, weights, bias)."""
    mu = X.mean(axis=0)
    sd = X.std(axis=0)
    sd[sd < 1e-9] = 1.0
    Z = np.hstack([(X - mu) / sd, np.ones((len(X), 1))])
    w = np.zeros(Z.shape[1])
    reg = np.full(Z.shape[1], l2)
    reg[-1] = 0.0
    for _ in range(100):
        p = 1.0 / (1.0 + np.exp(-Z @ w))
        g = Z.T @ (p - y) + reg * w
        H = (Z * (p * (1 - p))[:, None]).T @ Z + np.diag(reg) + 1e-9 * np.eye(len(w))
        step = np.linalg.solve(H, g)
        w -= step
        if np.abs(step).max() < 1e-10:
            break
    return mu, sd, w[:-1], float(w[-1])


def predict(model, X):
    mu, sd, w, b = model
    return 1.0 / (1.0 + np.exp(-(((X - mu) / sd) @ w + b)))


def folds_of(groups, frames):
    """Leave-one-sequence-out when there are several sequences, else 5 contiguous frame blocks."""
    names = sorted(set(groups))
    if len(names) > 1:
        return [groups == g for g in names], "leave one sequence out (%s)" % ", ".join(names)
    edges = np.quantile(frames, np.linspace(0, 1, 6))
    blk = np.clip(np.searchsorted(edges, frames, side="right") - 1, 0, 4)
    return [blk == k for k in range(5)], "5 contiguous frame blocks of %s" % names[0]


def auc(p, y):
    pos, neg = p[y == 1], p[y == 0]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    order = np.argsort(np.r_[pos, neg], kind="mergesort")
    ranks = np.empty(len(order))
    ranks[order] = np.arange(1, len(order) + 1)
    return float((ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def load_samples(seq_dirs):
    """Samples of every sequence folder (validation sequences refused) -> (X all FEATURES, y, groups, frames, stats)."""
    Xs, ys, gs, fs, data = [], [], [], [], []
    for sd in seq_dirs:
        seq = os.path.basename(os.path.normpath(sd))
        if any(seq.startswith(v) for v in VALIDATION):
            raise SystemExit("active_policy: %s is a validation sequence; never train on it" % seq)
        X, y, fr, st = sequence_samples(sd)
        Xs.append(X)
        ys.append(y)
        gs += [seq] * len(y)
        fs.append(fr)
        st["sequence"] = seq
        data.append(st)
    return np.vstack(Xs), np.concatenate(ys), np.array(gs), np.concatenate(fs), data


def cross_validate(X, y, groups, frames):
    """Out-of-fold probabilities and the net gain (accepted positives - accepted negatives) per THRESHOLDS."""
    folds, how = folds_of(groups, frames)
    oof = np.zeros(len(y))
    for test in folds:
        if test.all() or not test.any() or y[~test].min() == y[~test].max():
            continue
        oof[test] = predict(fit(X[~test], y[~test]), X[test])
    gain = [int(((oof >= t) & (y == 1)).sum() - ((oof >= t) & (y == 0)).sum()) for t in THRESHOLDS]
    return oof, gain, how


def train_family(name, seq_dirs, features, note="", samples=None):
    cols = [FEATURES.index(f) for f in features]
    X, y, groups, frames, data = samples or load_samples(seq_dirs)
    X = X[:, cols]
    if len(y) < 10 or y.min() == y.max():
        raise SystemExit("active_policy: %s: too few labelled detections (%d) or a single class" % (name, len(y)))
    oof, gain, how = cross_validate(X, y, groups, frames)
    best = THRESHOLDS[int(np.argmax(gain))]
    model = fit(X, y)
    mu, sd, w, b = model
    p = predict(model, X)
    return {
        "format": FORMAT,
        "family": name,
        "features": list(features),
        "mean": [float(v) for v in mu],
        "scale": [float(v) for v in sd],
        "weights": [float(v) for v in w],
        "bias": b,
        "threshold": best,
        "quantile_window": QUANTILE_WINDOW,
        "trained_on": data,
        "note": note,
        "cross_validation": {
            "folds": how,
            "thresholds": THRESHOLDS,
            "net_gain": gain,
            "auc": round(auc(oof, y), 4),
            "accept_all_net_gain": int((y == 1).sum() - (y == 0).sum()),
        },
        "training_fit": {"auc": round(auc(p, y), 4), "samples": int(len(y)), "positives": int(y.sum())},
    }


def ablation(names):
    """Cross-validated AUC and best net gain of every feature set of ABLATION, per family (Markdown table)."""
    print("| family | features | CV AUC | threshold | net gain | accept all |")
    print("|---|---|---|---|---|---|")
    for n in names:
        X, y, g, fr, _ = load_samples([os.path.join(MOT, s) for s in FAMILIES[n][0]])
        for feats in ABLATION:
            oof, gain, _ = cross_validate(X[:, [FEATURES.index(f) for f in feats]], y, g, fr)
            print("| %s | %s | %.3f | %.2f | %d | %d |" % (n, ", ".join(feats), auc(oof, y),
                                                         THRESHOLDS[int(np.argmax(gain))], max(gain),
                                                         int((y == 1).sum() - (y == 0).sum())))


def parity_fixture(path):
    """A small policy, three frames of detections and this module's features and probabilities for them:
    the file tests/pipeline/association/active_policy_test.cc checks the C++ side against."""
    rng = np.random.RandomState(3)
    pol = {"format": FORMAT, "family": "parity", "features": list(FEATURES),
           "mean": [round(v, 3) for v in rng.uniform(-1, 1, len(FEATURES))],
           "scale": [round(v, 3) for v in rng.uniform(0.2, 2, len(FEATURES))],
           "weights": [round(v, 3) for v in rng.uniform(-1.5, 1.5, len(FEATURES))],
           "bias": 0.25, "threshold": 0.5, "quantile_window": 7}
    height = 480
    frames = []
    for f in range(1, 5):
        dets = []
        for k in range(3 + f % 2):
            l, t = float(rng.randint(0, 500)), float(rng.randint(0, 300))
            dets.append((l, t, float(rng.randint(20, 80)), float(rng.randint(60, 180)), float(rng.randint(0, 5))))
        if f == 2:
            dets.append((dets[0][0] + 5, dets[0][1] + 5, dets[0][2], dets[0][3], dets[0][4] + 1))  # a duplicate
        frames.append(dets)
    frames.insert(2, [])  # a frame without detections
    qwin, prev = QuantileWindow(pol["quantile_window"]), []
    mu, sd, w = np.array(pol["mean"]), np.array(pol["scale"]), np.array(pol["weights"])
    out = []
    for f, dets in enumerate(frames, 1):
        qwin.add_frame([d[4] for d in dets])
        feats = frame_features(dets, prev, 640, height, qwin)
        prev = dets
        prob = predict((mu, sd, w, pol["bias"]), feats) if len(dets) else np.zeros(0)
        out.append({"frame": f, "detections": [list(d) for d in dets], "features": feats.tolist(),
                    "probability": prob.tolist()})
    fixture = {"policy": pol, "height": height, "frames": out,
               "written_by": "training/active_policy.py --parity-fixture " + os.path.relpath(path, REPO)}
    with open(path, "w") as fh:
        json.dump(fixture, fh, indent=1)
        fh.write("\n")
    return fixture


def write(policy, path, command):
    policy = dict(policy, command=command)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(policy, f, indent=1)
        f.write("\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--family", action="append", default=[], help="family to train (default: all of FAMILIES)")
    ap.add_argument("--seq", action="append", default=[], help="a training sequence folder (a new detector)")
    ap.add_argument("--out-dir", default=os.path.join(REPO, "models", "active"))
    ap.add_argument("--out", default="", help="with --seq: the policy file (default OUT_DIR/FAMILY.json)")
    ap.add_argument("--ablation", action="store_true", help="print the cross-validation of the feature sets, write nothing")
    ap.add_argument("--parity-fixture", default="", metavar="FILE", help="write the C++ parity fixture, nothing else")
    a = ap.parse_args(argv)
    if a.parity_fixture:
        parity_fixture(a.parity_fixture)
        return 0
    for n in a.family if not a.seq else []:
        if n not in FAMILIES:
            ap.error("unknown family %r (known: %s; a new detector needs --seq)" % (n, ", ".join(FAMILIES)))
    if a.ablation:
        ablation(a.family or list(FAMILIES))
        return 0
    if a.seq:
        if len(a.family) != 1:
            ap.error("--seq needs exactly one --family (the name of the new detector)")
        jobs = [(a.family[0], [os.path.abspath(s) for s in a.seq], "sequences given with --seq", a.out)]
        cmd = "training/active_policy.py --family %s %s" % (a.family[0], " ".join("--seq " + s for s in a.seq))
    else:
        names = a.family or list(FAMILIES)
        jobs = [(n, [os.path.join(MOT, s) for s in FAMILIES[n][0]], FAMILIES[n][1], "") for n in names]
        cmd = "training/active_policy.py" + "".join(" --family " + n for n in a.family)
    for name, seqs, note, out in jobs:
        pol = train_family(name, seqs, DEFAULT_FEATURES, note)
        path = out or os.path.join(a.out_dir, name + ".json")
        write(pol, path, cmd)
        cv = pol["cross_validation"]
        print("%-8s %5d samples (%d positive) AUC %.3f (cross-validated), threshold %.2f: net gain %d vs %d "
              "accepting all -> %s" % (name, pol["training_fit"]["samples"], pol["training_fit"]["positives"],
                                       cv["auc"], pol["threshold"], max(cv["net_gain"]), cv["accept_all_net_gain"],
                                       os.path.relpath(path, os.getcwd())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
