"""Probe / gallery folders for `cuetrack reid-eval` (the re-id figures of docs/training.md).

    /usr/bin/python3 -m training.reid_folders --out /tmp/reid-folders

writes, outside the repository (the data's licences forbid committing it):

  cuhk03-classic/draw_NN/{probe,gallery}   the pair-1 part (62 persons) of the classic CUHK03 test set
      kept clean of training (data.CLASSIC_SPLIT), single shot: one camera-1 and one camera-2 image
      per person, 10 draws with the same seed and order as training/reid_eval.py's cuhk03_figures
      (so both report the same pairs). Symlinks to the data.
  prid/{probe,gallery}   the held-out PRID 2011 single shot (data.HELD_OUT, never trained on): the
      200 persons of camera A seen by both cameras against all 749 camera-B images; symlinks named
      NNNN_cCAM_person_NNNN.png.
  cuhk03-np-pair1/{query,gallery}   CUHK03-NP restricted to pair 1; symlinks named
      LABEL_cCAM_FILE.jpg, so reid-eval's default rules read identity and camera and exclude
      same-identity same-camera gallery images (the NP rule).
  val-tracks/SEQ/{probe,gallery}   crops cut from the ground-truth boxes of the validation tracking
      sequences (training/common.py VAL_SEQS_IMAGES), files ID_FRAME.png (no camera: one camera).
      probe: every crop of the first quarter of every track; gallery: every crop of the second half
      of every track (multi-shot), so a probe and its true matches are at least a quarter of the
      track apart in time. Boxes with visibility < 0.3 or below 16 px height are left out.

Only the crops of val-tracks are written as image files (cut from the frames, not resized); the
CUHK03 folders are symlinks.
"""
import argparse
import glob
import os

import numpy as np
from PIL import Image

from . import common, data, reid_eval


def _link(src, dst):
    if os.path.lexists(dst):
        os.remove(dst)
    os.symlink(src, dst)


def cuhk03_classic(out, seed=0):
    ev = data.cuhk03_eval_crops()
    person, cam, path = ev["person"], ev["cam"], ev["path"]
    rng = np.random.RandomState(seed)
    n = 0
    ts = data.cuhk03_classic_testsets()[data.CLASSIC_SPLIT]
    for k in range(reid_eval.CLASSIC_DRAWS):
        d = os.path.join(out, "cuhk03-classic", "draw_%02d" % k)
        for sub in ("probe", "gallery"):
            os.makedirs(os.path.join(d, sub), exist_ok=True)
            for f in glob.glob(os.path.join(d, sub, "*")):
                os.remove(f)
        for p in ts:  # same draw order as reid_eval.cuhk03_figures
            a = np.where((person == p) & (cam == 0))[0]
            b = np.where((person == p) & (cam == 1))[0]
            if len(a) == 0 or len(b) == 0:
                continue
            ia, ib = rng.choice(a), rng.choice(b)
            for sub, i in (("probe", ia), ("gallery", ib)):
                _link(os.path.join(common.REID, "CUHK03", str(path[i])),
                      os.path.join(d, sub, "%05d_%s" % (p, os.path.basename(str(path[i])))))
            n += 1
    return n


def prid(out):
    d = os.path.join(out, "prid")
    counts = {}
    for sub in ("probe", "gallery"):
        os.makedirs(os.path.join(d, sub), exist_ok=True)
        for f in glob.glob(os.path.join(d, sub, "*")):
            os.remove(f)
    for path, person, cam in reid_eval.prid_files():
        sub = "probe" if cam == 0 else "gallery"
        _link(path, os.path.join(d, sub, "%04d_c%d_%s" % (person, cam, os.path.basename(path))))
        counts[sub] = counts.get(sub, 0) + 1
    return counts


def cuhk03_np(out):
    rows = data.cuhk03np_rows()
    d = os.path.join(out, "cuhk03-np-pair1")
    counts = {}
    for sub in ("query", "gallery"):
        os.makedirs(os.path.join(d, sub), exist_ok=True)
        for f in glob.glob(os.path.join(d, sub, "*")):
            os.remove(f)
    for r in rows:
        role = r["np_role"]
        if role not in ("query", "gallery"):
            continue
        src = os.path.join(common.REID, "CUHK03", r["staged_path"])
        name = "%04d_c%d_%s" % (int(r["np_label"]), int(r["camid"]), os.path.basename(r["staged_path"]))
        _link(src, os.path.join(d, role, name))
        counts[role] = counts.get(role, 0) + 1
    return counts


def val_tracks(out, min_vis=0.3, min_h=16):
    res = {}
    for seq in common.VAL_SEQS_IMAGES:
        info = common.read_seqinfo(seq)
        frames = common.read_gt(seq)
        avail = set(int(os.path.basename(p)[:-len(info["ext"])])
                    for p in glob.glob(os.path.join(info["img_dir"], "*" + info["ext"])))
        tracks = {}
        for f, boxes in frames.items():
            if f not in avail:
                continue
            for (i, l, t, w, h, v) in boxes:
                if v >= min_vis and h >= min_h:
                    tracks.setdefault(int(i), []).append((int(f), (l, t, w, h)))
        want = {}  # frame -> [(id, box, role)]
        for i, tr in tracks.items():
            tr.sort()
            if len(tr) < 4:
                continue
            for f, b in tr[:len(tr) // 4]:
                want.setdefault(f, []).append((i, b, "probe"))
            for f, b in tr[len(tr) // 2:]:
                want.setdefault(f, []).append((i, b, "gallery"))
        d = os.path.join(out, "val-tracks", seq)
        for sub in ("probe", "gallery"):
            os.makedirs(os.path.join(d, sub), exist_ok=True)
            for g in glob.glob(os.path.join(d, sub, "*")):
                os.remove(g)
        n = {"probe": 0, "gallery": 0}
        for f in sorted(want):
            img = Image.open(os.path.join(info["img_dir"], "%06d%s" % (f, info["ext"]))).convert("RGB")
            W, H = img.size
            for i, (l, t, w, h), role in want[f]:
                box = (max(0, int(round(l))), max(0, int(round(t))), min(W, int(round(l + w))), min(H, int(round(t + h))))
                if box[2] - box[0] < 4 or box[3] - box[1] < 8:
                    continue
                img.crop(box).save(os.path.join(d, role, "%04d_%06d.png" % (i, f)))
                n[role] += 1
        res[seq] = n
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="a folder outside the repository, e.g. /tmp/reid-folders")
    a = ap.parse_args(argv)
    repo = os.path.realpath(os.path.join(os.path.dirname(__file__), ".."))
    if os.path.realpath(a.out).startswith(repo + os.sep):
        raise SystemExit("--out must be outside the repository (the data may not be committed)")
    import shutil
    shutil.rmtree(os.path.join(a.out, "cuhk03-classic"), ignore_errors=True)  # earlier layouts
    print("cuhk03 classic: %d probe/gallery pairs over %d draws of test set %d" %
          (cuhk03_classic(a.out), reid_eval.CLASSIC_DRAWS, data.CLASSIC_SPLIT + 1))
    print("prid (held out): %s" % prid(a.out))
    print("cuhk03-np pair 1: %s" % cuhk03_np(a.out))
    print("val tracks: %s" % val_tracks(a.out))


if __name__ == "__main__":
    main()
