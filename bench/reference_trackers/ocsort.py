"""OC-SORT (Cao, Pang, Weng, Khirodkar, Kitani, CVPR 2023), after the official trackers/ocsort_tracker/ocsort.py
and its KalmanFilterNew (github.com/noahcao/OC_SORT).

Settings of its MOT17 evaluation (tools/run_ocsort.py, utils/args.py): det_thresh (--track_thresh) 0.6,
max_age 30 (OCSort's default: 30 frames whatever the sequence's rate), min_hits 3, iou_threshold 0.3,
delta_t 3, inertia (vdc_weight) 0.2, asso "iou", use_byte False; only detections scoring > det_thresh are
associated; output filter min_box_area 10 and w / h <= 1.6 as run_ocsort.py writes results.
- ORU: a track's filter freezes its state at the first missed frame; when re-observed it restores that
  state and re-runs predict/update along a virtual trajectory interpolated linearly (x, y, w, h) between
  the last and the new observation (KalmanFilterNew.freeze/unfreeze).
- OCM: the association cost is -(IoU + inertia * angle term * det score), where the angle term
  (pi/2 - |angle between the track's observed direction and the direction from its observation delta_t
  ago to the detection|) / pi rewards consistent motion direction.
- OCR: detections and tracks left unmatched are matched again on the IoU with the track's last
  observation.
The box written is the track's last observation (as ocsort.py returns it). Deviation: filterpy replaced by
common.KalmanFilter.
"""
import copy

import numpy as np

from common import box_kf, bbox_to_z, x_to_bbox, iou_batch, linear_assignment, match_iou

PARAMS = {"det_thresh": 0.6, "max_age": 30, "min_hits": 3, "iou_threshold": 0.3, "delta_t": 3, "inertia": 0.2,
          "low_thresh": 0.1, "use_byte": False, "min_box_area": 10, "aspect_ratio_thresh": 1.6}


class ORUFilter:
    """KalmanFilterNew's observation-centric re-update around common.KalmanFilter."""

    def __init__(self):
        self.kf = box_kf()
        self.history_obs = []
        self.observed = False
        self.saved = None

    @property
    def x(self):
        return self.kf.x

    def predict(self):
        self.kf.predict()

    def _freeze(self):
        self.saved = (self.kf.x.copy(), self.kf.P.copy(), list(self.history_obs))

    def _unfreeze(self):
        if self.saved is None:
            return
        new_history = list(self.history_obs)
        self.kf.x, self.kf.P, hist = self.saved
        self.saved = None
        self.history_obs = hist[:-1]
        idx = [i for i, d in enumerate(new_history) if d is not None]
        i1, i2 = idx[-2], idx[-1]
        x1, y1, s1, r1 = new_history[i1].ravel()
        x2, y2, s2, r2 = new_history[i2].ravel()
        w1, h1 = np.sqrt(s1 * r1), np.sqrt(s1 / r1)
        w2, h2 = np.sqrt(s2 * r2), np.sqrt(s2 / r2)
        gap = i2 - i1
        dx, dy, dw, dh = (x2 - x1) / gap, (y2 - y1) / gap, (w2 - w1) / gap, (h2 - h1) / gap
        for i in range(gap):
            w, h = w1 + (i + 1) * dw, h1 + (i + 1) * dh
            self.update(np.array([x1 + (i + 1) * dx, y1 + (i + 1) * dy, w * h, w / float(h)]).reshape((4, 1)))
            if i != gap - 1:
                self.predict()

    def update(self, z):
        self.history_obs.append(z)
        if z is None:
            if self.observed:
                self._freeze()
            self.observed = False
            return
        if not self.observed:
            self._unfreeze()
        self.observed = True
        self.kf.update(z)


def speed_direction(b1, b2):
    cx1, cy1 = (b1[0] + b1[2]) / 2.0, (b1[1] + b1[3]) / 2.0
    cx2, cy2 = (b2[0] + b2[2]) / 2.0, (b2[1] + b2[3]) / 2.0
    s = np.array([cy2 - cy1, cx2 - cx1])
    return s / (np.sqrt((cy2 - cy1) ** 2 + (cx2 - cx1) ** 2) + 1e-6)


def k_previous_obs(obs, cur_age, k):
    if len(obs) == 0:
        return [-1, -1, -1, -1, -1]
    for i in range(k):
        dt = k - i
        if cur_age - dt in obs:
            return obs[cur_age - dt]
    return obs[max(obs.keys())]


class _Track:
    count = 0

    def __init__(self, bbox, delta_t=3):
        self.kf = ORUFilter()
        self.kf.kf.x[:4] = bbox_to_z(bbox)
        self.time_since_update = 0
        _Track.count += 1
        self.id = _Track.count
        self.hits = self.hit_streak = self.age = 0
        self.last_observation = np.array([-1, -1, -1, -1, -1], dtype=float)
        self.observations = {}
        self.velocity = None
        self.delta_t = delta_t

    def update(self, bbox):
        if bbox is not None:
            if self.last_observation.sum() >= 0:
                prev = None
                for i in range(self.delta_t):
                    dt = self.delta_t - i
                    if self.age - dt in self.observations:
                        prev = self.observations[self.age - dt]
                        break
                if prev is None:
                    prev = self.last_observation
                self.velocity = speed_direction(prev, bbox)
            self.last_observation = np.asarray(bbox, dtype=float)
            self.observations[self.age] = np.asarray(bbox, dtype=float)
            self.time_since_update = 0
            self.hits += 1
            self.hit_streak += 1
            self.kf.update(bbox_to_z(bbox))
        else:
            self.kf.update(None)

    def predict(self):
        if self.kf.x[6, 0] + self.kf.x[2, 0] <= 0:
            self.kf.x[6, 0] *= 0.0
        self.kf.predict()
        self.age += 1
        if self.time_since_update > 0:
            self.hit_streak = 0
        self.time_since_update += 1
        return x_to_bbox(self.kf.x)

    def state(self):
        return x_to_bbox(self.kf.x)


def speed_direction_batch(dets, tracks):
    tracks = tracks[..., np.newaxis]
    cx1, cy1 = (dets[:, 0] + dets[:, 2]) / 2.0, (dets[:, 1] + dets[:, 3]) / 2.0
    cx2, cy2 = (tracks[:, 0] + tracks[:, 2]) / 2.0, (tracks[:, 1] + tracks[:, 3]) / 2.0
    dx, dy = cx1 - cx2, cy1 - cy2
    norm = np.sqrt(dx ** 2 + dy ** 2) + 1e-6
    return dy / norm, dx / norm


def associate(dets, trks, iou_threshold, velocities, previous_obs, vdc_weight):
    if len(trks) == 0:
        return np.empty((0, 2), dtype=int), np.arange(len(dets)), np.empty((0,), dtype=int)
    Y, X = speed_direction_batch(dets, previous_obs)
    iY = np.repeat(velocities[:, 0][:, None], Y.shape[1], axis=1)
    iX = np.repeat(velocities[:, 1][:, None], X.shape[1], axis=1)
    cos = np.clip(iX * X + iY * Y, -1, 1)
    diff = (np.pi / 2.0 - np.abs(np.arccos(cos))) / np.pi
    valid = np.ones(previous_obs.shape[0])
    valid[np.where(previous_obs[:, 4] < 0)] = 0
    iou = iou_batch(dets, trks)
    scores = np.repeat(dets[:, -1][:, None], trks.shape[0], axis=1)
    valid = np.repeat(valid[:, None], X.shape[1], axis=1)
    angle_cost = ((valid * diff) * vdc_weight).T * scores
    return match_iou(iou, iou_threshold, -(iou + angle_cost))


class OCSort:
    def __init__(self, det_thresh=0.6, max_age=30, min_hits=3, iou_threshold=0.3, delta_t=3, inertia=0.2,
                 low_thresh=0.1, **_):
        self.det_thresh, self.max_age, self.min_hits = det_thresh, max_age, min_hits
        self.iou_threshold, self.delta_t, self.inertia, self.low = iou_threshold, delta_t, inertia, low_thresh
        self.trackers = []
        self.frame_count = 0
        _Track.count = 0

    def update(self, dets):
        """dets: N x 5 [x1, y1, x2, y2, score]. Returns rows [x1, y1, x2, y2, id, score]."""
        self.frame_count += 1
        dets = dets.reshape(-1, 5)
        dets = dets[dets[:, 4] > self.det_thresh]  # use_byte False: the (0.1, det_thresh] boxes are not used
        trks = np.zeros((len(self.trackers), 5))
        to_del = []
        for t in range(len(trks)):
            pos = self.trackers[t].predict()
            trks[t] = [pos[0], pos[1], pos[2], pos[3], 0]
            if np.any(np.isnan(pos)):
                to_del.append(t)
        trks = np.ma.compress_rows(np.ma.masked_invalid(trks))
        for t in reversed(to_del):
            self.trackers.pop(t)
        vel = np.array([t.velocity if t.velocity is not None else np.array((0, 0)) for t in self.trackers]).reshape(-1, 2)
        last_boxes = np.array([t.last_observation for t in self.trackers]).reshape(-1, 5)
        k_obs = np.array([k_previous_obs(t.observations, t.age, self.delta_t) for t in self.trackers]).reshape(-1, 5)
        matched, um_d, um_t = associate(dets, trks, self.iou_threshold, vel, k_obs, self.inertia)
        for m in matched:
            self.trackers[m[1]].update(dets[m[0], :])
        if len(um_d) > 0 and len(um_t) > 0:  # OCR
            left_iou = iou_batch(dets[um_d], last_boxes[um_t])
            if left_iou.max() > self.iou_threshold:
                rem_d, rem_t = [], []
                for m in linear_assignment(-left_iou):
                    di, ti = um_d[m[0]], um_t[m[1]]
                    if left_iou[m[0], m[1]] < self.iou_threshold:
                        continue
                    self.trackers[ti].update(dets[di, :])
                    rem_d.append(di)
                    rem_t.append(ti)
                um_d = np.setdiff1d(um_d, np.array(rem_d))
                um_t = np.setdiff1d(um_t, np.array(rem_t))
        for m in um_t:
            self.trackers[m].update(None)
        for i in um_d:
            self.trackers.append(_Track(dets[i, :], delta_t=self.delta_t))
        ret = []
        i = len(self.trackers)
        for trk in reversed(self.trackers):
            d = trk.state() if trk.last_observation.sum() < 0 else trk.last_observation[:4]
            if trk.time_since_update < 1 and (trk.hit_streak >= self.min_hits or self.frame_count <= self.min_hits):
                w, h = d[2] - d[0], d[3] - d[1]
                if w * h > 10 and not w / h > 1.6:
                    ret.append([d[0], d[1], d[2], d[3], trk.id, trk.last_observation[4]])
            i -= 1
            if trk.time_since_update > self.max_age:
                self.trackers.pop(i)
        return np.array(ret).reshape(-1, 6)
