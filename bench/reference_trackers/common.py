"""Shared parts of the reference trackers: MOTChallenge I/O, the score rule, IoU, assignment.

Scores (SCORE_RULES; the rule of the comparison is "auto"): ByteTrack's and OC-SORT's published
thresholds are on detector scores that are probabilities in [0, 1] (YOLOX). Where a det file's scores
are probabilities (every score of the file, after the --min-score filter, in [0, 1]; PETS09-S3MF1's
boxes here), the trackers get them raw, as their official evaluations run. Where they are not (MOT15
ACF about 0..140, MOT17 DPM about -0.5..5), a threshold on them means nothing, so every given box scores
1: every box the detector published (and the shared filter kept) counts as a confident one, and the
thresholds are off.

"cdf" (a sensitivity check, labelled so in the report, never the comparison's rule) replaces every
score of a sequence by its empirical CDF over the sequence's detections (the ones the tracker is given),
u(s) = #{detections with score <= s} / N, in (0, 1], and applies the published thresholds to u: "score
> 0.6" keeps the upper 40 % of the sequence's detections. The rules read only the detections, never
the ground truth.
"""
import numpy as np
from scipy.optimize import linear_sum_assignment


def read_dets(path, min_score=-np.inf):
    """det.txt -> {frame: array N x 5 of [x1, y1, x2, y2, raw score]} (rows with score < min_score dropped)."""
    rows = []
    with open(path) as f:
        for line in f:
            p = line.strip().split(",")
            if len(p) < 7:
                continue
            fr, l, t, w, h, s = int(float(p[0])), float(p[2]), float(p[3]), float(p[4]), float(p[5]), float(p[6])
            if not (s >= min_score):
                continue
            rows.append((fr, l, t, l + w, t + h, s))
    return rows


def cdf_scores(rows):
    """The per-sequence score mapping of the module docstring: raw scores -> empirical CDF in (0, 1]."""
    raw = np.array([r[5] for r in rows], dtype=float)
    if len(raw) == 0:
        return raw
    srt = np.sort(raw)
    return np.searchsorted(srt, raw, side="right") / float(len(raw))


SCORE_RULES = ["auto", "raw", "one", "cdf"]


def are_probabilities(rows):
    """True when every score of the rows lies in [0, 1] (and there is one)."""
    return bool(rows) and all(0.0 <= r[5] <= 1.0 for r in rows)


def scores_by_rule(rows, rule):
    """The scores the tracker sees under `rule` (SCORE_RULES; see the module docstring), and the rule applied."""
    if rule == "auto":
        rule = "raw" if are_probabilities(rows) else "one"
    if rule == "raw":
        return np.array([r[5] for r in rows], dtype=float), rule
    if rule == "one":
        return np.ones(len(rows)), rule
    if rule == "cdf":
        return cdf_scores(rows), rule
    raise ValueError("unknown score rule %r (known: %s)" % (rule, ", ".join(SCORE_RULES)))


def by_frame(rows, scores):
    out = {}
    for r, u in zip(rows, scores):
        out.setdefault(r[0], []).append([r[1], r[2], r[3], r[4], u])
    return {k: np.array(v, dtype=float) for k, v in out.items()}


def write_results(path, results):
    """results: list of (frame, id, x1, y1, x2, y2, score) -> MOTChallenge frame,id,left,top,w,h,conf,-1,-1,-1."""
    with open(path, "w") as f:
        for fr, tid, x1, y1, x2, y2, s in sorted(results, key=lambda r: (r[0], r[1])):
            f.write("%d,%d,%.2f,%.2f,%.2f,%.2f,%.4f,-1,-1,-1\n" % (fr, tid, x1, y1, x2 - x1, y2 - y1, s))


def iou_batch(a, b):
    """IoU of every box of a (N x >=4, x1y1x2y2) with every box of b (M x >=4): N x M (SORT's iou_batch)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size == 0 or b.size == 0:
        return np.zeros((len(a), len(b)))
    bb_gt = b[None, :, :4]
    bb_test = a[:, None, :4]
    xx1 = np.maximum(bb_test[..., 0], bb_gt[..., 0])
    yy1 = np.maximum(bb_test[..., 1], bb_gt[..., 1])
    xx2 = np.minimum(bb_test[..., 2], bb_gt[..., 2])
    yy2 = np.minimum(bb_test[..., 3], bb_gt[..., 3])
    w = np.maximum(0.0, xx2 - xx1)
    h = np.maximum(0.0, yy2 - yy1)
    wh = w * h
    return wh / ((bb_test[..., 2] - bb_test[..., 0]) * (bb_test[..., 3] - bb_test[..., 1])
                 + (bb_gt[..., 2] - bb_gt[..., 0]) * (bb_gt[..., 3] - bb_gt[..., 1]) - wh)


def linear_assignment(cost):
    """Min-cost assignment (SORT / OC-SORT's linear_assignment): K x 2 array of [row, col]."""
    r, c = linear_sum_assignment(cost)
    return np.stack([r, c], axis=1) if len(r) else np.empty((0, 2), dtype=int)


def match_iou(iou, iou_threshold, cost):
    """SORT's and OC-SORT's matching step, as both official repositories write it: when
    every detection and track has at most one pair above the IoU threshold, those pairs;
    otherwise a min-`cost` assignment. Assigned pairs below the threshold are dropped.
    Returns (matches K x 2 of [det, track], unmatched dets, unmatched tracks)."""
    if min(iou.shape) > 0:
        a = (iou > iou_threshold).astype(np.int32)
        if a.sum(1).max() == 1 and a.sum(0).max() == 1:
            matched = np.stack(np.where(a), axis=1)
        else:
            matched = linear_assignment(cost)
    else:
        matched = np.empty((0, 2), dtype=int)
    um_d = [d for d in range(iou.shape[0]) if d not in matched[:, 0]]
    um_t = [t for t in range(iou.shape[1]) if t not in matched[:, 1]]
    matches = []
    for m in matched:
        if iou[m[0], m[1]] < iou_threshold:
            um_d.append(m[0])
            um_t.append(m[1])
        else:
            matches.append(m.reshape(1, 2))
    matches = np.concatenate(matches, axis=0) if matches else np.empty((0, 2), dtype=int)
    return matches, np.array(um_d, dtype=int), np.array(um_t, dtype=int)


def lapjv_limited(cost, thresh):
    """ByteTrack's matching.linear_assignment: lap.lapjv(cost, extend_cost=True, cost_limit=thresh).

    lapjv's extension: an (n+m) square matrix whose off-blocks cost thresh/2 (leaving a row or a column
    unmatched), so a pair is only taken where its cost is below thresh. Returns matches, unmatched rows,
    unmatched columns."""
    n, m = cost.shape
    if n == 0 or m == 0:
        return np.empty((0, 2), dtype=int), np.arange(n), np.arange(m)
    ext = np.full((n + m, n + m), thresh / 2.0)
    ext[n:, m:] = 0.0
    ext[:n, :m] = cost
    r, c = linear_sum_assignment(ext)
    matches = [(i, j) for i, j in zip(r, c) if i < n and j < m and cost[i, j] <= thresh]
    mr = {i for i, _ in matches}
    mc = {j for _, j in matches}
    return (np.array(matches, dtype=int).reshape(-1, 2), np.array([i for i in range(n) if i not in mr], dtype=int),
            np.array([j for j in range(m) if j not in mc], dtype=int))


class KalmanFilter:
    """filterpy.kalman.KalmanFilter's predict/update (x, P, F, H, Q, R), as SORT and OC-SORT use it."""

    def __init__(self, dim_x, dim_z):
        self.x = np.zeros((dim_x, 1))
        self.P = np.eye(dim_x)
        self.Q = np.eye(dim_x)
        self.F = np.eye(dim_x)
        self.H = np.zeros((dim_z, dim_x))
        self.R = np.eye(dim_z)
        self._I = np.eye(dim_x)

    def predict(self):
        self.x = self.F @ self.x
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, z):
        y = z - self.H @ self.x
        PHT = self.P @ self.H.T
        S = self.H @ PHT + self.R
        K = PHT @ np.linalg.inv(S)
        self.x = self.x + K @ y
        I_KH = self._I - K @ self.H
        self.P = I_KH @ self.P @ I_KH.T + K @ self.R @ K.T


def box_kf():
    """SORT's constant-velocity filter on [u, v, s, r, u', v', s'] with its published noise settings."""
    kf = KalmanFilter(7, 4)
    kf.F = np.array([[1, 0, 0, 0, 1, 0, 0], [0, 1, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0, 1], [0, 0, 0, 1, 0, 0, 0],
                     [0, 0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 0, 1]], dtype=float)
    kf.H = np.array([[1, 0, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0, 0]],
                    dtype=float)
    kf.R[2:, 2:] *= 10.0
    kf.P[4:, 4:] *= 1000.0  # unobservable initial velocities: high uncertainty
    kf.P *= 10.0
    kf.Q[-1, -1] *= 0.01
    kf.Q[4:, 4:] *= 0.01
    return kf


def bbox_to_z(b):
    w, h = b[2] - b[0], b[3] - b[1]
    return np.array([b[0] + w / 2.0, b[1] + h / 2.0, w * h, w / float(h)]).reshape((4, 1))


def x_to_bbox(x):
    with np.errstate(invalid="ignore", divide="ignore"):  # as SORT: a negative area gives NaN, dropped by the caller
        w = np.sqrt(x[2, 0] * x[3, 0])
        h = x[2, 0] / w
    return np.array([x[0, 0] - w / 2.0, x[1, 0] - h / 2.0, x[0, 0] + w / 2.0, x[1, 0] + h / 2.0])
