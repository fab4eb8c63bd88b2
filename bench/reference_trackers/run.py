#!/usr/bin/python3
"""Run one reference tracker on a MOTChallenge det.txt and write a MOTChallenge result file.

    bench/reference_trackers/run.py {sort,bytetrack,ocsort} --det DET --out RES [--frames N]
                                    [--min-score S] [--scores auto|raw|one|cdf]

--min-score drops detections with a raw score below S before anything else (cuetrack's
detector.min_score). --scores (common.py): auto (the default, the comparison's rule) gives the
trackers the raw scores when they are probabilities and 1 for every box otherwise; raw, one and cdf
force one rule (cdf: the per-sequence score CDF, a sensitivity check). Frames 1..N are run (N:
--frames, else the last frame of the det file), frames without detections included. The parameters
are those of each tracker's official MOT evaluation (its module's PARAMS), whatever the sequence's
frame rate: ByteTrack and OC-SORT keep lost tracks 30 frames, as their evaluators build them.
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


def track(name, det_path, frames=0, min_score=-np.inf, scores="auto"):
    rows = common.read_dets(det_path, min_score)
    per = common.by_frame(rows, common.scores_by_rule(rows, scores)[0])
    n = frames or max(per.keys(), default=0)
    cls, _ = TRACKERS[name]
    t = cls()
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
    ap.add_argument("--min-score", type=float, default=-np.inf)
    ap.add_argument("--scores", choices=common.SCORE_RULES, default="auto")
    a = ap.parse_args()
    common.write_results(a.out, track(a.tracker, a.det, a.frames, a.min_score, a.scores))


if __name__ == "__main__":
    main()
