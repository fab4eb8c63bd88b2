"""Teacher embeddings for distilling the appearance CNN (docs/training.md, "Appearance CNN").

The teacher is OSNet x0.25 trained on MSMT17 (`osnet_x0_25_msmt17.onnx` in the shared models folder,
never in the repository). It runs once, through OpenCV's cv::dnn (python3-opencv), over every
training crop (not its mirror image: the teacher is close to mirror-invariant, and one pass halves
the 11 ms per crop); the L2-normalised 512-d embeddings are cached under
CUETRACK_TEACHER_CACHE (default /tmp/cuetrack-teacher), outside the repository. The product never
needs the teacher at run time.

    /usr/bin/python3 -m training.teacher          # fills the cache (about 11 ms per crop, 1 thread: 4-8 min)

Teacher input: the crop resized to 128 x 256 (w x h), RGB, (x/255 - ImageNet mean) / ImageNet std,
batch 1 (the export has a dynamic Reshape that cv::dnn 4.6 only runs at batch 1).
"""
import os
import time

import numpy as np

from . import common

TEACHER = os.environ.get("CUETRACK_TEACHER") or os.path.join(os.path.dirname(common.DATA), "models",
                                                               "osnet_x0_25_msmt17.onnx")
CACHE = os.environ.get("CUETRACK_TEACHER_CACHE", "/tmp/cuetrack-teacher")
MEAN = np.array([0.485, 0.456, 0.406], np.float32)
STD = np.array([0.229, 0.224, 0.225], np.float32)
DIM = 512


def unavailable():
    """None when the teacher can run, else why not."""
    try:
        import cv2  # noqa: F401
    except ImportError:
        return "python3-opencv is not installed"
    if not os.path.exists(TEACHER):
        return "%s not found (CUETRACK_TEACHER)" % TEACHER
    return None


class Teacher:
    def __init__(self, path=TEACHER):
        import cv2
        if not os.path.exists(path):
            raise SystemExit("%s: teacher model not found (set CUETRACK_TEACHER)" % path)
        cv2.setNumThreads(1)
        self.cv2 = cv2
        self.net = cv2.dnn.readNetFromONNX(path)

    def embed_rgb(self, img):
        """img: (H, W, 3) uint8 RGB, any size -> (1, 512), L2-normalised."""
        cv2 = self.cv2
        interp = cv2.INTER_AREA if img.shape[0] > 256 else cv2.INTER_LINEAR
        x = cv2.resize(img, (128, 256), interpolation=interp).astype(np.float32) / 255.0
        x = ((x - MEAN) / STD).transpose(2, 0, 1)[None]
        out = []
        for v in (x,):
            self.net.setInput(np.ascontiguousarray(v))
            out.append(self.net.forward()[0].copy())
        out = np.stack(out)
        return out / np.linalg.norm(out, axis=1, keepdims=True)


def reid_embeddings(reid, log=print):
    """Teacher embeddings (N, 1, 512) of data.reid_crops() rows, from the original image files."""
    from PIL import Image
    path = os.path.join(CACHE, "reid2_%d.npy" % len(reid["path"]))
    if os.path.exists(path):
        return np.load(path)
    os.makedirs(CACHE, exist_ok=True)
    t, out, t0 = Teacher(), np.zeros((len(reid["path"]), 1, DIM), np.float32), time.time()
    for i, p in enumerate(reid["path"]):
        out[i] = t.embed_rgb(np.asarray(Image.open(os.path.join(common.REID, str(p))).convert("RGB")))
        if i % 2000 == 0:
            log("teacher %d/%d %.0fs" % (i, len(out), time.time() - t0))
    np.save(path, out)
    return out


def crop_embeddings(name, crops, log=print):
    """Teacher embeddings (N, 1, 512) of 128x64 crops already cut (e.g. MOT gt crops)."""
    path = os.path.join(CACHE, "%s_%d.npy" % (name, len(crops)))
    if os.path.exists(path):
        return np.load(path)
    os.makedirs(CACHE, exist_ok=True)
    t = Teacher()
    out = np.stack([t.embed_rgb(c) for c in crops]) if len(crops) else np.zeros((0, 1, DIM), np.float32)
    np.save(path, out)
    return out


def main():
    from . import data
    reid = data.reid_crops()
    print("reid crops %d" % len(reid["path"]), flush=True)
    reid_embeddings(reid, log=lambda s: print(s, flush=True))
    for s in common.TRAIN_SEQS_IMAGES:
        d = data.mot_seq_crops(s)
        crop_embeddings("mot_" + s, d["crops"][d["vis"] >= 0.3])
    print("done", flush=True)


if __name__ == "__main__":
    main()
