#!/usr/bin/python3
"""Chooses the MDP tracker's association thresholds on the training sequences.

    bench/tune_tracker.py [BUILD_DIR] [--out docs/tracker-tuning.md] [--models models] [--rows r1,r2]
                          [--seqs s1,s2,...] [--key KEY=V1,V2,...]... [--cuetrack FILE] [--keep DIR]

Runs the product path (as bench/accuracy_report.py does) on the training
sequences that have ground truth, for each configuration of CONFIGS: the full
model (lifecycle mdp, similarity learned, cues A+M+I; without images the model
of M+I) and, so that the comparison is fair, `mdp_handcrafted` (the MDP with
the hand-crafted similarity) on the keys it shares or has in their place:
    BUILD_DIR/bin/cuetrack track SEQ --config CFG.yaml --out RES/CFG/SEQ.txt --threads 2 --quiet
    BUILD_DIR/bin/cuetrack eval --gt GT --res RES/CFG --json
and searches each configuration's keys one after the other (coordinate
descent from the values in the code, one sweep): for each key every value of
its list is tried with the others at their current best, and the value with
the highest combined IDF1 + MOTA of the training sequences is kept (ties: the
value listed first, the reference value). The validation sequences
(TUD-Campus, PETS09-S3MF1, MOT17-02 and MOT17-10 under any detector) are never
run.

The training sequences have no images (PETS09-S2L1 has images through
vtest.avi but no ground truth), so the thresholds are chosen with the
pixel-free model; docs/tracker-tuning.md says so. Re-run after new models
land: the full model's values go into the option structs' defaults
(pipeline/association/mdp_params.h, pipeline/scoring/learned_similarity.h) by
hand, the hand-crafted row's (where they differ from those) into
accuracy_report.HANDCRAFTED_TUNED, which the report's `mdp_handcrafted` row runs with, and into
the shipped config and default_product_config() while the default is that row.
KEY is a tracker key relative to `tracker:` (learned.min_prob, mdp.search_widths).

--rows, --seqs (a subset of the training sequences) and --key (the keys and values searched,
instead of the configuration's; --key alone searches the full model) run the same search on less;
CI runs one key with two values on one sequence into a scratch --out (tests/bench/). The report's
command line names them.
"""
import argparse
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import accuracy_report as ar  # noqa: E402

REPO = ar.REPO

# Training sequences with ground truth (docs/training.md's split; MOT17-09/11 have no gt here).
TRAIN = ["TUD-Stadtmitte", "MOT17-04-DPM", "MOT17-05-DPM", "MOT17-13-DPM"]

BASE = {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "AMI", "learned.variant": "lstm"}
BASE_HANDCRAFTED = {"lifecycle": "mdp", "similarity": "handcrafted"}  # the row without its tuned keys

# key -> values tried, the current default first (the reference).
KEYS = [
    ("mdp.camera_motion_min_targets", [4, 0, 1, 2, 3, 5]),
    ("learned.min_prob", [0.9, 0.6, 0.7, 0.8]),
    ("mdp.search_widths", [1.0, 2.0, 3.0]),
    ("mdp.search_growth", [0.0, 0.05, 0.1]),
    ("mdp.ambiguity_weight", [0.25, 0.0, 0.5]),
    ("mdp.max_unsupported_no_pixels", [2, 0, 1]),
    ("mdp.track_min_iou", [0.4, 0.3, 0.5]),
]
# The same MDP keys for the hand-crafted similarity, from the values its row runs with (the code's defaults and
# accuracy_report.HANDCRAFTED_TUNED), and its own gates in place of the learned p(match) floor (a hand-crafted
# pair is accepted when it passes them).
KEYS_HANDCRAFTED = [
    ("mdp.camera_motion_min_targets", [0, 1, 2, 3, 4, 5]),
    ("mdp.search_widths", [2.0, 1.0, 3.0]),
    ("mdp.search_growth", [0.0, 0.05, 0.1]),
    ("mdp.ambiguity_weight", [0.0, 0.25, 0.5]),
    ("mdp.max_unsupported_no_pixels", [2, 0, 1]),
    ("mdp.track_min_iou", [0.3, 0.4, 0.5]),
    ("handcrafted.gate_max_center_dist", [0.2, 0.3, 0.5]),
    ("handcrafted.gate_center_growth", [0.1, 0.05, 0.2]),
]
# name -> (the keys of the row in bench/accuracy_report.py, the keys searched)
CONFIGS = {"full": (BASE, KEYS), "mdp_handcrafted": (BASE_HANDCRAFTED, KEYS_HANDCRAFTED)}


def run_config(cuetrack, work, gt_root, models, name, keys, log, train=TRAIN):
    cfg = os.path.join(work, name + ".yaml")
    with open(cfg, "w") as f:
        f.write(ar.yaml_config(keys, False, models))
    res = os.path.join(work, name)
    os.makedirs(res, exist_ok=True)
    for seq in train:
        ar.run([cuetrack, "track", os.path.join(gt_root, seq), "--config", cfg, "--out", os.path.join(res, seq + ".txt"),
                "--threads", "2", "--quiet"], log)
    per, comb = ar.evaluate(cuetrack, ar.gt_folder(work, gt_root, train), res, log)
    return per, comb


def objective(m):
    return m["IDF1"] + m["MOTA"]


def parse_keys(args):
    keys = []
    for k in args:
        name, _, vals = k.partition("=")
        try:
            keys.append((name, [int(v) if v.lstrip("-").isdigit() else float(v) for v in vals.split(",")]))
        except ValueError:
            sys.exit("tune_tracker: --key %s: expected KEY=V1,V2,... with numbers" % k)
    return keys


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("build", nargs="?", default="build")
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "tracker-tuning.md"))
    ap.add_argument("--models", default=os.path.join(REPO, "models"))
    ap.add_argument("--keep", default="", help="keep configs and results in this folder")
    ap.add_argument("--rows", default="", help="comma-separated configurations of CONFIGS (default: all; with --key: full)")
    ap.add_argument("--seqs", default="", help="comma-separated subset of the training sequences (default: all)")
    ap.add_argument("--key", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="a key and the values to try, the first the reference (repeatable; default: the row's keys)")
    ap.add_argument("--cuetrack", default="", help="the cuetrack binary (default BUILD_DIR/bin/cuetrack)")
    a = ap.parse_args()
    cuetrack = ar.cuetrack_binary(a, "tune_tracker")
    train = a.seqs.split(",") if a.seqs else TRAIN
    unknown = [q for q in train if q not in TRAIN]
    if unknown:
        sys.exit("tune_tracker: --seqs: %s is not a training sequence (%s)" % (", ".join(unknown), ", ".join(TRAIN)))
    rows = a.rows.split(",") if a.rows else (["full"] if a.key else list(CONFIGS))
    bad = [r for r in rows if r not in CONFIGS]
    if bad:
        sys.exit("tune_tracker: --rows: unknown configuration %s (known: %s)" % (", ".join(bad), ", ".join(CONFIGS)))
    key_override = parse_keys(a.key) if a.key else None
    models = os.path.abspath(a.models)
    gt_root = os.path.join(ar.data_dir(), "mot")
    work = a.keep or tempfile.mkdtemp(prefix="cuetrack-tune-")
    os.makedirs(work, exist_ok=True)
    t0 = time.time()
    log = []
    runs = [0]
    results = []  # (row, best, tried, final per-seq, final combined)
    for row in rows:
        base, keys = CONFIGS[row]
        keys = key_override or keys
        best = {k: v[0] for k, v in keys}
        tried = []  # (key, value, combined metrics)
        cache = {}

        def evaluate(values):
            sig = tuple(sorted(values.items()))
            if sig not in cache:
                cfg_keys = dict(base)
                cfg_keys.update(values)
                name = "c%02d" % runs[0]
                runs[0] += 1
                cache[sig] = run_config(cuetrack, work, gt_root, models, name, cfg_keys, log, train)
            return cache[sig]

        for key, values in keys:
            scores = []
            for v in values:
                trial = dict(best)
                trial[key] = v
                per, comb = evaluate(trial)
                tried.append((key, v, comb))
                scores.append((objective(comb), -values.index(v), v))
                print("%-16s %-34s %-6s IDF1 %.1f MOTA %.1f" % (row, key, v, 100 * comb["IDF1"], 100 * comb["MOTA"]),
                      flush=True)
            best[key] = max(scores)[2]
            print("  -> %s = %s" % (key, best[key]), flush=True)
        final_per, final = evaluate(best)
        results.append((row, best, tried, final_per, final))
        print("%s chosen: %s" % (row, json.dumps(best)))
    elapsed = time.time() - t0
    write(a, models, results, elapsed, log, cuetrack, train)
    print("wrote %s in %.0f s" % (a.out, elapsed))


def write(a, models, results, elapsed, log, cuetrack, train):
    build = os.path.relpath(os.path.dirname(os.path.dirname(cuetrack)), REPO)
    args = build
    if os.path.abspath(models) != os.path.join(REPO, "models"):
        args += " --models %s" % os.path.relpath(models, REPO)
    if os.path.abspath(a.out) != os.path.join(REPO, "docs", "tracker-tuning.md"):
        args += " --out %s" % os.path.relpath(os.path.abspath(a.out), REPO)
    if a.rows:
        args += " --rows %s" % a.rows
    if a.seqs:
        args += " --seqs %s" % a.seqs
    for k in a.key:
        args += " --key %s" % k
    L = ["# Tracker thresholds chosen on the training sequences", ""]
    L.append("Generated by one command in %.0f s (%d `cuetrack track` runs, %d `cuetrack eval` runs, niced):"
             % (elapsed, sum(1 for c, _, _ in log if c[1] == "track"), sum(1 for c, _, _ in log if c[1] == "eval")))
    L.append("")
    L.append("    bench/tune_tracker.py %s" % args)
    L.append("")
    L.append("Configurations searched: %s. These sequences have no images, so the full model runs the pixel-free"
             " model `target_MI.ctw` (as it does on any source without pixels) and the hand-crafted similarity has"
             " no colour histograms; public detections with `detector.min_score: 0`."
             % "; ".join("`%s` (`%s`)" % (row, ", ".join("%s: %s" % kv for kv in CONFIGS[row][0].items()))
                         for row, _, _, _, _ in results))
    L.append("")
    L.append("**Sequences that chose every value below: %s** (training side of docs/training.md's split, the ones"
             " with ground truth). No validation sequence (TUD-Campus, PETS09-S3MF1, MOT17-02, MOT17-10) is run."
             % ", ".join(train))
    L.append("")
    L.append("Search: coordinate descent, one sweep per configuration, in the order of its table; each key's values"
             " are tried with the others at their best so far; kept: the highest combined IDF1 + MOTA (the"
             " evaluator's combination of the sequences); ties keep the first value listed (the reference value)."
             " Both configurations get the same MDP keys; the hand-crafted similarity's own gates stand in for the"
             " learned p(match) floor.")
    for row, best, tried, per, final in results:
        L.append("")
        L.append("## `%s`" % row)
        L.append("")
        L.append("| key | value | IDF1 | MOTA | HOTA | IDSW | FP | FN |")
        L.append("|---|---|---|---|---|---|---|---|")
        for key, v, c in tried:
            mark = "**" if best[key] == v else ""
            L.append("| `%s` | %s%s%s | %.1f | %.1f | %.1f | %d | %d | %d |"
                     % (key, mark, v, mark, 100 * c["IDF1"], 100 * c["MOTA"], 100 * c["HOTA"], c["IDSW"], c["FP"],
                        c["FN"]))
        L.append("")
        L.append("Chosen: %s." % ", ".join("`%s: %s`" % kv for kv in best.items()))
        L.append("")
        L.append("| training sequence | MOTA | IDF1 | HOTA | MT | ML | FP | FN | IDSW | Frag |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for seq in train:
            if seq in per:
                L.append("| %s | %s |" % (seq, ar.fmt(per[seq])))
        L.append("| **combined** | %s |" % ar.fmt(final, bold=True))
    L.append("")
    with open(a.out + ".tmp", "w") as f:
        f.write("\n".join(L))
    os.replace(a.out + ".tmp", a.out)


if __name__ == "__main__":
    main()
