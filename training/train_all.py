"""Train and export everything for cuetrack's learned similarity.

    /usr/bin/python3 -m training.train_all --out models/            # full (about 35-45 min on 2 cores)
    /usr/bin/python3 -m training.train_all --smoke --out /tmp/ct-smoke   # CI smoke (< 2 min)

Stages: appearance CNN -> ONNX; embeddings of every crop; cue networks A, M, I
(pretraining); target network O (joint, from the pretrained A, M, I) for the main
model and the ablations; CTW1 weight files, config.json, golden files, metrics.json,
training curves. See docs/training.md.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

from . import cnn, common, cues, data, reid_eval, samples, teacher, train_cues
from .common import write_tensors

ABLATIONS = [("AM", "lstm", "lstm"), ("AI", "lstm", "lstm"), ("MI", "lstm", "lstm"), ("A", "lstm", "lstm"),
             ("M", "lstm", "lstm"), ("I", "lstm", "lstm"), ("AMI", "fc", "lstm"), ("AMI", "fc", "fc")]


def model_name(c, target, subnet):
    return "target_%s%s" % (c, "" if (target, subnet) == ("lstm", "lstm") else
                            ("_fcO" if subnet == "lstm" else "_fcall"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="models")
    ap.add_argument("--smoke", action="store_true", help="tiny subset, 1 epoch, whole path (CI)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (2 threads are much slower on a busy 2-core box)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cnn-epochs", type=int, default=24)
    ap.add_argument("--cnn-budget", type=float, default=900, help="seconds")
    ap.add_argument("--cnn-arch", default="cuenet-m", choices=list(cnn.ARCHS),
                    help="cuenet-m (32.6 M MACs, models/, the default); cuenet-s (22 M); cuenet-s2, cuenet-s on the 2x2-averaged input (5.5 M, models/cuenet-s2/)")
    ap.add_argument("--cnn-pool", type=int, default=0, choices=[0, 1, 2],
                    help="legacy: 1 = --cnn-arch cuenet-s, 2 = --cnn-arch cuenet-s2")
    ap.add_argument("--distill", default="auto", choices=["auto", "on", "off"],
                    help="distil the CNN from the OSNet teacher (training/teacher.py); auto: when python3-opencv and the teacher file are there")
    ap.add_argument("--colour-aug", type=int, default=1, help="1: per-channel gain and grey augmentation of the CNN crops")
    ap.add_argument("--kd-feat", type=float, default=5.0, help="weight of the teacher feature loss")
    ap.add_argument("--kd-rel", type=float, default=20.0, help="weight of the teacher relation loss")
    ap.add_argument("--cnn-init", default="", help="cnn.pt to continue from (a new cosine cycle, --cnn-lr peak)")
    ap.add_argument("--cnn-lr", type=float, default=1e-3)
    ap.add_argument("--cnn-loss", default="softmax+triplet", choices=["softmax+triplet", "softmax", "siamese01"])
    ap.add_argument("--cue-epochs", type=int, default=10)
    ap.add_argument("--target-epochs", type=int, default=8)
    ap.add_argument("--ablation-epochs", type=int, default=5)
    ap.add_argument("--lr-step", type=int, default=5)
    ap.add_argument("--n-hist", type=int, default=24000, help="histories per training pool (2 samples each)")
    ap.add_argument("--ablations", default="all", help="'all', 'none' or comma list like AM,MI,AMI_fcO,AMI_fcall")
    ap.add_argument("--reuse-cnn", default="", help="ONNX dir with a trained cnn.pt to skip CNN training")
    ap.add_argument("--docs", default="", help="write training_curves.png here (e.g. docs)")
    ap.add_argument("--reuse-cues", default="", help="e.g. MI: load these pretrained cue nets from the cache dir")
    ap.add_argument("--skip-main", action="store_true", help="do not train target_AMI (ablation-only run)")
    ap.add_argument("--cnn-only", action="store_true", help="stop after the CNN (trained, cached, exported, re-id figures)")
    ap.add_argument("--pretrain-only", default="", help="e.g. MI: pretrain only these cue nets into the cache, then stop")
    ap.add_argument("--tag", default="", help="suffix of metrics/histories files (parallel runs)")
    ap.add_argument("--pixelfree-samples", default="gt", choices=["gt", "detector", "mixed"],
                    help="pool of the networks without A (cue M, cue I, target_MI/M/I): gt = the gt-box pool of the "
                         "targets with A (samples.make_pairs, the committed files); detector = the detector's boxes "
                         "as the tracker sees them (samples.make_runtime_pairs); mixed = both, half each")
    ap.add_argument("--target-samples", default="gt", choices=["gt", "detector"],
                    help="pool of the targets with A: gt = samples.make_pairs (gt boxes, synthetic appearance on "
                         "the box sequences); detector = samples.make_runtime_pairs on every training sequence (the "
                         "detector's boxes; real crops where there are images), M and I from the pixel-free pool")
    ap.add_argument("--pixelfree-seqs", default="",
                    help="comma list: the box sequences of the detector pool (a subset of the training side, e.g. "
                         "for leave-one-sequence-out; default: all of them)")
    ap.add_argument("--pixelfree-hist", type=int, default=0,
                    help="histories per box sequence of the detector pool (default: --n-hist / 4)")
    a = ap.parse_args(argv)
    if a.smoke:
        a.cnn_epochs, a.cnn_budget, a.cue_epochs, a.target_epochs, a.ablation_epochs = 1, 15, 1, 1, 1
        a.n_hist, a.lr_step = 400, 1
        a.ablations = "AMI_fcO,AMI_fcall" if a.ablations == "all" else a.ablations
    if a.cnn_pool:
        a.cnn_arch = "cuenet-s2" if a.cnn_pool == 2 else "cuenet-s"
    torch.set_num_threads(a.threads)
    common.seed_all(a.seed)
    os.makedirs(os.path.join(a.out, "golden"), exist_ok=True)
    logf = open(os.path.join(a.out if a.smoke else common.CACHE, "train_log%s.txt" % a.tag), "w") if True else None
    t_start = time.time()

    def log(s):
        line = "[%7.1fs] %s" % (time.time() - t_start, s)
        print(line, flush=True)
        logf.write(line + "\n"); logf.flush()

    os.makedirs(common.CACHE, exist_ok=True)
    metrics = {"smoke": a.smoke, "args": vars(a)}

    # ---------------------------------------------------------------- crops
    reid = data.reid_crops(a.smoke)
    log("reid crops %d, identities %d" % (len(reid["label"]), len(reid["idkey"])))
    mot_tr = {s: data.mot_seq_crops(s, a.smoke) for s in common.TRAIN_SEQS_IMAGES}
    mot_va = {s: data.mot_seq_crops(s, a.smoke) for s in common.VAL_SEQS_IMAGES}
    log("mot crops train %s val %s" % ({k: len(v["id"]) for k, v in mot_tr.items()},
                                        {k: len(v["id"]) for k, v in mot_va.items()}))

    # CNN training set: reid identities + MOT training-sequence identities (vis >= 0.3)
    crops = [reid["crops"]]
    labels = [reid["label"]]
    nl = int(reid["label"].max()) + 1
    for s, d in mot_tr.items():
        keep = d["vis"] >= 0.3
        ids = np.unique(d["id"][keep])
        lab = {int(i): nl + k for k, i in enumerate(ids)}
        nl += len(ids)
        crops.append(d["crops"][keep]); labels.append(np.array([lab[int(i)] for i in d["id"][keep]]))
    cnn_crops = np.concatenate(crops)
    cnn_labels = np.concatenate(labels)
    kd = None
    if a.distill != "off" and not a.reuse_cnn:
        why = teacher.unavailable()
        if why and a.distill == "on":
            raise SystemExit("--distill on: " + why)
        if why:
            log("no distillation: " + why)
        else:
            kd = np.concatenate([teacher.reid_embeddings(reid, log)] +
                                [teacher.crop_embeddings("mot_" + s + ("_smoke" if a.smoke else ""),
                                                         d["crops"][d["vis"] >= 0.3], log)
                                 for s, d in mot_tr.items()])
            assert len(kd) == len(cnn_labels)
            log("teacher embeddings %s" % (kd.shape,))
    metrics["cnn_distill"] = kd is not None
    metrics["cnn_train"] = {"images": int(len(cnn_labels)), "identities": int(nl)}
    log("cnn train images %d identities %d" % (len(cnn_labels), nl))

    # MOT validation crops: verification AUC per epoch (pairs of crops, same id vs other id)
    va_crops = np.concatenate([d["crops"] for d in mot_va.values()])
    va_ids = np.concatenate([d["id"] + 1000 * k for k, d in enumerate(mot_va.values())])
    rng = np.random.RandomState(1)
    ia = rng.randint(0, len(va_ids), 4000)
    ib = np.array([rng.choice(np.where(va_ids == va_ids[i])[0]) if rng.rand() < 0.5 else rng.randint(len(va_ids))
                   for i in ia])
    same = va_ids[ia] == va_ids[ib]

    def cnn_val(model):  # curves only: the CNN kept is the last epoch's, whatever these say
        e = cnn.embed(model, va_crops)
        s = (e[ia] * e[ib]).sum(1)
        out = {"mot_val_verif_auc": 100 * train_cues.auc(s, same)}
        if not a.smoke:
            out["prid_r1"] = reid_eval.prid_figures(lambda c: cnn.embed(model, c))["prid_r1"]
        model.train()
        return out

    cnn_pt = os.path.join(a.reuse_cnn, "cnn.pt") if a.reuse_cnn else ""
    arch_json = os.path.join(a.reuse_cnn, "cnn_arch.json") if a.reuse_cnn else ""
    if cnn_pt and os.path.exists(cnn_pt):
        aj = json.load(open(arch_json)) if os.path.exists(arch_json) else {"pool": 1}
        arch = aj.get("arch") or ("cuenet-s2" if aj.get("pool") == 2 else "cuenet-s")
        if arch != a.cnn_arch:
            raise SystemExit("%s is a %s, not a %s (--cnn-arch)" % (cnn_pt, arch, a.cnn_arch))
        net = cnn.CueNet(0, arch=a.cnn_arch)  # without the identity classifier (training only)
        net.load_state_dict({k: v for k, v in torch.load(cnn_pt).items() if not k.startswith("cls.")})
        net.eval()
        cnn_hist = json.load(open(os.path.join(a.reuse_cnn, "cnn_hist.json")))
        log("cnn reused from %s" % cnn_pt)
    else:
        net, cnn_hist = cnn.train(cnn_crops, cnn_labels, a.cnn_epochs, log, seed=a.seed, loss=a.cnn_loss,
                                  time_budget=a.cnn_budget, val_fn=cnn_val, arch=a.cnn_arch, lr=a.cnn_lr,
                                  init=torch.load(a.cnn_init) if a.cnn_init else None, teacher=kd,
                                  w_feat=a.kd_feat, w_rel=a.kd_rel, colour_aug=bool(a.colour_aug))
        if a.cnn_init:  # the history covers both cycles
            prev = os.path.splitext(a.cnn_init)[0] + "_hist.json"  # cnn.pt -> cnn_hist.json
            if os.path.exists(prev):
                first = json.load(open(prev))
                cnn_hist = first + [dict(h, epoch=h["epoch"] + len(first), time=h["time"] + first[-1]["time"],
                                         cycle=2) for h in cnn_hist]
        if not a.smoke:
            torch.save(net.state_dict(), os.path.join(common.CACHE, "cnn.pt"))
            json.dump({"arch": a.cnn_arch, "pool": net.input_pool}, open(os.path.join(common.CACHE, "cnn_arch.json"), "w"))
            json.dump(cnn_hist, open(os.path.join(common.CACHE, "cnn_hist.json"), "w"))
    metrics["cnn_hist"] = cnn_hist
    metrics["cnn_macs"] = cnn.count_macs(net)
    metrics["cnn_params"] = int(sum(p.numel() for n, p in net.named_parameters() if not n.startswith("cls")))
    net.eval()

    # ---------------------------------------------------------------- export CNN
    ops = {}
    for b in (1, 16):
        p = os.path.join(a.out, "appearance_cnn_b%d.onnx" % b)
        ops[b] = cnn.export_onnx(net, p, b)
    # golden: synthetic crops (never real data in the repo)
    g = torch.Generator().manual_seed(123)
    low = torch.rand(3, 3, 8, 4, generator=g) * 255
    gx = torch.nn.functional.interpolate(low, size=(128, 64), mode="bilinear", align_corners=False)
    gx = (gx + 20 * torch.randn(3, 3, 128, 64, generator=g)).clamp(0, 255).round()
    with torch.no_grad():
        gf = net.features(gx).numpy()
    ge = gf / np.sqrt((gf * gf).sum(1, keepdims=True) + 1e-12)
    ref = cnn.onnx_reference_run(os.path.join(a.out, "appearance_cnn_b1.onnx"), gx[:1].numpy().astype(np.float64))
    metrics["cnn_onnx_vs_torch_maxabs"] = float(np.abs(ref - gf[:1]).max())
    log("onnx ops %s; onnx(numpy reference) vs torch max abs diff %.3g" % (ops[1], metrics["cnn_onnx_vs_torch_maxabs"]))
    write_tensors(os.path.join(a.out, "golden", "appearance_cnn.ctw"),
                  [("input", gx.numpy()), ("feature", gf), ("embedding", ge)])

    # ---------------------------------------------------------------- re-id figures
    if not a.smoke and not a.reuse_cnn:
        rf = reid_eval.cuhk03_figures(lambda c: cnn.embed(net, c))
        rb = reid_eval.cuhk03_figures(reid_eval.colour_hist)
        rf.update(reid_eval.prid_figures(lambda c: cnn.embed(net, c)))
        rb.update(reid_eval.prid_figures(reid_eval.colour_hist))
        metrics["reid_cnn"] = rf; metrics["reid_colour_hist"] = rb
        log("reid cnn %s" % rf); log("reid colour hist %s" % rb)

    if not a.smoke and not a.reuse_cnn:  # the CNN's figures, for runs that reuse this CNN
        json.dump({k: metrics[k] for k in ("reid_cnn", "reid_colour_hist", "cnn_train", "cnn_distill") if k in metrics},
                  open(os.path.join(common.CACHE, "cnn_metrics.json"), "w"), indent=1, default=float)
    elif a.reuse_cnn and os.path.exists(os.path.join(a.reuse_cnn, "cnn_metrics.json")):
        metrics.update(json.load(open(os.path.join(a.reuse_cnn, "cnn_metrics.json"))))
    if a.cnn_only:
        json.dump(metrics, open(os.path.join(a.out, "metrics_cnn%s.json" % a.tag), "w"), indent=1, default=float)
        log("cnn only: done")
        return

    # ---------------------------------------------------------------- embedding table
    parts, off = [], 0
    reid_rows = np.arange(len(reid["label"]))
    parts.append(reid["crops"]); off += len(reid["label"])
    crop_index = {}
    for s, d in list(mot_tr.items()) + list(mot_va.items()):
        crop_index[s] = {(int(f), int(i)): off + k for k, (f, i) in enumerate(zip(d["frame"], d["id"]))}
        parts.append(d["crops"]); off += len(d["id"])
    for s in common.TRAIN_SEQS_IMAGES + common.VAL_SEQS_IMAGES:  # det.txt boxes: false alarms, duplicates, detector positives
        d = data.mot_seq_det_crops(s, a.smoke)
        crop_index[s].update({(int(f), samples.det_id(int(f), int(k))): off + j
                              for j, (f, k) in enumerate(zip(d["frame"], d["k"]))})
        parts.append(d["crops"]); off += len(d["frame"])
    t0 = time.time()
    emb_np = np.concatenate([cnn.embed(net, p) for p in parts])
    emb = torch.from_numpy(emb_np)
    log("embedded %d crops in %.1fs" % (len(emb_np), time.time() - t0))

    # appearance groups (identity sequences)
    groups_ordered, groups_multi = [], []
    ds, lab = reid["dataset"], reid["label"]
    for l in np.unique(lab):
        rows = reid_rows[lab == l]
        if ds[rows[0]] == "towncentre":
            fr = [int(os.path.basename(str(p))[:-4].split("_")[1]) for p in reid["path"][rows]]
            groups_ordered.append(rows[np.argsort(fr)])
        else:
            groups_multi.append(rows)
    for s, d in mot_tr.items():
        for i in np.unique(d["id"]):
            r = np.where(d["id"] == i)[0]
            groups_ordered.append(np.array([crop_index[s][(int(d["frame"][k]), int(i))] for k in r[np.argsort(d["frame"][r])]]))
    all_groups = groups_ordered + groups_multi

    # ---------------------------------------------------------------- cue samples
    srng = np.random.RandomState(a.seed + 7)
    synth = {}

    def app_fn(sd, tid, f, slot):
        if sd.crop_index is not None:
            return sd.crop_index.get((f, tid), -1)
        key = (sd.name, tid)
        if key not in synth:
            synth[key] = all_groups[srng.randint(len(all_groups))]
        gr = synth[key]
        return int(gr[slot % len(gr)])

    tr_parts = []
    n_box = a.n_hist // len(common.TRAIN_SEQS_BOXES)
    for s in common.TRAIN_SEQS_BOXES:
        tr_parts.append(samples.make_pairs(samples.SeqData(s), n_box, srng, app_fn))
    for s in common.TRAIN_SEQS_IMAGES:
        tr_parts.append(samples.make_pairs(samples.SeqData(s, crop_index[s]), max(50, a.n_hist // 40), srng, app_fn))
    train_box = samples.concat(tr_parts)
    app_only = samples.appearance_pairs(groups_ordered, a.n_hist // 2, srng, emb_np, ordered=True)
    app_multi = samples.appearance_pairs(groups_multi, a.n_hist // 2, srng, emb_np, ordered=False)
    train_A = samples.concat([app_only, app_multi, samples.concat(tr_parts[len(common.TRAIN_SEQS_BOXES):])])
    px_seqs = a.pixelfree_seqs.split(",") if a.pixelfree_seqs else common.TRAIN_SEQS_BOXES
    bad = [s for s in px_seqs if s not in common.TRAIN_SEQS_BOXES]
    if bad:
        raise SystemExit("--pixelfree-seqs: %s not a training box sequence (%s)" % (bad, common.TRAIN_SEQS_BOXES))
    if a.pixelfree_samples in ("detector", "mixed"):
        n_px = a.pixelfree_hist or a.n_hist // len(common.TRAIN_SEQS_BOXES)
        half = 2 if a.pixelfree_samples == "mixed" else 1
        train_px = samples.concat([samples.make_runtime_pairs(samples.SeqData(s), n_px // half, srng) for s in px_seqs] +
                                  [samples.make_pairs(samples.SeqData(s), n_px // 2, srng, app_fn)
                                   for s in px_seqs if half == 2])
    elif a.pixelfree_seqs:  # the gt-box pool of those sequences only
        train_px = samples.concat([samples.make_pairs(samples.SeqData(s), n_box, srng, app_fn) for s in px_seqs])
    else:
        train_px = train_box
    if a.target_samples == "detector":
        if a.pixelfree_samples == "gt":
            raise SystemExit("--target-samples detector needs --pixelfree-samples detector or mixed (M and I of that pool)")
        n_px = a.pixelfree_hist or a.n_hist // len(common.TRAIN_SEQS_BOXES)
        train_tgt = samples.concat(
            [samples.make_runtime_pairs(samples.SeqData(s), n_px, srng, app_fn) for s in common.TRAIN_SEQS_BOXES] +
            [samples.make_runtime_pairs(samples.SeqData(s, crop_index[s]), max(50, a.n_hist // 40), srng, app_fn)
             for s in common.TRAIN_SEQS_IMAGES])
    else:
        train_tgt = train_box
    vrng = np.random.RandomState(999)  # fixed validation pairs, no jitter / dropout
    # the validation pairs keep the earlier definition (gt boxes, other targets as negatives, gaps up to
    # 10 frames), so models of both sample definitions compare on the same pairs
    val_box = {s: samples.make_pairs(samples.SeqData(s), 200 if a.smoke else 2500, vrng, None, jitter=False, drop=0,
                                     max_gap=10, detector=False, p_gap1=0.6)
               for s in common.VAL_SEQS_BOXES}
    val_img = {s: samples.make_pairs(samples.SeqData(s, crop_index[s]), 200 if a.smoke else 2500, vrng,
                                     lambda sd, tid, f, slot: sd.crop_index.get((f, tid), -1), jitter=False, drop=0,
                                     max_gap=10, detector=False, p_gap1=0.6)
               for s in common.VAL_SEQS_IMAGES}
    # run-time-like validation pairs (the training definition: det.txt false alarms and duplicates,
    # gaps up to the longest occlusion) on the image sequences, where every crop exists
    val_rt = {s: samples.make_pairs(samples.SeqData(s, crop_index[s]), 200 if a.smoke else 2500, vrng,
                                    lambda sd, tid, f, slot: sd.crop_index.get((f, tid), -1), jitter=False, drop=0)
              for s in common.VAL_SEQS_IMAGES}
    # keep only validation samples whose crops all exist (frames with images)
    for vset in (val_img, val_rt):
        for s, d in vset.items():
            ok = (d["capp"] >= 0) & np.array([(row[:L] >= 0).all() for row, L in zip(d["app"], d["L"])])
            vset[s] = {k: v[ok] for k, v in d.items()}
    val_img_all = samples.concat(list(val_img.values()))
    val_box_all = samples.concat(list(val_box.values()))
    metrics["samples"] = {"train_box": int(len(train_box["L"])), "train_A": int(len(train_A["L"])),
                          "train_pixelfree": int(len(train_px["L"])), "pixelfree_samples": a.pixelfree_samples,
                          "train_target": int(len(train_tgt["L"])), "target_samples": a.target_samples,
                          "val_box": {s: int(len(d["L"])) for s, d in val_box.items()},
                          "val_img": {s: int(len(d["L"])) for s, d in val_img.items()}}
    log("samples %s" % metrics["samples"])
    T = train_cues.to_torch
    train_box_t, train_A_t = T(train_box), T(train_A)
    train_px_t = train_box_t if train_px is train_box else T(train_px)
    train_tgt_t = train_box_t if a.target_samples == "gt" else T(train_tgt)
    vb = {"val_box": T(val_box_all), "val_img": T(val_img_all)}
    vbs = {s: T(d) for s, d in val_box.items()}
    vis = {s: T(d) for s, d in val_img.items() if len(d["L"])}
    vbs = {s: d for s, d in vbs.items() if len(d["L"])}
    vrt = T(samples.concat(list(val_rt.values())))
    metrics["samples"]["val_runtime_img"] = {s: int(len(d["L"])) for s, d in val_rt.items()}
    # detector pairs (samples.make_runtime_pairs: histories of detector boxes, as the tracker keeps them)
    # on every validation sequence without appearance, and with the real crops on the image sequences
    drng = np.random.RandomState(998)
    n_det = 200 if a.smoke else 2500
    val_det = T(samples.concat([samples.make_runtime_pairs(samples.SeqData(s), n_det, drng)
                                for s in common.VAL_SEQS_BOXES]))
    val_det_img = T(samples.concat([samples.make_runtime_pairs(
        samples.SeqData(s, crop_index[s]), n_det, drng, lambda sd, tid, f, slot: sd.crop_index.get((f, tid), -1))
        for s in common.VAL_SEQS_IMAGES]))
    metrics["samples"]["val_det_box"] = int(len(val_det["L"]))
    metrics["samples"]["val_det_img"] = int(len(val_det_img["L"]))

    # ---------------------------------------------------------------- pretrain A, M, I
    runs = [] if a.skip_main else [("AMI", "lstm", "lstm")]
    if a.ablations == "all":
        runs += ABLATIONS
    elif a.ablations != "none":
        for x in a.ablations.split(","):
            cset, _, var = x.partition("_")
            runs.append((cset, "fc" if var else "lstm", "fc" if var == "fcall" else "lstm"))
    hist_all = {"cnn": cnn_hist}
    sub, sub_px = {}, {}  # sub: the sub-networks of the targets with A; sub_px: of those without
    res = {}
    # M and I pretrained on the pixel-free pool too (cached as cue_X_px.pt) when it differs
    need_px = train_px is not train_box and (any("A" not in r[0] for r in runs) or a.pretrain_only or
                                                a.target_samples == "detector")
    pre = [(c, False) for c in "MIA"] + ([(c, True) for c in "MI"] if need_px else [])
    for c, px in pre:
        if a.pretrain_only and c not in a.pretrain_only:
            continue
        m = cues.CueNet(cues.CUE_DIM[c], mult=(c in cues.MULT))
        tr = train_A_t if c == "A" else train_px_t if px else train_box_t
        vsets = {"val_img": vb["val_img"]} if c == "A" else vb
        key = "cue_%s%s" % (c, "_px" if px else "")
        cpt = os.path.join(common.CACHE, key + ".pt")
        if c in a.reuse_cues and os.path.exists(cpt):
            m.load_state_dict(torch.load(cpt)); m.eval()
            log("cue %s reused from %s" % (key, cpt))
        else:
            hist_all[key] = train_cues.train(m, c, tr, emb, vsets, a.cue_epochs, log, step=a.lr_step,
                                             seed=a.seed, name=key)
            if not a.smoke:
                torch.save(m.state_dict(), cpt)
        (sub_px if px else sub)[c] = m
        if px:
            continue
        r = {s: train_cues.evaluate(m, c, d, emb) for s, d in vis.items()}
        if c != "A":
            r.update({s: train_cues.evaluate(m, c, d, emb) for s, d in vbs.items()})
        r["all_img"] = train_cues.evaluate(m, c, vb["val_img"], emb)
        r["runtime_img"] = train_cues.evaluate(m, c, vrt, emb)
        r["det_img"] = train_cues.evaluate(m, c, val_det_img, emb)
        if c != "A":
            r["det_box"] = train_cues.evaluate(m, c, val_det, emb)
        if c != "A":
            r["all_box"] = train_cues.evaluate(m, c, vb["val_box"], emb)
        res["cue_" + c] = r
        log("cue %s val %s" % (c, r))
        write_tensors(os.path.join(a.out, "cue_%s.ctw" % c), cues.tensors_of_cuenet(c, m))

    if a.pretrain_only:
        log("pretrain only (%s): done" % a.pretrain_only)
        return

    # ---------------------------------------------------------------- target O (+ ablations)
    targets = {}
    for (cset, target, subnet) in runs:
        name = model_name(cset, target, subnet)
        m = cues.TargetNet(cset, target=target, subnet=subnet)
        pixel_free = "A" not in cset
        pool = train_px_t if pixel_free else train_tgt_t
        if subnet == "lstm":
            for c in cset:
                use_px = (pixel_free or a.target_samples == "detector") and c in sub_px
                m.sub[c].load_state_dict((sub_px if use_px else sub)[c].state_dict())
        else:  # FC sub-networks: pretrain them like the LSTM ones (fewer epochs)
            for c in cset:
                tr = train_A_t if c == "A" else pool
                train_cues.train(m.sub[c], c, tr, emb, {}, a.ablation_epochs, log, step=a.lr_step, seed=a.seed,
                                 name=name + "/pre_" + c)
        ep = a.target_epochs if name == "target_AMI" else a.ablation_epochs
        hist_all[name] = train_cues.train(m, None, pool, emb, {"val_img": vb["val_img"]}, ep, log,
                                          step=a.lr_step, seed=a.seed, name=name)
        r = {s: train_cues.evaluate(m, None, d, emb) for s, d in vis.items()}
        r["all_img"] = train_cues.evaluate(m, None, vb["val_img"], emb)
        r["runtime_img"] = train_cues.evaluate(m, None, vrt, emb)
        r["det_img"] = train_cues.evaluate(m, None, val_det_img, emb)
        if "A" not in cset:
            r["det_box"] = train_cues.evaluate(m, None, val_det, emb)
        res[name] = r
        log("%s val %s" % (name, r))
        write_tensors(os.path.join(a.out, name + ".ctw"), cues.tensors_of_target(m))
        targets[name] = m
    metrics["pairs"] = res

    # ---------------------------------------------------------------- config, golden, metrics
    cfg = {
        "format": "CTW1 (see docs/training.md)",
        "H": 128, "k": 100, "history": samples.HIST,
        "motion": {"input": "velocity of box centres, (dx, dy) / (h_ref * dt_seconds), then sign(v)*log(1+|v|)",
                   "h_ref": "height of the target's last history box", "dim": 2},
        "interaction": {"full_grid": samples.GRID_FULL, "sub_grid": samples.GRID, "dim": samples.GRID ** 2,
                        "cell": "W/15 x H/15 of the image", "index": "n*7+m, m=floor(dx/cw+3.5) column, n=floor(dy/ch+3.5) row"},
        "appearance_cnn": {"files": {"1": "appearance_cnn_b1.onnx", "16": "appearance_cnn_b16.onnx"},
                           "input": [3, 128, 64], "layout": "NCHW float32", "channels": "RGB",
                           "values": "raw pixel values 0..255 (normalisation is inside the graph)",
                           "resize": "crop the box (clipped, zero outside the image), resize to 64x128 (w x h) bilinear",
                           "output": "feature (N,128); embedding = feature / sqrt(sum(feature^2) + 1e-12)",
                           "dim": cnn.EMB, "macs": metrics["cnn_macs"],
                           "arch": {"cuenet-s2": "cuenet-s2 (2x2 average of the input folded into conv 1)"}.get(a.cnn_arch, a.cnn_arch),
                           "distilled_from": "OSNet x0.25 (MSMT17), training only" if metrics.get("cnn_distill") else None},
        "appearance": {"input": "L2-normalised CNN embedding times a_scale (history steps and candidate)",
                       "a_scale": cues.A_SCALE, "fc_input": "[h_t; g; x_t * x_cand] (k x (2H+128))"},
        "fc_input_other_cues": "[h_t; g] (k x 2H)",
        "lstm": {"gate_order": "i,f,g,o", "bias": "b_ih + b_hh", "h0": 0, "c0": 0},
        "match_probability": "softmax(W_cls phi + b_cls)[1]",
        "models": {},
    }
    for c in "AMI":
        cfg["models"]["cue_%s.ctw" % c] = {"kind": "cue", "cue": c, "subnet": "lstm", "input_dim": cues.CUE_DIM[c]}
    for name, m in targets.items():
        cfg["models"][name + ".ctw"] = {"kind": "target", "cues": m.cues, "target": m.target, "subnet": m.subnet}
    cfg["default"] = "target_AMI.ctw"
    cfg_path = os.path.join(a.out, "config.json")
    if os.path.exists(cfg_path):  # keep models listed by an earlier / parallel run
        old = json.load(open(cfg_path)).get("models", {})
        cfg["models"] = dict(old, **cfg["models"])
        cfg["models"] = {k: v for k, v in cfg["models"].items() if os.path.exists(os.path.join(a.out, k))}
    json.dump(cfg, open(os.path.join(a.out, "config.json"), "w"), indent=1)
    write_golden(os.path.join(a.out, "golden"), sub, targets)
    metrics["total_time_s"] = round(time.time() - t_start, 1)
    json.dump(metrics, open(os.path.join(a.out, "metrics%s.json" % a.tag), "w"), indent=1, default=float)
    json.dump(hist_all, open(os.path.join(a.out if a.smoke else common.CACHE, "histories%s.json" % a.tag), "w"), default=float)
    if a.docs:
        plot_curves(hist_all, os.path.join(a.docs, "training_curves.png"))
    log("done in %.1fs" % (time.time() - t_start))


def golden_cases(seed=77):
    """Synthetic inputs (no real data): 3 cases of lengths 6, 3, 1."""
    rng = np.random.RandomState(seed)
    cases = []
    for L in (6, 3, 1):
        e = rng.randn(L + 1, 128).astype(np.float32)
        e /= np.linalg.norm(e, axis=1, keepdims=True)
        cases.append({"L": L, "vel": samples.vel_transform(rng.randn(L, 2) * 0.8).astype(np.float32),
                      "grid": (rng.rand(L, 49) < 0.12).astype(np.float32), "app": e[:L],
                      "cvel": samples.vel_transform(rng.randn(2) * 0.8).astype(np.float32),
                      "cgrid": (rng.rand(49) < 0.12).astype(np.float32), "capp": e[L]})
    return cases


@torch.no_grad()
def write_golden(d, sub, targets):
    cases = golden_cases()
    emb = torch.from_numpy(np.stack([c["app"][i] for c in cases for i in range(c["L"])] +
                                    [c["capp"] for c in cases]))
    # embedding rows: the history of case j, then the candidates at the end
    rows, off = [], 0
    for c in cases:
        rows.append(np.arange(off, off + c["L"])); off += c["L"]
    cand_rows = np.arange(off, off + len(cases))

    def batch_of(j):
        c = cases[j]
        L = c["L"]
        b = {"vel": np.zeros((1, samples.HIST, 2), np.float32), "grid": np.zeros((1, samples.HIST, 49), np.float32),
             "app": -np.ones((1, samples.HIST), np.int64), "cvel": c["cvel"][None], "cgrid": c["cgrid"][None],
             "capp": np.array([cand_rows[j]]), "L": np.array([L]), "label": np.array([0])}
        b["vel"][0, :L] = c["vel"]; b["grid"][0, :L] = c["grid"]; b["app"][0, :L] = rows[j]
        return train_cues.to_torch(b)

    def inputs(j):
        c = cases[j]
        p = "case%d." % j
        return [(p + "L", np.array([c["L"]], np.float32)), (p + "vel", c["vel"]), (p + "grid", c["grid"]),
                (p + "app", c["app"]), (p + "cvel", c["cvel"]), (p + "cgrid", c["cgrid"]), (p + "capp", c["capp"])]

    for cname, m in sub.items():
        m.eval()
        t = []
        for j in range(len(cases)):
            b = batch_of(j)
            x, cd = cues.cue_inputs(b, cname, emb)
            L = b["L"]
            phi, _ = m.phi(x, L, cd)
            logits = m.cls(phi[0, L[0] - 1])
            t += inputs(j)
            t += [("case%d.%s.phi" % (j, cname), phi[0, :L[0]].numpy()),
                  ("case%d.prob" % j, torch.softmax(logits, -1)[1:].numpy())]
        write_tensors(os.path.join(d, "cue_%s.ctw" % cname), t)
    for name, m in targets.items():
        m.eval()
        t = []
        for j in range(len(cases)):
            b = batch_of(j)
            out, phi, z = m(b, emb, return_phi=True)
            t += inputs(j)
            L = int(b["L"][0]) if m.subnet == "lstm" else 1
            off = 0
            for c in m.cues:
                t.append(("case%d.%s.phi" % (j, c), z[0, :L, off:off + 100].numpy())); off += 100
            t += [("case%d.O.phi" % j, phi[0].numpy()), ("case%d.prob" % j, torch.softmax(out[0], -1)[1:].numpy())]
        write_tensors(os.path.join(d, name + ".ctw"), t)


def plot_curves(h, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    c = h["cnn"]
    ax[0].plot([r["epoch"] for r in c], [r["loss"] for r in c], "b-", label="train loss (softmax+triplet)")
    ax0 = ax[0].twinx()
    ax0.plot([r["epoch"] for r in c], [r.get("mot_val_verif_auc", np.nan) for r in c], "r-", label="val verification AUC")
    ax[0].set_title("appearance CNN"); ax[0].set_xlabel("epoch"); ax[0].legend(loc="upper left")
    ax0.legend(loc="upper right")
    for k, v in h.items():
        if k == "cnn":
            continue
        ax[1].plot([r["epoch"] for r in v], [r["loss"] for r in v], label=k)
        ax[2].plot([r["epoch"] for r in v], [r.get("val_img_auc", np.nan) for r in v], label=k)
    ax[1].set_title("cue / target nets: train loss"); ax[1].set_xlabel("epoch"); ax[1].set_yscale("log")
    ax[2].set_title("pair AUC (%) on TUD-Campus + PETS09-S3MF1"); ax[2].set_xlabel("epoch")
    ax[1].legend(fontsize=6); ax[2].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=80)


if __name__ == "__main__":
    main()
