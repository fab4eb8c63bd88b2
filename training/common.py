"""Shared helpers: paths, seeds, the sequence split, MOTChallenge gt parsing,
and the flat binary tensor format ("CTW1") that the C++ side loads.

Binary tensor file format (little-endian throughout):
    char[4]  magic  = b"CTW1"
    uint32   version = 1
    uint32   count   (number of tensors)
    count x {
        uint32  name_len; char[name_len] name (UTF-8, no terminator)
        uint32  ndim;     uint32[ndim] shape
        float32[prod(shape)] data, row-major (C order)
    }
"""
import os
import random
import struct

import numpy as np

_REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# CUETRACK_DATA, else the shared/ folder beside the repository (as CI lays it out), else /work/shared
DATA = os.environ.get("CUETRACK_DATA") or next(
    (p for p in (os.path.join(os.path.dirname(_REPO), "shared", "data"), "/work/shared/data") if os.path.isdir(p)),
    "/work/shared/data")
MOT = os.path.join(DATA, "mot")
REID = os.path.join(DATA, "reid")
CACHE = os.environ.get("CUETRACK_TRAIN_CACHE", "/tmp/cuetrack-train-cache")

# ---- Sequence split (docs/training.md). Validation sequences are never trained on.
# The FRCNN-mini sequences are the first frames of the same videos as the DPM ones,
# so a mini sequence goes to the same side as its DPM sequence.
TRAIN_SEQS_BOXES = ["TUD-Stadtmitte", "MOT17-04-DPM", "MOT17-05-DPM", "MOT17-13-DPM"]
TRAIN_SEQS_IMAGES = ["MOT17-04-FRCNN-mini", "MOT17-05-FRCNN-mini", "MOT17-13-FRCNN-mini"]
VAL_SEQS_IMAGES = ["TUD-Campus", "PETS09-S3MF1"]
VAL_SEQS_BOXES = ["TUD-Campus", "PETS09-S3MF1", "MOT17-02-DPM", "MOT17-10-DPM"]
NEVER = ["PETS09-S2L1", "MOT17-02-FRCNN-mini", "MOT17-10-FRCNN-mini"]

for _s in TRAIN_SEQS_BOXES + TRAIN_SEQS_IMAGES:
    assert _s not in VAL_SEQS_BOXES + VAL_SEQS_IMAGES + NEVER


def seed_all(seed):
    import torch
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def read_seqinfo(seq):
    info = {}
    with open(os.path.join(MOT, seq, "seqinfo.ini")) as f:
        for line in f:
            if "=" in line:
                k, v = line.strip().split("=", 1)
                info[k] = v
    return {"name": seq, "fps": float(info["frameRate"]), "length": int(info["seqLength"]),
            "width": int(info["imWidth"]), "height": int(info["imHeight"]),
            "img_dir": os.path.join(MOT, seq, info.get("imDir", "img1")),
            "ext": info.get("imExt", ".jpg")}


def read_gt(seq):
    """Pedestrian gt boxes -> {frame: [(id, l, t, w, h, vis), ...]}.
    MOT17 style (9 columns, name starts with MOT17): class 1 and consider 1 only.
    MOT15 style: rows with conf != 0."""
    assert seq != "PETS09-S2L1"
    path = os.path.join(MOT, seq, "gt", "gt.txt")
    rows = np.loadtxt(path, delimiter=",", ndmin=2)
    mot17 = seq.startswith("MOT17")
    frames = {}
    for r in rows:
        if mot17:
            if int(r[6]) != 1 or int(r[7]) != 1:
                continue
            vis = float(r[8])
        else:
            if r[6] == 0:
                continue
            vis = 1.0
        if r[4] <= 1 or r[5] <= 1:
            continue
        frames.setdefault(int(r[0]), []).append((int(r[1]), r[2], r[3], r[4], r[5], vis))
    return frames


def tracks_from_frames(frames):
    """{id: (frames int array, boxes float array Nx4 l,t,w,h, vis array)} sorted by frame."""
    tr = {}
    for f, lst in frames.items():
        for (i, l, t, w, h, v) in lst:
            tr.setdefault(i, []).append((f, l, t, w, h, v))
    out = {}
    for i, lst in tr.items():
        lst.sort()
        a = np.array(lst, dtype=np.float64)
        out[i] = (a[:, 0].astype(np.int64), a[:, 1:5].copy(), a[:, 5].copy())
    return out


def write_tensors(path, tensors):
    """tensors: list of (name, np.ndarray) -> CTW1 file."""
    with open(path, "wb") as f:
        f.write(b"CTW1")
        f.write(struct.pack("<II", 1, len(tensors)))
        for name, arr in tensors:
            a = np.ascontiguousarray(np.asarray(arr, dtype="<f4"))
            nb = name.encode("utf-8")
            f.write(struct.pack("<I", len(nb)))
            f.write(nb)
            f.write(struct.pack("<I", a.ndim))
            f.write(struct.pack("<%dI" % a.ndim, *a.shape))
            f.write(a.tobytes(order="C"))


def read_tensors(path):
    out = []
    with open(path, "rb") as f:
        assert f.read(4) == b"CTW1"
        ver, cnt = struct.unpack("<II", f.read(8))
        assert ver == 1
        for _ in range(cnt):
            (n,) = struct.unpack("<I", f.read(4))
            name = f.read(n).decode("utf-8")
            (nd,) = struct.unpack("<I", f.read(4))
            shape = struct.unpack("<%dI" % nd, f.read(4 * nd)) if nd else ()
            cntv = int(np.prod(shape)) if nd else 1
            data = np.frombuffer(f.read(4 * cntv), dtype="<f4").reshape(shape)
            out.append((name, data.copy()))
    return out
