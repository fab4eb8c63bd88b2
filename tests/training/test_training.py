"""Python checks of the training side (no data needed, < 10 s):
    cd /work/main && /usr/bin/python3 tests/training/test_training.py
"""
import os
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from training import common, reference, samples

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODELS = os.path.join(ROOT, "models")


def randomise(m, weight_std):
    """Gives the torch module `m` normal(0, weight_std) weights and batch-norm statistics away from their
    defaults, and puts it in eval mode: an export test then compares more than an identity."""
    import torch
    with torch.no_grad():
        for _, p in m.named_parameters():
            p.normal_(0, weight_std)
        for n, b in m.named_buffers():
            if "running_var" in n:
                b.uniform_(0.5, 1.5)
            elif "running_mean" in n:
                b.normal_(0, 0.1)
    m.eval()


class FormatTest(unittest.TestCase):
    def test_ctw_roundtrip(self):
        t = [("a", np.arange(6, dtype=np.float32).reshape(2, 3)), ("b.c", np.array([1.5], np.float32))]
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "x.ctw")
            common.write_tensors(p, t)
            r = common.read_tensors(p)
            raw = open(p, "rb").read()
        self.assertEqual(raw[:4], b"CTW1")
        self.assertEqual([n for n, _ in r], ["a", "b.c"])
        np.testing.assert_array_equal(r[0][1], t[0][1])
        self.assertEqual(len(raw), 12 + (4 + 1 + 4 + 8 + 24) + (4 + 3 + 4 + 4 + 4))


class FeatureTest(unittest.TestCase):
    def test_occupancy(self):
        W, H = 1500, 1500  # cells of 100 x 100
        g = samples.occupancy(700.0, 700.0, np.array([700.0, 760.0, 1049.0, 351.0, 1060.0]),
                              np.array([700.0, 640.0, 700.0, 351.0, 700.0]), W, H)
        self.assertEqual(g[3 * 7 + 3], 1.0)   # same cell (dx=0)
        self.assertEqual(g[2 * 7 + 4], 1.0)   # dx=+60 -> m=floor(4.1)=4, dy=-60 -> n=2
        self.assertEqual(g[3 * 7 + 6], 1.0)   # dx=+349 -> m=6
        self.assertEqual(g[0 * 7 + 0], 1.0)   # dx=dy=-349 -> m=n=0
        self.assertEqual(g.sum(), 4.0)        # dx=+360 -> m=7 is outside

    def test_velocity_transform(self):
        v = samples.vel_transform(np.array([-3.0, 0.0, 0.5]))
        np.testing.assert_allclose(v, [-np.log(4.0), 0.0, np.log(1.5)])


class CnnExportTest(unittest.TestCase):
    def test_input_pool_folds_into_the_first_conv(self):
        """cuenet-s2: avg_pool(2) + conv3x3/2 in torch == one conv6x6/4 in the ONNX graph."""
        import torch
        from training import cnn
        torch.manual_seed(3)
        m = cnn.CueNet(0, pool=2)
        randomise(m, 0.3)
        self.assertEqual(cnn.count_macs(m), 5545984)   # a quarter of cuenet-s' 22134784
        x = torch.rand(1, 3, 128, 64) * 255
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "c.onnx")
            ops = cnn.export_onnx(m, path, 1)
            y = cnn.onnx_reference_run(path, x.numpy().astype(np.float64))
        self.assertNotIn("AveragePool", ops)
        with torch.no_grad():
            f = m.features(x).numpy()
        np.testing.assert_allclose(y, f, atol=1e-4 * np.abs(f).max())
        # and the fold is not a no-op: without the input pooling the feature differs
        m.input_pool = 1
        with torch.no_grad():
            self.assertGreater(np.abs(m.features(x).numpy() - f).max(), 1e-2 * np.abs(f).max())


    def test_cuenet_m_export_matches_torch(self):
        """cuenet-m (the default CNN): the export keeps the ops the engines run, and the graph
        computes what torch computes."""
        import torch
        from training import cnn
        torch.manual_seed(4)
        m = cnn.CueNet(0, arch="cuenet-m")
        randomise(m, 0.2)
        self.assertEqual(cnn.count_macs(m), 32636928)
        x = torch.rand(1, 3, 128, 64) * 255
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "m.onnx")
            ops = cnn.export_onnx(m, path, 1)
            y = cnn.onnx_reference_run(path, x.numpy().astype(np.float64))
        self.assertEqual(ops, ["Add", "BatchNormalization", "Conv", "Flatten", "Gemm", "GlobalAveragePool", "Relu"])
        with torch.no_grad():
            f = m.features(x).numpy()
        self.assertEqual(y.shape, (1, 128))
        np.testing.assert_allclose(y, f, atol=1e-4 * np.abs(f).max())


class DistillTest(unittest.TestCase):
    def test_losses_vanish_only_at_the_teacher(self):
        import torch
        from training import cnn
        torch.manual_seed(5)
        t = cnn.l2norm(torch.randn(8, 16))
        proj = torch.nn.Linear(16, 16, bias=False)
        with torch.no_grad():
            proj.weight.copy_(torch.eye(16))
        feat, rel = cnn.distill_losses(3 * t, proj, t)  # the student feature is the teacher's, scaled
        self.assertLess(feat.item(), 1e-6)
        self.assertLess(rel.item(), 1e-6)
        feat, rel = cnn.distill_losses(torch.randn(8, 16), proj, t)
        self.assertGreater(feat.item(), 0.1)
        self.assertGreater(rel.item(), 0.01)


class DetectorSampleTest(unittest.TestCase):
    def test_classify_dets(self):
        gt_ids = np.array([1, 2])
        gt = np.array([[0, 0, 10, 20], [100, 0, 10, 20]], np.float64)
        dets = np.array([[0, 0, 10, 20],       # 0: person 1, exact
                         [1, 1, 10, 20],       # 1: person 1 again (IoU 0.77 but not the best): duplicate
                         [4, 0, 10, 20],       # 2: person 1 shifted, IoU 0.43: duplicate
                         [101, 0, 10, 20],     # 3: person 2
                         [300, 0, 10, 20]],    # 4: nobody: false alarm
                        np.float64)
        match, fa, dup = samples.classify_dets(gt_ids, gt, dets)
        self.assertEqual(match, {1: 0, 2: 3})
        self.assertEqual(fa, [4])
        self.assertEqual(dup, {1: [1, 2]})

    def test_make_pairs_with_detector_boxes(self):
        """Positives and detector negatives on a synthetic sequence; the velocity is per second."""
        class Seq:  # 60 frames at 25 fps, one target walking right, one standing, one false alarm
            name = "synthetic"
            info = {"width": 640, "height": 480, "fps": 25.0}
            frames = {f: (np.array([1, 2]), np.array([[10.0 + 2 * f, 50, 20, 60], [400, 50, 20, 60]]))
                      for f in range(1, 61)}
            tracks = {1: (np.arange(1, 61), np.array([[10.0 + 2 * f, 50, 20, 60] for f in range(1, 61)]), np.ones(60)),
                      2: (np.arange(1, 61), np.array([[400.0, 50, 20, 60]] * 60), np.ones(60))}
            ids = [1, 2]
            crop_index = None
            dets = {f: np.array([[10.0 + 2 * f, 50, 20, 60], [200, 300, 20, 60]]) for f in range(1, 61)}
            _det_cls = {}
            det_classes = samples.SeqData.det_classes
        d = samples.make_pairs(Seq(), 400, np.random.RandomState(0), lambda sd, t, f, s: t, jitter=False, drop=0)
        self.assertEqual(len(d["L"]), 800)
        fa = (d["label"] == 0) & (d["capp"] < 0)     # det.txt boxes carry negative ids
        self.assertGreater(fa.sum(), 20)
        # candidate velocity of a positive: 2 px per frame at h_ref 60 and 25 fps -> 0.83 h/s, log1p
        pos = (d["label"] == 1) & (d["capp"] == 1)   # the walking target (app_fn returns the id)
        self.assertGreater(pos.sum(), 100)
        np.testing.assert_allclose(d["cvel"][pos, 0], np.log1p(2 * 25 / 60.0), atol=1e-5)
        np.testing.assert_allclose(d["cvel"][pos, 1], 0, atol=1e-6)

    def test_runtime_pairs_are_the_detector_boxes(self):
        """History, candidates and grids come from det.txt boxes above the score floor; the
        detector's misses are the history's gaps."""
        det = {}
        for f in range(1, 101):
            rows, sc = [], []
            if f % 3:  # person 1 walks right, missed every third frame
                rows.append([10.0 + 2 * f, 50, 20, 60]); sc.append(1.0)
            rows.append([400, 50, 20, 60]); sc.append(1.0)      # person 2 stands
            rows.append([200, 300, 20, 60]); sc.append(-0.3)    # a false alarm below the floor
            if f == 50:
                rows.append([410, 52, 20, 60]); sc.append(0.5)  # a duplicate of person 2
            det[f] = (np.array(rows), np.array(sc))

        class Seq:  # 100 frames at 10 fps
            name = "synthetic"
            info = {"width": 640, "height": 480, "fps": 10.0}
            frames = {f: (np.array([1, 2]), np.array([[10.0 + 2 * f, 50, 20, 60], [400, 50, 20, 60]]))
                      for f in range(1, 101)}
            tracks = {1: (np.arange(1, 101), np.array([[10.0 + 2 * f, 50, 20, 60] for f in range(1, 101)]), np.ones(100)),
                      2: (np.arange(1, 101), np.array([[400.0, 50, 20, 60]] * 100), np.ones(100))}
            crop_index = None
            dets = {f: v[0] for f, v in det.items()}
            det_scores = {f: v[1] for f, v in det.items()}
            _det_tracks = {}
            det_tracks = samples.SeqData.det_tracks
        sd = Seq()
        tracks, kept = sd.det_tracks(0.0)
        self.assertEqual(sorted(tracks), [1, 2])
        self.assertNotIn(3, set(tracks[1][0] % 3))             # the misses are not in the track
        self.assertTrue(all((sd.dets[f][kept[f]][:, 1] != 300).all() for f in kept))  # the false alarm is dropped
        d = samples.make_runtime_pairs(sd, 300, np.random.RandomState(0))
        self.assertEqual(len(d["L"]), 600)
        self.assertTrue((d["app"] == -1).all() and (d["capp"] == -1).all())
        # person 1's positives: 2 px per frame over gaps of 1 or 2 frames at h 60 and 10 fps -> 1/3 h/s
        pos1 = (d["label"] == 1) & (np.abs(d["cvel"][:, 0] - np.log1p(2 * 10 / 60.0)) < 1e-5)
        self.assertGreater(pos1.sum(), 50)
        # every grid is made of the other kept boxes: person 2's only neighbour is far, except the duplicate
        self.assertEqual(d["grid"][:, :, 24].max(), 1.0)       # the duplicate sits in person 2's centre cell
        self.assertLess(d["grid"][:, :, 24].mean(), 0.05)


@unittest.skipUnless(os.path.exists(os.path.join(MODELS, "golden")), "no models/golden")
class GoldenTest(unittest.TestCase):
    def test_numpy_reference_matches_golden(self):
        for d in (MODELS, os.path.join(MODELS, "cuenet-s2")):  # the default set and the faster one
            if not os.path.isdir(os.path.join(d, "golden")):
                continue
            worst = reference.check_dir(d)
            self.assertTrue(worst, d)
            for f, e in worst.items():
                self.assertLess(e, 1e-4, os.path.join(d, f))

    def test_onnx(self):
        import onnx
        from training import cnn
        for b in (1, 16):
            p = os.path.join(MODELS, "appearance_cnn_b%d.onnx" % b)
            if not os.path.exists(p):
                continue
            m = onnx.load(p)
            onnx.checker.check_model(m)
            self.assertEqual(m.opset_import[0].version, 11)
            self.assertEqual([d.dim_value for d in m.graph.input[0].type.tensor_type.shape.dim], [b, 3, 128, 64])
        g = dict(common.read_tensors(os.path.join(MODELS, "golden", "appearance_cnn.ctw")))
        for i in range(g["input"].shape[0]):
            y = cnn.onnx_reference_run(os.path.join(MODELS, "appearance_cnn_b1.onnx"),
                                       g["input"][i:i + 1].astype(np.float64))
            np.testing.assert_allclose(y[0], g["feature"][i], atol=1e-4)
        e = g["feature"] / np.sqrt((g["feature"] ** 2).sum(1, keepdims=True) + 1e-12)
        np.testing.assert_allclose(e, g["embedding"], atol=1e-6)


if __name__ == "__main__":
    unittest.main()
