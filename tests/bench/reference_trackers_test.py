#!/usr/bin/python3
"""Behaviour of bench/reference_trackers (SORT, ByteTrack, OC-SORT) on synthetic det files.

Two walkers cross the image in opposite directions (never overlapping), among four low-scored
clutter boxes a frame at random places below them (so that the walkers are in the top third of the
sequence's scores, above ByteTrack's and OC-SORT's thresholds on the score CDF); every tracker must
give exactly two ids to the walkers, each following one walker with no switch. A walker that disappears for 5 frames
keeps its id in ByteTrack (track_buffer 30) and OC-SORT (max_age 30, ORU), and gets a new one in
SORT (max_age 1). The score rule: raw scores where they are probabilities, 1 otherwise, the CDF only
when asked; with raw probabilities ByteTrack and OC-SORT start no track from a walker scoring below their
thresholds, and keep lost tracks 30 frames whatever the frame rate. Exit code 0 when every check passes.
Needs numpy and scipy only; about a second.
"""
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench", "reference_trackers"))
import common  # noqa: E402
import run  # noqa: E402

FAILS = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        FAILS.append(what)


def write_det(path, frames, gap=(), probabilities=False):
    """probabilities: walker 1 scores about 0.9, walker 2 about 0.3 (below every published threshold),
    clutter 0.05; else walker 1 about 2, walker 2 about 1, clutter 0.5 (not probabilities)."""
    rng = np.random.RandomState(7)
    s1, s2, sc = (0.9, 0.3, 0.05) if probabilities else (2.0, 1.0, 0.5)
    with open(path, "w") as f:
        for t in range(1, frames + 1):
            for _ in range(4):
                f.write("%d,-1,%.1f,%.1f,40,100,%.3f,-1,-1,-1\n" % (t, rng.uniform(0, 1000), rng.uniform(600, 900), sc))
            # Walker 1 goes right along y=100, walker 2 goes left along y=300; scores vary.
            f.write("%d,-1,%.1f,100,40,100,%.3f,-1,-1,-1\n" % (t, 50 + 8 * t, s1 + 0.01 * (t % 7)))
            if t not in gap:
                f.write("%d,-1,%.1f,300,40,100,%.3f,-1,-1,-1\n" % (t, 900 - 8 * t, s2 + 0.01 * (t % 5)))


def walker_of(row):
    return 1 if row[3] < 200 else 2 if row[3] < 450 else 0  # by y1 of the written box; 0: clutter


def ids_per_walker(results):
    ids = {0: set(), 1: set(), 2: set()}
    for r in results:
        ids[walker_of(r)].add(r[1])
    del ids[0]
    return ids


def main():
    d = tempfile.mkdtemp(prefix="reftrk-test-")
    plain, gapped = os.path.join(d, "plain.txt"), os.path.join(d, "gap.txt")
    write_det(plain, 40)
    write_det(gapped, 40, gap=range(20, 25))

    rows = common.read_dets(plain)
    u = common.cdf_scores(rows)
    check(abs(u.max() - 1.0) < 1e-12 and u.min() > 0 and np.all(u[[r[5] >= 1 for r in rows]] > 0.6),
          "score CDF: in (0, 1], both walkers above 0.6")
    check(len(common.read_dets(plain, min_score=1.5)) == 40, "min_score drops boxes scoring below it")
    prob = os.path.join(d, "prob.txt")
    write_det(prob, 40, probabilities=True)
    prows = common.read_dets(prob)
    sc, rule = common.scores_by_rule(prows, "auto")
    check(rule == "raw" and np.array_equal(sc, [r[5] for r in prows]), "auto: probabilities are given raw")
    sc, rule = common.scores_by_rule(rows, "auto")
    check(rule == "one" and np.all(sc == 1.0), "auto: other scales score 1 (thresholds off)")
    check(np.array_equal(common.scores_by_rule(rows, "cdf")[0], u), "cdf only when asked")
    check(run.bytetrack.ByteTrack().max_time_lost == 30, "ByteTrack keeps lost tracks 30 frames (official evaluator)")
    for name in ["bytetrack", "ocsort"]:
        ids = ids_per_walker(run.track(name, prob, frames=40))
        check(len(ids[1]) == 1 and len(ids[2]) == 0,
              "%s, raw probabilities: the walker scoring 0.3 starts no track: %s" % (name, ids))

    for name in ["sort", "bytetrack", "ocsort"]:
        res = [r for r in run.track(name, plain, frames=40) if walker_of(r)]
        ids = ids_per_walker(res)
        check(len(ids[1]) == 1 and len(ids[2]) == 1 and ids[1] != ids[2],
              "%s: two walkers -> two ids, no switch (%s)" % (name, ids))
        # The trackers confirm after min_hits / one extra frame: nearly every frame of each walker is output.
        check(len(res) >= 2 * 40 - 2 * 3, "%s: %d of 80 boxes output" % (name, len(res)))
        # Output boxes stay on the detections (IoU >= 0.5 with the walker's box of the frame).
        det = {(r[0], 1 if r[2] < 200 else 2): r for r in rows if r[2] < 450}
        ious = [common.iou_batch(np.array([r[2:6]]), np.array([det[(r[0], walker_of(r))][1:5]]))[0, 0] for r in res]
        check(min(ious) >= 0.5, "%s: output boxes on the detections (least IoU %.2f)" % (name, min(ious)))

        res = run.track(name, gapped, frames=40)
        ids = ids_per_walker(res)
        if name == "sort":
            check(len(ids[2]) == 2 and len(ids[1]) == 1, "sort: a 5-frame gap ends the track (max_age 1): %s" % ids)
        else:
            check(len(ids[2]) == 1 and len(ids[1]) == 1 and ids[1] != ids[2],
                  "%s: a 5-frame gap keeps the id: %s" % (name, ids))
    print("%d failure(s)" % len(FAILS))
    return 1 if FAILS else 0


if __name__ == "__main__":
    sys.exit(main())
