"""SORT (Bewley, Ge, Ott, Ramos, Upcroft, ICIP 2016), after the authors' sort.py (github.com/abewley/sort).

Published defaults: max_age 1, min_hits 3, iou_threshold 0.3. Constant-velocity Kalman filter on
[u, v, s, r] (centre, area, aspect ratio), IoU cost, Hungarian assignment, no score threshold (every
detection given is used). Output box: the filter's state after the update; a track is reported when
matched this frame and it has hit_streak >= min_hits, or during the first min_hits frames (as sort.py).
Deviation: none intended (filterpy is replaced by an equivalent numpy filter, common.KalmanFilter).
"""
import numpy as np

from common import box_kf, bbox_to_z, x_to_bbox, iou_batch, match_iou

PARAMS = {"max_age": 1, "min_hits": 3, "iou_threshold": 0.3}


class _Track:
    count = 0

    def __init__(self, bbox):
        self.kf = box_kf()
        self.kf.x[:4] = bbox_to_z(bbox)
        self.time_since_update = 0
        _Track.count += 1
        self.id = _Track.count
        self.hits = 0
        self.hit_streak = 0
        self.age = 0
        self.score = bbox[4]

    def update(self, bbox):
        self.time_since_update = 0
        self.hits += 1
        self.hit_streak += 1
        self.score = bbox[4]
        self.kf.update(bbox_to_z(bbox))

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


def associate(dets, trks, iou_threshold):
    if len(trks) == 0:
        return np.empty((0, 2), dtype=int), np.arange(len(dets)), np.empty((0,), dtype=int)
    iou = iou_batch(dets, trks)
    return match_iou(iou, iou_threshold, -iou)


class Sort:
    def __init__(self, max_age=1, min_hits=3, iou_threshold=0.3, **_):
        self.max_age, self.min_hits, self.iou_threshold = max_age, min_hits, iou_threshold
        self.trackers = []
        self.frame_count = 0
        _Track.count = 0

    def update(self, dets):
        """dets: N x 5 [x1, y1, x2, y2, score]. Returns rows [x1, y1, x2, y2, id, score]."""
        self.frame_count += 1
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
        matched, um_d, um_t = associate(dets, trks, self.iou_threshold)
        for m in matched:
            self.trackers[m[1]].update(dets[m[0]])
        for i in um_d:
            self.trackers.append(_Track(dets[i]))
        ret = []
        i = len(self.trackers)
        for trk in reversed(self.trackers):
            d = trk.state()
            if trk.time_since_update < 1 and (trk.hit_streak >= self.min_hits or self.frame_count <= self.min_hits):
                ret.append([d[0], d[1], d[2], d[3], trk.id, trk.score])
            i -= 1
            if trk.time_since_update > self.max_age:
                self.trackers.pop(i)
        return np.array(ret).reshape(-1, 6)
