#!/usr/bin/python3
"""training/active_policy.py on synthetic MOTChallenge folders (no data needed, a few seconds):
labels, the online quantile, the model, the threshold's cross-validation, the refusal of validation
sequences, the written policy file, and that the committed C++ parity fixture is what the trainer
writes today.

    /usr/bin/python3 tests/training/active_policy_test.py
"""
import bisect
import json
import os
import sys
import tempfile
import unittest

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "training"))
import active_policy as ap  # noqa: E402

FIXTURE = os.path.join(ROOT, "tests", "pipeline", "association", "golden", "active_policy_parity.json")


def make_seq(root, name, frames=60, seed=0, mot17=False):
    """Three walkers (gt) detected with high scores, plus per frame two false alarms with low scores and a
    duplicate of walker 0 (IoU ~0.7) with a middling score; MOT17 style adds an ignored (consider 0) person
    whose detection must be left out."""
    rng = np.random.RandomState(seed)
    d = os.path.join(root, name)
    os.makedirs(os.path.join(d, "det"))
    os.makedirs(os.path.join(d, "gt"))
    with open(os.path.join(d, "seqinfo.ini"), "w") as f:
        f.write("[Sequence]\nname=%s\nimWidth=1000\nimHeight=600\nseqLength=%d\nframeRate=25\n" % (name, frames))
    gt, det = [], []
    for t in range(1, frames + 1):
        for k in range(3):
            x, y = 50 + 250 * k + 3 * t, 100 + 40 * k
            gt.append("%d,%d,%d,%d,40,100,1,1,1" % (t, k + 1, x, y) if mot17 else
                      "%d,%d,%d,%d,40,100,1,-1,-1,-1" % (t, k + 1, x, y))
            det.append("%d,-1,%.1f,%.1f,40,100,%.3f" % (t, x + rng.uniform(-2, 2), y, rng.uniform(10, 20)))
        for _ in range(2):
            det.append("%d,-1,%.1f,%.1f,40,100,%.3f" % (t, rng.uniform(0, 900), rng.uniform(350, 480),
                                                        rng.uniform(0, 8)))
        det.append("%d,-1,%d,%d,40,100,%.3f" % (t, 50 + 3 * t + 8, 110, rng.uniform(5, 12)))
        if mot17:
            gt.append("%d,9,900,20,40,100,0,1,1" % t)
            det.append("%d,-1,901,21,40,100,19" % t)
    for sub, rows in [("gt/gt.txt", gt), ("det/det.txt", det)]:
        with open(os.path.join(d, sub), "w") as f:
            f.write("\n".join(rows) + "\n")
    return d


def load(path):
    with open(path) as f:
        return json.load(f)


class QuantileTest(unittest.TestCase):
    def test_window_matches_brute_force(self):
        rng = np.random.RandomState(1)
        w = ap.QuantileWindow(window=10)
        seen = []
        for _ in range(8):
            frame = list(rng.randint(0, 6, size=rng.randint(0, 5)).astype(float))
            w.add_frame(frame)
            seen += sorted(frame)
            last = seen[-10:]
            for s in [0.0, 2.0, 5.0, 7.0]:
                if last:
                    lo = sum(1 for v in last if v < s)
                    eq = sum(1 for v in last if v == s)
                    self.assertAlmostEqual(w.quantile(s), (lo + 0.5 * eq) / len(last))


class TrainTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.seqs = [make_seq(cls.tmp.name, "SYN-%d" % i, seed=i, mot17=(i == 2)) for i in range(3)]

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_labels(self):
        X, y, fr, st = ap.sequence_samples(self.seqs[0])
        self.assertEqual(st["detections"], 60 * 6)
        self.assertEqual(int(y.sum()), 60 * 3)  # the walkers; false alarms and the duplicate are negatives
        X, y, fr, st = ap.sequence_samples(self.seqs[2])
        self.assertEqual(st["ignored"], 60)  # the consider-0 person's detection is left out
        self.assertEqual(len(y), 60 * 6)
        dup = X[:, ap.FEATURES.index("overlap_higher")] > 0.5
        self.assertTrue(dup.any() and (y[dup] == 0).all())

    def test_policy_file(self):
        out = os.path.join(self.tmp.name, "out", "syn.json")
        self.assertEqual(ap.main(["--family", "syn", "--out", out] + sum([["--seq", s] for s in self.seqs], [])), 0)
        pol = load(out)
        self.assertEqual(pol["format"], ap.FORMAT)
        self.assertEqual(pol["features"], ap.DEFAULT_FEATURES)
        for k in ["mean", "scale", "weights"]:
            self.assertEqual(len(pol[k]), len(pol["features"]))
        self.assertIn(pol["threshold"], ap.THRESHOLDS)
        self.assertIn("leave one sequence out", pol["cross_validation"]["folds"])
        self.assertEqual([d["sequence"] for d in pol["trained_on"]], ["SYN-0", "SYN-1", "SYN-2"])
        self.assertGreater(pol["weights"][0], 0)  # true boxes score higher: the quantile raises p
        self.assertGreater(pol["cross_validation"]["auc"], 0.9)
        # The threshold is where the out-of-fold net gain peaks, and it beats accepting every box.
        cv = pol["cross_validation"]
        self.assertEqual(cv["net_gain"][ap.THRESHOLDS.index(pol["threshold"])], max(cv["net_gain"]))
        self.assertGreater(max(cv["net_gain"]), cv["accept_all_net_gain"])

    def test_single_sequence_uses_frame_blocks(self):
        X, y, g, fr, _ = ap.load_samples(self.seqs[:1])
        folds, how = ap.folds_of(g, fr)
        self.assertEqual(len(folds), 5)
        self.assertTrue(np.all(sum(f.astype(int) for f in folds) == 1))
        self.assertIn("frame blocks", how)

    def test_validation_sequences_refused(self):
        v = make_seq(self.tmp.name, "MOT17-02-DPM", frames=5)
        with self.assertRaises(SystemExit) as e:
            ap.main(["--family", "x", "--seq", v, "--out", os.path.join(self.tmp.name, "x.json")])
        self.assertIn("validation", str(e.exception))

    def test_parity_fixture_is_current(self):
        out = os.path.join(self.tmp.name, "fixture.json")
        ap.parity_fixture(out)
        new, old = load(out), load(FIXTURE)
        new.pop("written_by")
        old.pop("written_by")
        self.assertEqual(new, old, "regenerate: training/active_policy.py --parity-fixture " + FIXTURE)


if __name__ == "__main__":
    unittest.main()
