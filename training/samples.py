"""Training/validation samples for the cue networks, cut from MOTChallenge gt.

One sample = a target history of L in 1..HIST steps plus one candidate detection:
    vel  (HIST, 2)   motion input per step (zero past L)
    grid (HIST, 49)  occupancy grid per step
    app  (HIST,)     index into the embedding table (-1 = none / padding)
    cvel (2,), cgrid (49,), capp ()   the candidate's inputs
    L, label (1 = the candidate is the target's own next box)
Each history gives one positive and one negative, as the tracker meets them at run time:
  * the gap from the target's last history box to the candidate spans up to the longest occlusion
    the tracker bridges (MAX_OCCLUSION_S = 2 s, MDP's 50 frames at 25 fps, in frames of the
    sequence's rate): gap 1 with p = 0.5, else uniform in 2..max_gap;
  * the positive candidate is the detector's box of the target (det.txt, IoU >= 0.5 with the gt
    box) with p = 0.5 when the frame has one, else the (jittered) gt box;
  * the negative is, when the frame has one (det.txt):
      p = 0.2  a detector false alarm (a det.txt box of IoU < 0.3 with every gt box), the nearest
               of them to the true box with p = 0.5,
      p = 0.15 a duplicate (a det.txt box on the target that is not its best-fitting box:
               0.3 <= IoU < 0.5, or a second box of IoU >= 0.5),
      else     another target's box: one of the 3 nearest (neighbours) with p = 0.5, else any.
Detector boxes get ids -(1 + frame * 10000 + k) (k = row of the frame in det.txt), so appearance
functions can tell them apart (crops of det boxes exist where the sequence has images).

Definitions (shared with the C++ tracker; see docs/training.md):
  centre c = (l + w/2, t + h/2); h_ref = height of the target's last history box.
  velocity between observations a -> b:  v = (c_b - c_a) / (h_ref * (f_b - f_a) / fps)
  (box heights per second), then u = sign(v) * log(1 + |v|) per component.
  Step 1's velocity uses the track's observation before it; if there is none, 0.
  The candidate's velocity is from the target's last history box to the candidate.
  Occupancy grid of a box at centre (x, y) in frame f of a W x H image:
  cw = W/15, ch = H/15; every *other* box j of frame f with centre (xj, yj) sets cell
  m = floor((xj - x)/cw + 3.5), n = floor((yj - y)/ch + 3.5) when 0 <= m, n < 7;
  grid index n*7 + m (row-major, n = row = y), value 1.0 (logical OR).
  For the candidate: the other boxes of the candidate's frame (all detections but
  the candidate itself).
"""
import numpy as np

from . import common

HIST = 6
GRID_FULL = 15
GRID = 7
MAX_OCCLUSION_S = 2.0   # MDP's 50 frames at 25 fps
P_FALSE_ALARM, P_DUPLICATE = 0.2, 0.15
# The score floor of the detector's boxes the tracker keeps on a source without pixels
# (bench/accuracy_report.py's `detector.min_score: 0` on the MOT17 DPM boxes).
DET_MIN_SCORE = 0.0


def det_id(frame, k):
    return -(1 + frame * 10000 + k)


def iou(a, b):
    """a (4,), b (N,4) l,t,w,h -> (N,)"""
    x1 = np.maximum(a[0], b[:, 0]); y1 = np.maximum(a[1], b[:, 1])
    x2 = np.minimum(a[0] + a[2], b[:, 0] + b[:, 2]); y2 = np.minimum(a[1] + a[3], b[:, 1] + b[:, 3])
    inter = np.maximum(0, x2 - x1) * np.maximum(0, y2 - y1)
    return inter / (a[2] * a[3] + b[:, 2] * b[:, 3] - inter + 1e-9)


def read_dets(seq, scores=False):
    """det.txt -> {frame: boxes (N,4) l,t,w,h} (every box, whatever its score); scores=True: also
    {frame: scores (N,)}. Row k of a frame is the k-th box of that frame in the file (det_id)."""
    import os
    path = os.path.join(common.MOT, seq, "det", "det.txt")
    if not os.path.exists(path):
        return ({}, {}) if scores else {}
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    out, sc = {}, {}
    for r in rows:
        if r[4] > 1 and r[5] > 1:
            out.setdefault(int(r[0]), []).append(r[2:6])
            sc.setdefault(int(r[0]), []).append(r[6])
    boxes = {f: np.array(v, np.float64) for f, v in out.items()}
    return (boxes, {f: np.array(v, np.float64) for f, v in sc.items()}) if scores else boxes


def classify_dets(gt_ids, gt_boxes, dets):
    """For one frame -> (match, fa, dup): match {gt id: det row} (best box of IoU >= 0.5),
    fa [rows of IoU < 0.3 with every gt box], dup {gt id: [rows]} (0.3 <= IoU and not its match)."""
    match, fa, dup = {}, [], {}
    if len(dets) == 0:
        return match, fa, dup
    M = np.stack([iou(g, dets) for g in gt_boxes]) if len(gt_boxes) else np.zeros((0, len(dets)))
    best_gt = M.argmax(0) if len(gt_boxes) else None
    for k in range(len(dets)):
        if len(gt_boxes) == 0 or M[best_gt[k], k] < 0.3:
            fa.append(k)
    for gi, i in enumerate(gt_ids):
        k = int(M[gi].argmax())
        if M[gi, k] >= 0.5 and best_gt[k] == gi:
            match[int(i)] = k
        d = [int(j) for j in np.where(M[gi] >= 0.3)[0] if best_gt[j] == gi and j != match.get(int(i), -1)]
        if d:
            dup[int(i)] = d
    return match, fa, dup


def vel_transform(v):
    return np.sign(v) * np.log1p(np.abs(v))


def occupancy(cx, cy, ox, oy, W, H):
    g = np.zeros(GRID * GRID, np.float32)
    if len(ox) == 0:
        return g
    cw, ch = W / GRID_FULL, H / GRID_FULL
    m = np.floor((ox - cx) / cw + 3.5).astype(np.int64)
    n = np.floor((oy - cy) / ch + 3.5).astype(np.int64)
    ok = (m >= 0) & (m < GRID) & (n >= 0) & (n < GRID)
    g[n[ok] * GRID + m[ok]] = 1.0
    return g


class SeqData:
    def __init__(self, seq, crop_index=None):
        """crop_index: optional {(frame, id): row in the embedding table}."""
        self.info = common.read_seqinfo(seq)
        self.name = seq
        fr = common.read_gt(seq)
        self.frames = {}
        for f, lst in fr.items():
            a = np.array([(i, l, t, w, h) for (i, l, t, w, h, v) in lst], dtype=np.float64)
            self.frames[f] = (a[:, 0].astype(np.int64), a[:, 1:5])
        self.tracks = {i: t for i, t in common.tracks_from_frames(fr).items() if len(t[0]) >= 2}
        self.ids = sorted(self.tracks)
        self.crop_index = crop_index
        self.dets, self.det_scores = read_dets(seq, scores=True)
        self._det_cls = {}
        self._det_tracks = {}

    def det_tracks(self, min_score):
        """The tracks as the tracker sees them: {gt id: (frames, det rows)} of the frames where the
        detector's best box of that person (IoU >= 0.5, score >= min_score) exists; and
        {frame: det rows kept} (score >= min_score)."""
        if min_score not in self._det_tracks:
            kept, tr = {}, {}
            for f in sorted(self.frames):
                dets = self.dets.get(f, np.zeros((0, 4)))
                rows = np.where(self.det_scores.get(f, np.zeros(0)) >= min_score)[0]
                kept[f] = rows
                ids, boxes = self.frames[f]
                match, _, _ = classify_dets(ids, boxes, dets[rows])
                for i, k in match.items():
                    tr.setdefault(i, ([], []))
                    tr[i][0].append(f); tr[i][1].append(int(rows[k]))
            tr = {i: (np.array(a, np.int64), np.array(b, np.int64)) for i, (a, b) in tr.items() if len(a) >= 2}
            self._det_tracks[min_score] = (tr, kept)
        return self._det_tracks[min_score]

    def det_classes(self, f):
        if f not in self._det_cls:
            ids, boxes = self.frames[f]
            self._det_cls[f] = classify_dets(ids, boxes, self.dets.get(f, np.zeros((0, 4))))
        return self._det_cls[f]


def _jit(box, rng, s=0.02):
    l, t, w, h = box
    cx, cy = l + w / 2 + rng.randn() * s * h, t + h / 2 + rng.randn() * s * h
    h2 = h * np.exp(rng.randn() * 1.5 * s)
    return cx, cy, h2


def _others(sd, f, exclude_id, rng, drop):
    ids, boxes = sd.frames[f]
    keep = ids != exclude_id if exclude_id is not None else np.ones(len(ids), bool)
    if drop > 0:
        keep &= rng.rand(len(ids)) >= drop
    b = boxes[keep]
    return b[:, 0] + b[:, 2] / 2, b[:, 1] + b[:, 3] / 2


def make_pairs(sd, n_hist, rng, app_fn=None, jitter=True, drop=0.1, max_gap=None, detector=True, p_gap1=0.5):
    """-> dict of arrays with 2*n_hist samples (fewer if a history has no negative).
    app_fn(sd, id, frame, slot) -> embedding-table row (or -1); slot = position
    in the target's observation list (used by the synthetic appearance); id < 0 is a det.txt box
    (det_id). max_gap: frames, default MAX_OCCLUSION_S at the sequence's fps. detector=False: the
    gt-only samples (gt positives, other targets as negatives). p_gap1: probability of gap 1."""
    W, H, fps = sd.info["width"], sd.info["height"], sd.info["fps"]
    if max_gap is None:
        max_gap = max(2, int(round(MAX_OCCLUSION_S * fps)))
    detector = detector and bool(sd.dets)
    out = {k: [] for k in ("vel", "grid", "app", "cvel", "cgrid", "capp", "L", "label")}
    tries = 0
    while len(out["L"]) < 2 * n_hist and tries < 20 * n_hist:
        tries += 1
        tid = sd.ids[rng.randint(len(sd.ids))]
        tf, tb, _ = sd.tracks[tid]
        L = HIST if rng.rand() < 0.5 else rng.randint(1, HIST)
        # strides between history observations (occasional missed frames)
        strides = rng.choice([1, 1, 1, 1, 1, 1, 2, 2, 3, 4], size=L)
        gap = 1 if rng.rand() < p_gap1 else rng.randint(2, max_gap + 1)
        need = int(strides[1:].sum()) + gap
        if len(tf) <= need:
            continue
        last = rng.randint(int(strides[1:].sum()), len(tf) - gap)
        idx = [last]
        for s in strides[:0:-1]:
            idx.append(idx[-1] - int(s))
        idx = idx[::-1]
        prev = idx[0] - int(strides[0])
        cidx = last + gap
        fc = int(tf[cidx])
        oids, oboxes = sd.frames[fc]
        cand_others = np.where(oids != tid)[0]
        if len(cand_others) == 0:
            continue
        jb = [(_jit(tb[i], rng) if jitter else _jit(tb[i], rng, 0)) for i in idx]
        h_ref = jb[-1][2]
        vel = np.zeros((HIST, 2), np.float32)
        grid = np.zeros((HIST, GRID * GRID), np.float32)
        app = -np.ones(HIST, np.int64)
        pc = None
        if prev >= 0:
            p = _jit(tb[prev], rng) if jitter else _jit(tb[prev], rng, 0)
            pc = (p[0], p[1], int(tf[prev]))
        for s, (i, (cx, cy, _)) in enumerate(zip(idx, jb)):
            f = int(tf[i])
            if pc is not None:
                dt = (f - pc[2]) / fps
                vel[s] = vel_transform(np.array([cx - pc[0], cy - pc[1]]) / (h_ref * dt))
            pc = (cx, cy, f)
            ox, oy = _others(sd, f, tid, rng, drop)
            grid[s] = occupancy(cx, cy, ox, oy, W, H)
            if app_fn is not None:
                app[s] = app_fn(sd, tid, f, i)
        f_last = int(tf[last])
        dt = (fc - f_last) / fps
        # positive: own box (the detector's when it has one, p = 0.5); negative: a false alarm, a
        # duplicate, or another target's box in frame fc (module docstring)
        pos_box, pos_id, pos_det = tb[cidx], tid, False
        pcx, pcy = pos_box[0] + pos_box[2] / 2, pos_box[1] + pos_box[3] / 2
        neg = None
        if detector:
            match, fa, dup = sd.det_classes(fc)
            dets = sd.dets.get(fc, np.zeros((0, 4)))
            if tid in match and rng.rand() < 0.5:
                k = match[tid]
                pos_box, pos_id, pos_det = dets[k], det_id(fc, k), True
            u = rng.rand()
            if u < P_FALSE_ALARM and fa:
                if rng.rand() < 0.5:
                    fb = dets[fa]
                    k = fa[int(np.argmin((fb[:, 0] + fb[:, 2] / 2 - pcx) ** 2 + (fb[:, 1] + fb[:, 3] / 2 - pcy) ** 2))]
                else:
                    k = fa[rng.randint(len(fa))]
                neg = (det_id(fc, k), dets[k])
            elif u < P_FALSE_ALARM + P_DUPLICATE and tid in dup:
                k = dup[tid][rng.randint(len(dup[tid]))]
                neg = (det_id(fc, k), dets[k])
        if neg is None:
            if rng.rand() < 0.5:
                ob = oboxes[cand_others]
                d = (ob[:, 0] + ob[:, 2] / 2 - pcx) ** 2 + (ob[:, 1] + ob[:, 3] / 2 - pcy) ** 2
                near = cand_others[np.argsort(d)[:3]]
                j = near[rng.randint(len(near))]
            else:
                j = cand_others[rng.randint(len(cand_others))]
            neg = (int(oids[j]), oboxes[j])
        for label, cid, cbox in ((1, pos_id, pos_box), (0, neg[0], neg[1])):
            det_box = cid < 0
            ccx, ccy, _ = _jit(cbox, rng) if jitter and not det_box else _jit(cbox, rng, 0)
            cvel = vel_transform(np.array([ccx - pc[0], ccy - pc[1]]) / (h_ref * dt)).astype(np.float32)
            # other boxes of the frame: the gt boxes but the candidate's own (a false alarm or a
            # duplicate has none: the person's real box is another box of the frame, as at run time)
            ox, oy = _others(sd, fc, tid if label == 1 else (None if det_box else cid), rng, drop)
            cgrid = occupancy(ccx, ccy, ox, oy, W, H)
            if app_fn is not None:
                slot = cidx if label == 1 else int(np.searchsorted(sd.tracks[cid][0], fc)) if cid in sd.tracks else 0
                capp = app_fn(sd, cid, fc, slot)
                if capp < 0 and label == 1 and pos_det:  # no crop of the det box: the gt box's
                    capp = app_fn(sd, tid, fc, slot)
            else:
                capp = -1
            for k, v in (("vel", vel), ("grid", grid), ("app", app), ("cvel", cvel), ("cgrid", cgrid),
                         ("capp", capp), ("L", L), ("label", label)):
                out[k].append(v)
    return {k: np.array(v) for k, v in out.items()}


def make_runtime_pairs(sd, n_hist, rng, app_fn=None, max_gap=None, min_score=DET_MIN_SCORE, p_next=0.5):
    """Samples as the tracker meets them: the detector's boxes are everything: a target's history is the detector's boxes of one person
    (det_tracks: the frames where the detector found that person; its misses are the gaps), the
    candidates are the boxes of a later frame, every occupancy grid is made of the other detector
    boxes of its frame (score >= min_score, as `detector.min_score` keeps them). Per history:
      * the candidate frame is the person's next detected frame with p = p_next, else a later
        detected frame at most max_gap frames after the last history box (MAX_OCCLUSION_S at the
        sequence's fps: the tracker keeps a Lost target that long); histories whose next detection
        is further away are not drawn (the tracker has dropped the target by then);
      * the positive is the person's box in that frame; the negative another box of the frame
        (a false alarm, a duplicate, another person's box): the nearest to the positive with
        p = 0.5, one of the 3 nearest with p = 0.25, else any.
    History length L = 6 with p = 0.5, else uniform in 1..5; step 1's velocity uses the box
    before the history when the track has one (as the C++ window of history + 1 observations).
    app_fn(sd, id, frame, slot) as in make_pairs, or None (app = -1: the pixel-free networks). Where
    the sequence has crops (sd.crop_index), every box is its own detector box's crop (det_id), as
    the CNN sees it at run time; otherwise the person a box shows (the gt id its box matches, or
    overlaps as a duplicate) gives its synthetic appearance, and a false alarm gets its own."""
    W, H, fps = sd.info["width"], sd.info["height"], sd.info["fps"]
    if max_gap is None:
        max_gap = max(2, int(round(MAX_OCCLUSION_S * fps)))
    tracks, kept = sd.det_tracks(min_score)
    out = {k: [] for k in ("vel", "grid", "app", "cvel", "cgrid", "capp", "L", "label")}
    ids = sorted(tracks)
    if not ids:
        return {k: np.array(v) for k, v in out.items()}
    # every (track, position) is a decision the tracker makes: draw positions uniformly
    lens = np.array([len(tracks[i][0]) - 1 for i in ids], np.float64)
    prob = lens / lens.sum()

    def centre(f, k):
        b = sd.dets[f][k]
        return b[0] + b[2] / 2, b[1] + b[3] / 2, b[3]

    def owner(f, k):
        """The gt id a kept det row shows (best match or duplicate), or None (a false alarm)."""
        ids, boxes = sd.frames[f]
        if len(ids) == 0:
            return None
        o = iou(sd.dets[f][k], boxes)
        return int(ids[int(np.argmax(o))]) if o.max() >= 0.3 else None

    def app_of(f, k, pid):
        if app_fn is None:
            return -1
        if sd.crop_index is not None:
            return app_fn(sd, det_id(f, k), f, 0)
        if pid is None:
            return app_fn(sd, det_id(f, k), f, 0)
        tfr = sd.tracks[pid][0] if pid in sd.tracks else None
        return app_fn(sd, pid, f, int(np.searchsorted(tfr, f)) if tfr is not None else 0)

    def grid_of(f, k, cx, cy):
        rows = kept[f]
        rows = rows[rows != k]
        b = sd.dets[f][rows]
        return occupancy(cx, cy, b[:, 0] + b[:, 2] / 2, b[:, 1] + b[:, 3] / 2, W, H)

    tries = 0
    while len(out["L"]) < 2 * n_hist and tries < 20 * n_hist:
        tries += 1
        tid = ids[rng.choice(len(ids), p=prob)]
        tf, tk = tracks[tid]
        L = HIST if rng.rand() < 0.5 else rng.randint(1, HIST)
        last = rng.randint(0, len(tf) - 1)
        if last + 1 < L:
            L = last + 1
        if tf[last + 1] - tf[last] > max_gap:
            continue
        if rng.rand() < p_next:
            ci = last + 1
        else:
            reach = int(np.searchsorted(tf, tf[last] + max_gap, side="right"))
            ci = rng.randint(last + 1, reach)
        fc = int(tf[ci])
        others = kept[fc][kept[fc] != tk[ci]]
        if len(others) == 0:
            continue
        idx = list(range(last - L + 1, last + 1))
        vel = np.zeros((HIST, 2), np.float32)
        grid = np.zeros((HIST, GRID * GRID), np.float32)
        app = -np.ones(HIST, np.int64)
        h_ref = centre(int(tf[last]), int(tk[last]))[2]
        pc = None
        if idx[0] > 0:
            x, y, _ = centre(int(tf[idx[0] - 1]), int(tk[idx[0] - 1]))
            pc = (x, y, int(tf[idx[0] - 1]))
        for s, i in enumerate(idx):
            f, k = int(tf[i]), int(tk[i])
            cx, cy, _ = centre(f, k)
            if pc is not None:
                vel[s] = vel_transform(np.array([cx - pc[0], cy - pc[1]]) / (h_ref * (f - pc[2]) / fps))
            pc = (cx, cy, f)
            grid[s] = grid_of(f, k, cx, cy)
            app[s] = app_of(f, k, tid)
        pcx, pcy, _ = centre(fc, int(tk[ci]))
        u = rng.rand()
        if u < 0.75:
            ob = sd.dets[fc][others]
            d = (ob[:, 0] + ob[:, 2] / 2 - pcx) ** 2 + (ob[:, 1] + ob[:, 3] / 2 - pcy) ** 2
            order = np.argsort(d)
            kn = int(others[order[0]]) if u < 0.5 else int(others[order[rng.randint(min(3, len(order)))]])
        else:
            kn = int(others[rng.randint(len(others))])
        dt = (fc - pc[2]) / fps
        for label, k in ((1, int(tk[ci])), (0, kn)):
            capp = app_of(fc, k, tid if label == 1 else owner(fc, k))
            if app_fn is not None and (capp < 0 or (app[:L] < 0).any()):
                continue  # a box without a crop: the tracker would score it with the pixel-free model
            ccx, ccy, _ = centre(fc, k)
            cvel = vel_transform(np.array([ccx - pc[0], ccy - pc[1]]) / (h_ref * dt)).astype(np.float32)
            cgrid = grid_of(fc, k, ccx, ccy)
            for key, v in (("vel", vel), ("grid", grid), ("app", app), ("cvel", cvel),
                           ("cgrid", cgrid), ("capp", capp), ("L", L), ("label", label)):
                out[key].append(v)
    return {k: np.array(v) for k, v in out.items()}


def concat(dicts):
    dicts = [d for d in dicts if len(d["L"])]
    return {k: np.concatenate([d[k] for d in dicts]) for k in dicts[0]}


def appearance_pairs(groups, n_hist, rng, emb=None, ordered=False):
    """Appearance-only samples from identity groups (list of arrays of embedding
    rows; ordered=True keeps the group order, e.g. TownCentre tracks).
    Negatives: another group's crop; with p=0.5 the closest (in embedding distance
    to the positive) of 16 random other groups."""
    out = {k: [] for k in ("vel", "grid", "app", "cvel", "cgrid", "capp", "L", "label")}
    groups = [g for g in groups if len(g) >= 2]
    zv, zg = np.zeros((HIST, 2), np.float32), np.zeros((HIST, GRID * GRID), np.float32)
    for _ in range(n_hist):
        gi = rng.randint(len(groups))
        g = groups[gi]
        L = HIST if rng.rand() < 0.5 else rng.randint(1, HIST)
        L = min(L, len(g) - 1)
        if ordered:
            st = rng.randint(0, len(g) - L)
            sel = list(range(st, st + L + 1))
            if rng.rand() < 0.5 and st + L + 1 < len(g):  # candidate a little later
                sel[-1] = rng.randint(st + L, min(len(g), st + L + 10))
        else:
            sel = list(rng.permutation(len(g))[:L + 1])
        app = -np.ones(HIST, np.int64)
        app[:L] = g[sel[:L]]
        pos = g[sel[L]]
        others = [k for k in rng.randint(0, len(groups), 16) if k != gi]
        cands = [groups[k][rng.randint(len(groups[k]))] for k in others]
        if emb is not None and rng.rand() < 0.5:
            d = ((emb[cands] - emb[pos]) ** 2).sum(1)
            neg = cands[int(np.argmin(d))]
        else:
            neg = cands[0]
        for label, c in ((1, pos), (0, neg)):
            for k, v in (("vel", zv), ("grid", zg), ("app", app), ("cvel", np.zeros(2, np.float32)),
                         ("cgrid", np.zeros(GRID * GRID, np.float32)), ("capp", c), ("L", L), ("label", label)):
                out[k].append(v)
    return {k: np.array(v) for k, v in out.items()}
