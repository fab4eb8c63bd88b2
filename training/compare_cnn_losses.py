"""Loss comparison for the appearance CNN at equal budget (docs/training.md):
paper-style Siamese 0/1 softmax on pairs vs identity softmax vs softmax + triplet.

    /usr/bin/python3 -m training.compare_cnn_losses --epochs 6 --out /tmp/cnn_losses.json
"""
import argparse
import json

import numpy as np
import torch

from . import cnn, common, data, reid_eval, train_cues


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--epochs", type=int, default=6)
    ap.add_argument("--losses", default="siamese01,softmax,softmax+triplet")
    ap.add_argument("--out", default="/tmp/cnn_losses.json")
    a = ap.parse_args()
    torch.set_num_threads(1)
    common.seed_all(0)
    reid = data.reid_crops()
    crops, labels = [reid["crops"]], [reid["label"]]
    nl = int(reid["label"].max()) + 1
    for s in common.TRAIN_SEQS_IMAGES:
        d = data.mot_seq_crops(s)
        keep = d["vis"] >= 0.3
        ids = np.unique(d["id"][keep]); lab = {int(i): nl + k for k, i in enumerate(ids)}; nl += len(ids)
        crops.append(d["crops"][keep]); labels.append(np.array([lab[int(i)] for i in d["id"][keep]]))
    crops, labels = np.concatenate(crops), np.concatenate(labels)
    va = [data.mot_seq_crops(s) for s in common.VAL_SEQS_IMAGES]
    va_crops = np.concatenate([d["crops"] for d in va])
    va_ids = np.concatenate([d["id"] + 1000 * k for k, d in enumerate(va)])
    rng = np.random.RandomState(1)
    ia = rng.randint(0, len(va_ids), 4000)
    ib = np.array([rng.choice(np.where(va_ids == va_ids[i])[0]) if rng.rand() < 0.5 else rng.randint(len(va_ids))
                   for i in ia])
    res = {}
    for loss in a.losses.split(","):
        net, hist = cnn.train(crops, labels, a.epochs, print, seed=0, loss=loss)
        e = cnn.embed(net, va_crops)
        r = reid_eval.cuhk03_figures(lambda c: cnn.embed(net, c))
        r["mot_val_verif_auc"] = 100 * train_cues.auc((e[ia] * e[ib]).sum(1), va_ids[ia] == va_ids[ib])
        r["epochs"] = a.epochs
        res[loss] = r
        print(loss, r, flush=True)
        json.dump(res, open(a.out, "w"), indent=1, default=float)


if __name__ == "__main__":
    main()
