"""ByteTrack (Zhang et al., ECCV 2022), after the official yolox/tracker/byte_tracker.py (github.com/ifzhang/ByteTrack).

Settings of its MOT17 evaluation (tools/track.py with yolox/evaluators/mot_evaluator.py): track_thresh
0.6, track_buffer 30, match_thresh 0.9, min_box_area 100, mot20 False (so IoU is fused with the detection
score in the first and the unconfirmed association); the evaluator builds BYTETracker(args) with its
default frame_rate 30, so max_time_lost = int(30 / 30 * track_buffer) = 30 frames whatever the
sequence's rate. Inside the tracker: low-score threshold 0.1, second-association IoU-distance limit 0.5,
unconfirmed limit 0.7, new-track threshold det_thresh = track_thresh + 0.1, duplicate removal at IoU
distance < 0.15. Output as the evaluator writes it: activated tracks with w * h > min_box_area and not
w / h > 1.6. The evaluator's per-sequence overrides (track_buffer 14 / 25 on MOT17-05/06 and -13/14,
track_thresh on MOT17-01/06/12/14 and MOT20-06/08) name none of the sequences compared here.
Kalman filter: the DeepSORT filter on [cx, cy, a, h] (std_weight_position 1/20, velocity 1/160).
Deviation: lap.lapjv is replaced by an equivalent extended-matrix scipy assignment (common.lapjv_limited).
"""
import numpy as np

from common import iou_batch, lapjv_limited

PARAMS = {"track_thresh": 0.6, "track_buffer": 30, "frame_rate": 30, "match_thresh": 0.9, "low_thresh": 0.1,
          "new_track_thresh": "track_thresh + 0.1", "min_box_area": 100, "aspect_ratio_thresh": 1.6}


class KF:
    """DeepSORT's KalmanFilter (yolox/tracker/kalman_filter.py)."""

    def __init__(self):
        self.F = np.eye(8)
        for i in range(4):
            self.F[i, 4 + i] = 1.0
        self.H = np.eye(4, 8)
        self.wp, self.wv = 1.0 / 20, 1.0 / 160

    def initiate(self, z):
        mean = np.r_[z, np.zeros(4)]
        h = z[3]
        std = [2 * self.wp * h, 2 * self.wp * h, 1e-2, 2 * self.wp * h,
               10 * self.wv * h, 10 * self.wv * h, 1e-5, 10 * self.wv * h]
        return mean, np.diag(np.square(std))

    def predict(self, mean, cov):
        h = mean[3]
        std = [self.wp * h, self.wp * h, 1e-2, self.wp * h, self.wv * h, self.wv * h, 1e-5, self.wv * h]
        mean = self.F @ mean
        cov = self.F @ cov @ self.F.T + np.diag(np.square(std))
        return mean, cov

    def update(self, mean, cov, z):
        h = mean[3]
        R = np.diag(np.square([self.wp * h, self.wp * h, 1e-1, self.wp * h]))
        pm = self.H @ mean
        pc = self.H @ cov @ self.H.T + R
        K = np.linalg.solve(pc, (cov @ self.H.T).T).T
        mean = mean + K @ (z - pm)
        cov = cov - K @ pc @ K.T
        return mean, cov


TRACKED, LOST, REMOVED = 1, 2, 3


def tlwh_to_xyah(t):
    return np.array([t[0] + t[2] / 2, t[1] + t[3] / 2, t[2] / t[3], t[3]])


class STrack:
    count = 0

    def __init__(self, tlwh, score):
        self.tlwh_ = np.asarray(tlwh, dtype=float)
        self.score = score
        self.mean = self.cov = None
        self.is_activated = False
        self.state = None
        self.track_id = 0
        self.frame_id = self.start_frame = 0
        self.tracklet_len = 0

    @property
    def tlwh(self):
        if self.mean is None:
            return self.tlwh_.copy()
        r = self.mean[:4].copy()
        r[2] *= r[3]
        r[:2] -= r[2:] / 2
        return r

    @property
    def tlbr(self):
        r = self.tlwh
        r[2:] += r[:2]
        return r

    @property
    def end_frame(self):
        return self.frame_id

    def predict(self, kf):
        m = self.mean.copy()
        if self.state != TRACKED:
            m[7] = 0
        self.mean, self.cov = kf.predict(m, self.cov)

    def activate(self, kf, frame_id):
        STrack.count += 1
        self.track_id = STrack.count
        self.kf = kf
        self.mean, self.cov = kf.initiate(tlwh_to_xyah(self.tlwh_))
        self.tracklet_len = 0
        self.state = TRACKED
        self.is_activated = frame_id == 1
        self.frame_id = self.start_frame = frame_id

    def re_activate(self, new, frame_id):
        self.mean, self.cov = self.kf.update(self.mean, self.cov, tlwh_to_xyah(new.tlwh))
        self.tracklet_len = 0
        self.state = TRACKED
        self.is_activated = True
        self.frame_id = frame_id
        self.score = new.score

    def update(self, new, frame_id):
        self.frame_id = frame_id
        self.tracklet_len += 1
        self.mean, self.cov = self.kf.update(self.mean, self.cov, tlwh_to_xyah(new.tlwh))
        self.state = TRACKED
        self.is_activated = True
        self.score = new.score


def iou_distance(a, b):
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    return 1 - iou_batch(np.array([t.tlbr for t in a]), np.array([t.tlbr for t in b]))


def fuse_score(cost, dets):
    if cost.size == 0:
        return cost
    sim = (1 - cost) * np.array([d.score for d in dets])[None, :]
    return 1 - sim


def joint(a, b):
    seen = {t.track_id for t in a}
    return list(a) + [t for t in b if t.track_id not in seen]


def sub(a, b):
    ids = {t.track_id for t in b}
    return [t for t in a if t.track_id not in ids]


def remove_duplicates(a, b):
    d = iou_distance(a, b)
    dupa, dupb = set(), set()
    for p, q in zip(*np.where(d < 0.15)):
        if a[p].frame_id - a[p].start_frame > b[q].frame_id - b[q].start_frame:
            dupb.add(q)
        else:
            dupa.add(p)
    return [t for i, t in enumerate(a) if i not in dupa], [t for i, t in enumerate(b) if i not in dupb]


class ByteTrack:
    def __init__(self, frame_rate=30, track_thresh=0.6, track_buffer=30, match_thresh=0.9, low_thresh=0.1,
                 min_box_area=100, **_):
        self.tracked, self.lost, self.removed = [], [], []
        self.frame_id = 0
        self.track_thresh, self.match_thresh, self.low = track_thresh, match_thresh, low_thresh
        self.det_thresh = track_thresh + 0.1
        self.max_time_lost = int(frame_rate / 30.0 * track_buffer)
        self.min_box_area = min_box_area
        self.kf = KF()
        STrack.count = 0

    def update(self, dets):
        """dets: N x 5 [x1, y1, x2, y2, score]. Returns rows [x1, y1, x2, y2, id, score]."""
        self.frame_id += 1
        fid = self.frame_id
        activated, refind, lost, removed = [], [], [], []
        scores = dets[:, 4] if len(dets) else np.zeros(0)
        boxes = dets[:, :4] if len(dets) else np.zeros((0, 4))
        first = scores > self.track_thresh
        second = (scores > self.low) & (scores < self.track_thresh)
        mk = lambda sel: [STrack([b[0], b[1], b[2] - b[0], b[3] - b[1]], s) for b, s in zip(boxes[sel], scores[sel])]
        detections, detections_second = mk(first), mk(second)
        unconfirmed = [t for t in self.tracked if not t.is_activated]
        tracked = [t for t in self.tracked if t.is_activated]
        pool = joint(tracked, self.lost)
        for t in pool:
            t.predict(self.kf)
        dists = fuse_score(iou_distance(pool, detections), detections)
        matches, u_track, u_det = lapjv_limited(dists, self.match_thresh)
        for it, idet in matches:
            t, d = pool[it], detections[idet]
            if t.state == TRACKED:
                t.update(d, fid)
                activated.append(t)
            else:
                t.re_activate(d, fid)
                refind.append(t)
        r_tracked = [pool[i] for i in u_track if pool[i].state == TRACKED]
        dists = iou_distance(r_tracked, detections_second)
        matches, u_track2, _ = lapjv_limited(dists, 0.5)
        for it, idet in matches:
            t, d = r_tracked[it], detections_second[idet]
            if t.state == TRACKED:
                t.update(d, fid)
                activated.append(t)
            else:
                t.re_activate(d, fid)
                refind.append(t)
        for it in u_track2:
            t = r_tracked[it]
            if t.state != LOST:
                t.state = LOST
                lost.append(t)
        detections = [detections[i] for i in u_det]
        dists = fuse_score(iou_distance(unconfirmed, detections), detections)
        matches, u_unconf, u_det = lapjv_limited(dists, 0.7)
        for it, idet in matches:
            unconfirmed[it].update(detections[idet], fid)
            activated.append(unconfirmed[it])
        for it in u_unconf:
            unconfirmed[it].state = REMOVED
            removed.append(unconfirmed[it])
        for i in u_det:
            t = detections[i]
            if t.score < self.det_thresh:
                continue
            t.activate(self.kf, fid)
            activated.append(t)
        for t in self.lost:
            if fid - t.end_frame > self.max_time_lost:
                t.state = REMOVED
                removed.append(t)
        self.tracked = [t for t in self.tracked if t.state == TRACKED]
        self.tracked = joint(self.tracked, activated)
        self.tracked = joint(self.tracked, refind)
        self.lost = sub(self.lost, self.tracked)
        self.lost.extend(lost)
        self.lost = sub(self.lost, self.removed)
        self.removed.extend(removed)
        self.tracked, self.lost = remove_duplicates(self.tracked, self.lost)
        ret = []
        for t in self.tracked:
            if not t.is_activated:
                continue
            b = t.tlwh
            if b[2] * b[3] > self.min_box_area and not b[2] / b[3] > 1.6:
                ret.append([b[0], b[1], b[0] + b[2], b[1] + b[3], t.track_id, t.score])
        return np.array(ret).reshape(-1, 6)
