#!/usr/bin/python3
"""Run one reference tracker on a MOTChallenge det.txt and write a MOTChallenge result file.

    bench/reference_trackers/run.py {sort,bytetrack,ocsort} --det DET --out RES [--frames N]
                                    [--frame-rate FPS] [--min-score S] [--scores cdf|one]

--min-score drops detections with a raw score below S before anything else (cuetrack's
detector.min_score); the remaining scores are mapped to their per-sequence CDF (common.py) for
every tracker. Frames 1..N are run (N: --frames, else the last frame of the det file), frames without
detections included. --scores one (a sensitivity check, not the comparison's rule) gives every
detection the score 1, which turns every score threshold off. The parameters are each tracker's published defaults (its module's PARAMS).
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import common  # noqa: E402
import sort  # noqa: E402
import bytetrack  # noqa: E402
import ocsort  # noqa: E402

TRACKERS = {"sort": (sort.Sort, sort.PARAMS), "bytetrack": (bytetrack.ByteTrack, bytetrack.PARAMS),
            "ocsort": (ocsort.OCSort, ocsort.PARAMS)}


def track(name, det_path, frames=0, frame_rate=30, min_score=-np.inf, scores="cdf"):
    rows = common.read_dets(det_path, min_score)
    per = common.by_frame(rows, common.cdf_scores(rows) if scores == "cdf" else np.ones(len(rows)))
    n = frames or max(per.keys(), default=0)
    cls, _ = TRACKERS[name]
    t = cls(frame_rate=frame_rate)
    out = []
    for f in range(1, n + 1):
        for r in t.update(per.get(f, np.empty((0, 5)))):
            out.append((f, int(r[4]), r[0], r[1], r[2], r[3], r[5]))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tracker", choices=sorted(TRACKERS))
    ap.add_argument("--det", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--frames", type=int, default=0)
    ap.add_argument("--frame-rate", type=float, default=30)
    ap.add_argument("--min-score", type=float, default=-np.inf)
    ap.add_argument("--scores", choices=["cdf", "one"], default="cdf")
    a = ap.parse_args()
    common.write_results(a.out, track(a.tracker, a.det, a.frames, a.frame_rate, a.min_score, a.scores))


if __name__ == "__main__":
    main()
