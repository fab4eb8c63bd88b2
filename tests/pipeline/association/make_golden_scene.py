#!/usr/bin/python3
"""Writes golden/scene_det.txt: the committed detection file that the golden
replays of the trackers run on (tests/pipeline/association/tracker_golden_test.cc).

A synthetic 640x480 scene, 150 frames, in MOTChallenge det.txt format: six
people (two crossing, one hidden for 13 frames, one standing, one entering
late and fast, one small and far), with jittered boxes, missed detections,
duplicates and low-scored false alarms. Seeded: the same file every run.

    /usr/bin/python3 tests/pipeline/association/make_golden_scene.py
"""
import os
import random

W, H, FRAMES = 640, 480, 150


def people():
    # (first, last, x(f), y(f), w, h, hidden frames, detection rate)
    return [
        (1, 150, lambda f: 40 + 3.5 * f, lambda f: 200, 50, 120, (), 0.92),       # A: left to right
        (1, 150, lambda f: 560 - 3.5 * f, lambda f: 215, 50, 120, (), 0.92),      # B: crosses A near frame 74
        (20, 120, lambda f: 300, lambda f: 20 + 2.8 * (f - 20), 46, 110, range(60, 73), 0.95),  # C: down, hidden 60..72
        (1, 150, lambda f: 520, lambda f: 330, 55, 130, (), 0.85),                # D: standing
        (90, 150, lambda f: 6 * (f - 90), lambda f: 300, 52, 125, (), 0.9),       # E: enters late, fast
        (1, 100, lambda f: 60 + 0.8 * f, lambda f: 60, 25, 60, (), 0.8),          # F: small, far
    ]


def main():
    rng = random.Random(20171022)
    rows = []
    for f in range(1, FRAMES + 1):
        for first, last, fx, fy, w, h, hidden, rate in people():
            if f < first or f > last or f in hidden or rng.random() > rate:
                continue
            s = 1 + rng.gauss(0, 0.02)
            bw, bh = w * s, h * s
            x, y = fx(f) + rng.gauss(0, 1.5), fy(f) + rng.gauss(0, 1.5)
            if x + bw <= 0 or x >= W:
                continue
            rows.append((f, x, y, bw, bh, 0.6 + 0.4 * rng.random()))
            if rng.random() < 0.03:  # a duplicate, shifted and lower
                rows.append((f, x + rng.gauss(0, 6), y + rng.gauss(0, 6), bw * 0.9, bh * 0.9, 0.3 + 0.3 * rng.random()))
        while rng.random() < 0.2:  # false alarms
            h = rng.uniform(50, 130)
            rows.append((f, rng.uniform(0, W - h / 2.4), rng.uniform(0, H - h), h / 2.4, h, 0.2 + 0.35 * rng.random()))
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "golden", "scene_det.txt")
    with open(out, "w") as fh:
        for f, x, y, w, h, c in rows:
            fh.write("%d,-1,%.2f,%.2f,%.2f,%.2f,%.3f,-1,-1,-1\n" % (f, x, y, w, h, c))
    print("wrote %s (%d rows)" % (out, len(rows)))


if __name__ == "__main__":
    main()
