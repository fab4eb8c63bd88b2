"""Markdown tables of the figures in metrics*.json (pasted into docs/training.md).

    /usr/bin/python3 -m training.report models/metrics.json [models/metrics_ablations.json ...] [--out FILE]

Prints to stdout, or writes FILE with --out.
"""
import argparse
import contextlib
import json
import sys


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("metrics", nargs="+", help="metrics JSON files written by training.train_all")
    ap.add_argument("--out", default="", help="write the tables to this file instead of stdout")
    a = ap.parse_args(argv)
    m = {}
    for p in a.metrics:
        try:
            d = json.load(open(p))
        except OSError as e:
            sys.exit("training.report: %s: %s" % (p, e.strerror))
        except ValueError as e:
            sys.exit("training.report: %s: not JSON (%s)" % (p, e))
        if not isinstance(d, dict):
            sys.exit("training.report: %s: expected a JSON object" % p)
        for k, v in d.items():
            if k == "pairs":
                m.setdefault("pairs", {}).update(v)
            elif k not in m:
                m[k] = v
    if a.out:
        with open(a.out, "w") as f, contextlib.redirect_stdout(f):
            tables(m)
    else:
        tables(m)


def tables(m):
    pairs = m.get("pairs", {})
    print("| model | TUD-Campus acc | TUD-Campus AUC | PETS09-S3MF1 acc | PETS09-S3MF1 AUC | both acc | both AUC |"
          " run-time pairs acc | run-time pairs AUC |")
    print("|---|---|---|---|---|---|---|---|---|")
    order = ["cue_A", "cue_M", "cue_I", "target_A", "target_M", "target_I", "target_AM", "target_AI", "target_MI",
             "target_AMI", "target_AMI_fcO", "target_AMI_fcall"]
    for k in order + sorted(set(pairs) - set(order)):
        if k not in pairs:
            continue
        r = pairs[k]
        cells = []
        for s in ("TUD-Campus", "PETS09-S3MF1", "all_img", "runtime_img"):
            x = r.get(s)
            cells += ["%.1f" % x["acc"], "%.1f" % x["auc"]] if x else ["-", "-"]
        print("| %s | %s |" % (k, " | ".join(cells)))
    print()
    print("| cue alone | MOT17-02-DPM acc | MOT17-02-DPM AUC | MOT17-10-DPM acc | MOT17-10-DPM AUC | all 4 val seqs acc | AUC |")
    print("|---|---|---|---|---|---|---|")
    for k in ("cue_M", "cue_I"):
        if k not in pairs:
            continue
        r = pairs[k]
        cells = []
        for s in ("MOT17-02-DPM", "MOT17-10-DPM", "all_box"):
            x = r.get(s)
            cells += ["%.1f" % x["acc"], "%.1f" % x["auc"]] if x else ["-", "-"]
        print("| %s | %s |" % (k, " | ".join(cells)))
    print()
    for k in ("reid_cnn", "reid_colour_hist"):
        if k in m:
            r = m[k]
            print("| %s | %.1f | %.1f | %.1f | %.1f | %.1f | %s |" % (
                k, r["classic_r1"], r["classic_r5"], r["classic_r10"], r["np_r1"], r["np_map"],
                " / ".join("%.1f" % r[x] for x in ("prid_r1", "prid_r5", "prid_r10", "prid_r20", "prid_map") if x in r)))
    if "samples" in m:
        print()
        print("samples:", json.dumps(m["samples"]))
    for k in ("cnn_train", "cnn_macs", "cnn_params", "cnn_onnx_vs_torch_maxabs", "total_time_s"):
        if k in m:
            print(k, m[k])


if __name__ == "__main__":
    main(sys.argv[1:])
