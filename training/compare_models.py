"""Pair figures of two committed model sets on the same validation pairs (docs/training.md).

    /usr/bin/python3 -m training.compare_models OLD_DIR NEW_DIR [--models cue_M,cue_I,cue_A,target_AMI]

OLD_DIR / NEW_DIR hold a set's CTW1 files and appearance_cnn_b1.onnx (e.g. a checkout of an earlier
commit's models/, and models/). Each set embeds the validation crops with its own CNN (cv::dnn,
python3-opencv), then every model is scored on the pairs of train_all.py, built the same way (seed 999):
  "val" the earlier definition (gt boxes, other targets as negatives, gaps up to 10 frames),
  "run-time" the training definition (det.txt false alarms and duplicates, gaps up to 2 s),
on the image sequences (TUD-Campus, PETS09-S3MF1), where every crop exists; and
  "detector" samples.make_runtime_pairs (histories of detector boxes, seed 998): for a model without
  A on all four validation sequences, for a model with A on the image sequences with their crops.
"""
import argparse
import os

import numpy as np
import torch

from . import common, cues, data, samples, train_cues


def load_ctw(m, path):
    """Loads a CTW1 file into a cues.CueNet (prefix = its cue) or cues.TargetNet."""
    t = dict(common.read_tensors(path))

    def sub(prefix, net):
        with torch.no_grad():
            if net.subnet == "lstm":
                net.lstm.weight_ih_l0.copy_(torch.from_numpy(t[prefix + ".lstm.weight_ih"]))
                net.lstm.weight_hh_l0.copy_(torch.from_numpy(t[prefix + ".lstm.weight_hh"]))
                net.lstm.bias_ih_l0.copy_(torch.from_numpy(t[prefix + ".lstm.bias"]))
                net.lstm.bias_hh_l0.zero_()
            else:
                net.hist.weight.copy_(torch.from_numpy(t[prefix + ".hist.weight"]))
                net.hist.bias.copy_(torch.from_numpy(t[prefix + ".hist.bias"]))
            for n in ("cand", "fc", "cls"):
                getattr(net, n).weight.copy_(torch.from_numpy(t[prefix + ".%s.weight" % n]))
                getattr(net, n).bias.copy_(torch.from_numpy(t[prefix + ".%s.bias" % n]))
    if isinstance(m, cues.TargetNet):
        for c in m.cues:
            sub(c, m.sub[c])
        with torch.no_grad():
            if m.target == "lstm":
                m.lstm.weight_ih_l0.copy_(torch.from_numpy(t["O.lstm.weight_ih"]))
                m.lstm.weight_hh_l0.copy_(torch.from_numpy(t["O.lstm.weight_hh"]))
                m.lstm.bias_ih_l0.copy_(torch.from_numpy(t["O.lstm.bias"]))
                m.lstm.bias_hh_l0.zero_()
            else:
                m.fc_in.weight.copy_(torch.from_numpy(t["O.fc_in.weight"]))
                m.fc_in.bias.copy_(torch.from_numpy(t["O.fc_in.bias"]))
            for n in ("fc", "cls"):
                getattr(m, n).weight.copy_(torch.from_numpy(t["O.%s.weight" % n]))
                getattr(m, n).bias.copy_(torch.from_numpy(t["O.%s.bias" % n]))
    else:
        sub(m.cue, m)
    m.eval()
    return m


def cnn_embed(onnx_path, crops):
    import cv2
    cv2.setNumThreads(1)
    net = cv2.dnn.readNetFromONNX(onnx_path)
    out = []
    for c in crops:
        net.setInput(np.ascontiguousarray(c.transpose(2, 0, 1)[None].astype(np.float32)))
        out.append(net.forward()[0].copy())
    e = np.array(out)
    return e / np.sqrt((e * e).sum(1, keepdims=True) + 1e-12)


def val_pairs():
    """The validation pairs of train_all.py on the image sequences, with their crops."""
    parts, crop_index, off = [], {}, 0
    for s in common.VAL_SEQS_IMAGES:
        d = data.mot_seq_crops(s)
        crop_index[s] = {(int(f), int(i)): off + k for k, (f, i) in enumerate(zip(d["frame"], d["id"]))}
        parts.append(d["crops"]); off += len(d["id"])
    for s in common.VAL_SEQS_IMAGES:
        d = data.mot_seq_det_crops(s)
        crop_index[s].update({(int(f), samples.det_id(int(f), int(k))): off + j
                              for j, (f, k) in enumerate(zip(d["frame"], d["k"]))})
        parts.append(d["crops"]); off += len(d["frame"])
    vrng = np.random.RandomState(999)  # the same calls, in the same order, as train_all.py
    for s in common.VAL_SEQS_BOXES:
        samples.make_pairs(samples.SeqData(s), 2500, vrng, None, jitter=False, drop=0, max_gap=10, detector=False,
                           p_gap1=0.6)
    fn = lambda sd, tid, f, slot: sd.crop_index.get((f, tid), -1)  # noqa: E731
    val = {s: samples.make_pairs(samples.SeqData(s, crop_index[s]), 2500, vrng, fn, jitter=False, drop=0,
                                 max_gap=10, detector=False, p_gap1=0.6) for s in common.VAL_SEQS_IMAGES}
    rt = {s: samples.make_pairs(samples.SeqData(s, crop_index[s]), 2500, vrng, fn, jitter=False, drop=0)
          for s in common.VAL_SEQS_IMAGES}
    sets = {}
    for name, vset in (("val", val), ("run-time", rt)):
        for s, d in vset.items():
            ok = (d["capp"] >= 0) & np.array([(row[:L] >= 0).all() for row, L in zip(d["app"], d["L"])])
            vset[s] = {k: v[ok] for k, v in d.items()}
        sets[name] = train_cues.to_torch(samples.concat(list(vset.values())))
    drng = np.random.RandomState(998)  # as train_all.py
    sets["det_box"] = train_cues.to_torch(samples.concat([samples.make_runtime_pairs(samples.SeqData(s), 2500, drng)
                                                          for s in common.VAL_SEQS_BOXES]))
    sets["det_img"] = train_cues.to_torch(samples.concat([samples.make_runtime_pairs(
        samples.SeqData(s, crop_index[s]), 2500, drng, fn) for s in common.VAL_SEQS_IMAGES]))
    return np.concatenate(parts), sets


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--models", default="cue_M,cue_I,cue_A,target_AMI")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    crops, sets = val_pairs()
    print("| set | model | val acc | val AUC | run-time acc | run-time AUC | detector acc | detector AUC |")
    print("|---|---|---|---|---|---|---|---|")
    for d in a.dirs:
        emb = torch.from_numpy(cnn_embed(os.path.join(d, "appearance_cnn_b1.onnx"), crops).astype(np.float32))
        for name in a.models.split(","):
            path = os.path.join(d, name + ".ctw")
            if not os.path.exists(path):
                continue
            if name.startswith("cue_"):
                c = name[4]
                m, cue = cues.CueNet(cues.CUE_DIM[c], mult=(c in cues.MULT)), c
                m.cue = c
            else:
                cset, _, var = name[len("target_"):].partition("_")
                m = cues.TargetNet(cset, target="fc" if var else "lstm", subnet="fc" if var == "fcall" else "lstm")
                cue = None
            load_ctw(m, path)
            det = "det_img" if "A" in name[name.index("_") + 1:].split("_")[0] else "det_box"
            r = {k: train_cues.evaluate(m, cue, sets[k], emb) for k in ("val", "run-time", det)}
            print("| %s | %s | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |" % (
                d, name, r["val"]["acc"], r["val"]["auc"], r["run-time"]["acc"], r["run-time"]["auc"],
                r[det]["acc"], r[det]["auc"]), flush=True)


if __name__ == "__main__":
    main()
