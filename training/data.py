"""Crop data: re-identification sets and crops cut from MOT frames with gt.

All crops are resized to CNN_H x CNN_W (128 x 64), RGB, uint8, and cached as .npz
under CACHE (outside the repository; the data's licences forbid committing it).

Exclusions (docs/training.md):
  * CUHK03: one clean test split per protocol: the pair-1 part of the first classic test set
    (CLASSIC_SPLIT) and every CUHK03-NP pair-1 query/gallery person are excluded from training.
  * PRID 2011 (HELD_OUT) is never trained on: it is the cross-camera test set.
  * MOT: only the training sequences' frames (common.TRAIN_SEQS_IMAGES); crops of the
    validation sequences are cut separately and only ever used for evaluation.
"""
import csv
import glob
import os
import re

import numpy as np
from PIL import Image

from . import common

CNN_H, CNN_W = 128, 64
PETA = os.path.join(common.REID, "PETA", "PETA dataset")
CLASSIC_SPLIT = 0      # the one classic CUHK03 test set kept clean (docs/training.md)
HELD_OUT = "prid"      # the whole dataset held out as the cross-camera test


def load_crop(path):
    im = Image.open(path).convert("RGB").resize((CNN_W, CNN_H), Image.BILINEAR)
    return np.asarray(im, dtype=np.uint8)


def cuhk03_person(path):
    """labeled/train/NNNN_SS.jpg -> pair-1 person number (train NNNN+1, val 744+NNNN)."""
    folder = os.path.basename(os.path.dirname(path))
    n = int(os.path.basename(path)[:4])
    return n + 1 if folder in ("train", "train_resized") else 744 + n


def cuhk03_classic_testsets():
    import scipy.io as sio
    m = sio.loadmat(os.path.join(common.REID, "CUHK03", "splits_np",
                                 "testsets_classic_from_levyfan_bow.mat"))["testsets"]
    sets = []
    for i in range(m.shape[0]):
        t = m[i, 0]
        sets.append(sorted(int(p) for p in t[t[:, 0] == 1][:, 1]))
    return sets


def cuhk03np_rows():
    with open(os.path.join(common.REID, "CUHK03", "splits_np",
                           "cuhk03np_pair1_subset_labeled.csv")) as f:
        return list(csv.DictReader(f))


def cuhk03_excluded_persons():
    """The classic test set CLASSIC_SPLIT (pair-1 part, 62 persons) and the CUHK03-NP pair-1 test
    persons (416): 447 persons, so one classic split and NP pair 1 are clean test sets."""
    ex = set(cuhk03_classic_testsets()[CLASSIC_SPLIT])
    for r in cuhk03np_rows():
        if r["np_role"] != "train":
            ex.add(cuhk03_person(r["staged_path"]))
    return ex


def reid_identities(smoke=False):
    """-> list of (dataset, identity key, [(path, camera)...]) for CNN training."""
    ids = {}

    def add(ds, key, path, cam):
        ids.setdefault((ds, key), []).append((path, cam))

    ex = cuhk03_excluded_persons()
    for sub in ("labeled/train", "labeled/val", "detected/train_resized"):
        for p in sorted(glob.glob(os.path.join(common.REID, "CUHK03", sub, "*.jpg"))):
            person = cuhk03_person(p)
            if person in ex:
                continue
            cam = 0 if int(os.path.basename(p)[5:7]) < 5 else 1
            add("cuhk03", person, p, cam)
    for p in sorted(glob.glob(os.path.join(common.REID, "CUHK01", "campus", "*.jpg"))):
        b = os.path.basename(p)
        add("cuhk01", int(b[:4]), p, 0 if int(b[4:7]) <= 2 else 1)
    # PRID 2011 (HELD_OUT) is the cross-camera test set: never read here
    for p in sorted(glob.glob(os.path.join(PETA, "GRID", "archive", "*.jpeg"))):
        b = os.path.basename(p).split("_")
        if b[0] != "0000":  # 0000 = unpaired distractors
            add("grid", b[0], p, int(b[1]))
    for p in sorted(glob.glob(os.path.join(PETA, "3DPeS", "archive", "*.jpg"))):
        b = os.path.basename(p).split("_")
        add("3dpes", b[0], p, 0)  # camera not encoded reliably
    for p in sorted(glob.glob(os.path.join(PETA, "CAVIAR4REID", "archive", "*.jpg"))):
        b = os.path.basename(p)
        add("caviar", b[:4], p, 0 if int(b[5:8]) <= 10 else 1)
    for p in sorted(glob.glob(os.path.join(PETA, "i-LID", "archive", "*.jpg"))):
        b = os.path.basename(p)
        add("ilids", b[:4], p, 0)
    for p in sorted(glob.glob(os.path.join(PETA, "TownCentre", "archive", "*.jpg"))):
        b = os.path.basename(p).split("_")
        add("towncentre", int(b[0]), p, 0)
    out = [(ds, k, v) for (ds, k), v in sorted(ids.items(), key=lambda x: (x[0][0], str(x[0][1])))
           if len(v) >= 2]
    if smoke:
        out = out[::40]
    return out


def towncentre_tracks():
    """{track: [paths sorted by frame]} (used for appearance sequences)."""
    tr = {}
    for p in glob.glob(os.path.join(PETA, "TownCentre", "archive", "*.jpg")):
        t, fr = os.path.basename(p)[:-4].split("_")[:2]
        tr.setdefault(int(t), []).append((int(fr), p))
    return {t: [p for _, p in sorted(v)] for t, v in tr.items()}


def crop_box(img, box):
    l, t, w, h = box
    im = img.crop((int(round(l)), int(round(t)), int(round(l + w)), int(round(t + h))))
    return np.asarray(im.resize((CNN_W, CNN_H), Image.BILINEAR), dtype=np.uint8)


def mot_crops(seq, max_frames=None):
    """Crops of every gt box of a sequence with images.
    -> dict with arrays: crops (N,128,64,3) uint8, frame, id, box (N,4), vis."""
    info = common.read_seqinfo(seq)
    frames = common.read_gt(seq)
    avail = sorted(int(os.path.basename(p)[:-4]) for p in glob.glob(os.path.join(info["img_dir"], "*" + info["ext"])))
    if max_frames:
        avail = avail[:max_frames]
    crops, fr, ids, boxes, vis = [], [], [], [], []
    for f in avail:
        if f not in frames:
            continue
        img = Image.open(os.path.join(info["img_dir"], "%06d%s" % (f, info["ext"]))).convert("RGB")
        for (i, l, t, w, h, v) in frames[f]:
            crops.append(crop_box(img, (l, t, w, h)))
            fr.append(f); ids.append(i); boxes.append((l, t, w, h)); vis.append(v)
    return {"crops": np.stack(crops), "frame": np.array(fr), "id": np.array(ids),
            "box": np.array(boxes, dtype=np.float64), "vis": np.array(vis)}


def mot_det_crops(seq):
    """Crops of every det.txt box of the frames with images (negatives and run-time-like positives
    of the cue networks). -> dict: crops (N,128,64,3) uint8, frame, k (row of the box in its frame)."""
    from . import samples
    info = common.read_seqinfo(seq)
    dets = samples.read_dets(seq)
    crops, fr, ks = [], [], []
    for p in sorted(glob.glob(os.path.join(info["img_dir"], "*" + info["ext"]))):
        f = int(os.path.basename(p)[:-len(info["ext"])])
        if f not in dets:
            continue
        img = Image.open(p).convert("RGB")
        for k, b in enumerate(dets[f]):
            crops.append(crop_box(img, b)); fr.append(f); ks.append(k)
    return {"crops": np.stack(crops) if crops else np.zeros((0, CNN_H, CNN_W, 3), np.uint8),
            "frame": np.array(fr, np.int64), "k": np.array(ks, np.int64)}


def mot_seq_det_crops(seq, smoke=False):
    return cached("motdet_%s%s" % (seq, "_smoke" if smoke else ""), lambda: mot_det_crops(seq))


def cached(name, fn):
    os.makedirs(common.CACHE, exist_ok=True)
    path = os.path.join(common.CACHE, name + ".npz")
    if os.path.exists(path):
        z = np.load(path, allow_pickle=True)
        return {k: z[k] for k in z.files}
    d = fn()
    np.savez(path, **d)
    return d


def reid_crops(smoke=False):
    def build():
        idl = reid_identities(smoke)
        crops, labels, cams, dss, paths = [], [], [], [], []
        for li, (ds, key, items) in enumerate(idl):
            for p, c in items:
                crops.append(load_crop(p)); labels.append(li); cams.append(c); dss.append(ds)
                paths.append(os.path.relpath(p, common.REID))
        return {"crops": np.stack(crops), "label": np.array(labels), "cam": np.array(cams),
                "dataset": np.array(dss), "path": np.array(paths),
                "idkey": np.array(["%s:%s" % (d, k) for d, k, _ in idl])}
    return cached("reid2_smoke" if smoke else "reid2", build)  # reid2: the exclusions of CLASSIC_SPLIT / HELD_OUT


def mot_seq_crops(seq, smoke=False):
    return cached("mot_%s%s" % (seq, "_smoke" if smoke else ""),
                  lambda: mot_crops(seq, max_frames=8 if smoke else None))


def cuhk03_eval_crops():
    """All labeled CUHK03 pair-1 crops (train+val folders) with person and camera, for
    the classic and NP evaluations."""
    def build():
        crops, person, cam, paths = [], [], [], []
        for sub in ("train", "val"):
            for p in sorted(glob.glob(os.path.join(common.REID, "CUHK03", "labeled", sub, "*.jpg"))):
                crops.append(load_crop(p)); person.append(cuhk03_person(p))
                cam.append(0 if int(os.path.basename(p)[5:7]) < 5 else 1)
                paths.append("labeled/%s/%s" % (sub, os.path.basename(p)))
        return {"crops": np.stack(crops), "person": np.array(person), "cam": np.array(cam),
                "path": np.array(paths)}
    return cached("cuhk03_eval", build)
