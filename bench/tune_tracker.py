#!/usr/bin/python3
"""Chooses the MDP tracker's association thresholds on the training sequences.

    bench/tune_tracker.py [BUILD_DIR] [--out docs/tracker-tuning.md] [--models models]
                          [--seqs s1,s2,...] [--key KEY=V1,V2,...]... [--cuetrack FILE] [--keep DIR]

Runs the product path (as bench/accuracy_report.py does) for the full model
(lifecycle mdp, similarity learned, cues A+M+I; without images the model of
M+I) on the training sequences that have ground truth:
    BUILD_DIR/bin/cuetrack track SEQ --config CFG.yaml --out RES/CFG/SEQ.txt --threads 2 --quiet
    BUILD_DIR/bin/cuetrack eval --gt GT --res RES/CFG --json
and searches the keys of KEYS one after the other (coordinate descent from
the values in the code, one sweep): for each key every value of its list is
tried with the others at their current best, and the value with the highest
combined IDF1 + MOTA of the training sequences is kept (ties: the value
listed first, the reference value). The validation sequences (TUD-Campus,
PETS09-S3MF1, MOT17-02 and MOT17-10 under any detector) are never run.

The training sequences have no images (PETS09-S2L1 has images through
vtest.avi but no ground truth), so the thresholds are chosen with the
pixel-free model; docs/tracker-tuning.md says so. Re-run after new models
land: the chosen values go into the option structs' defaults
(pipeline/association/mdp_params.h, pipeline/scoring/learned_similarity.h) and config/cuetrackd.yaml by hand.
KEY is a tracker key relative to `tracker:` (learned.min_prob, mdp.search_widths).

--seqs (a subset of the training sequences) and --key (the keys and values searched,
instead of KEYS) run the same search on less; CI runs one key with two values on one
sequence into a scratch --out (tests/bench/). The report's command line names them.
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

# key -> values tried, the reference / current default first.
KEYS = [
    ("learned.min_prob", [0.6, 0.3, 0.5, 0.7, 0.8, 0.9]),
    ("mdp.search_widths", [3.0, 1.0, 2.0, 4.0]),
    ("mdp.search_growth", [0.0, 0.05, 0.1]),
    ("mdp.ambiguity_weight", [0.5, 0.0, 0.25, 0.75]),
]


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


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("build", nargs="?", default="build")
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "tracker-tuning.md"))
    ap.add_argument("--models", default=os.path.join(REPO, "models"))
    ap.add_argument("--keep", default="", help="keep configs and results in this folder")
    ap.add_argument("--seqs", default="", help="comma-separated subset of the training sequences (default: all)")
    ap.add_argument("--key", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="a key and the values to try, the first the reference (repeatable; default: KEYS)")
    ap.add_argument("--cuetrack", default="", help="the cuetrack binary (default BUILD_DIR/bin/cuetrack)")
    a = ap.parse_args()
    cuetrack = ar.cuetrack_binary(a, "tune_tracker")
    train = a.seqs.split(",") if a.seqs else TRAIN
    unknown = [q for q in train if q not in TRAIN]
    if unknown:
        sys.exit("tune_tracker: --seqs: %s is not a training sequence (%s)" % (", ".join(unknown), ", ".join(TRAIN)))
    keys = KEYS
    if a.key:
        keys = []
        for k in a.key:
            name, _, vals = k.partition("=")
            try:
                keys.append((name, [int(v) if v.lstrip("-").isdigit() else float(v) for v in vals.split(",")]))
            except ValueError:
                sys.exit("tune_tracker: --key %s: expected KEY=V1,V2,... with numbers" % k)
    models = os.path.abspath(a.models)
    gt_root = os.path.join(ar.data_dir(), "mot")
    work = a.keep or tempfile.mkdtemp(prefix="cuetrack-tune-")
    os.makedirs(work, exist_ok=True)
    t0 = time.time()
    log = []
    best = {k: v[0] for k, v in keys}
    tried = []  # (key, value, combined metrics, per-seq)
    cache = {}

    def evaluate(values):
        sig = tuple(sorted(values.items()))
        if sig not in cache:
            cfg_keys = dict(BASE)
            cfg_keys.update(values)
            name = "c%02d" % len(cache)
            cache[sig] = run_config(cuetrack, work, gt_root, models, name, cfg_keys, log, train)
        return cache[sig]

    for key, values in keys:
        scores = []
        for v in values:
            trial = dict(best)
            trial[key] = v
            per, comb = evaluate(trial)
            tried.append((key, v, dict(trial), comb))
            scores.append((objective(comb), -values.index(v), v))
            print("%-22s %-6s IDF1 %.1f MOTA %.1f" % (key, v, 100 * comb["IDF1"], 100 * comb["MOTA"]), flush=True)
        best[key] = max(scores)[2]
        print("  -> %s = %s" % (key, best[key]), flush=True)
    final_per, final = evaluate(best)
    elapsed = time.time() - t0
    write(a, models, best, tried, final_per, final, elapsed, log, cuetrack, train)
    print("chosen: %s" % json.dumps(best))
    print("wrote %s in %.0f s" % (a.out, elapsed))


def write(a, models, best, tried, per, final, elapsed, log, cuetrack, train):
    build = os.path.relpath(os.path.dirname(os.path.dirname(cuetrack)), REPO)
    args = build
    if os.path.abspath(models) != os.path.join(REPO, "models"):
        args += " --models %s" % os.path.relpath(models, REPO)
    if os.path.abspath(a.out) != os.path.join(REPO, "docs", "tracker-tuning.md"):
        args += " --out %s" % os.path.relpath(os.path.abspath(a.out), REPO)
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
    L.append("Configuration searched: the full model (`%s`); these sequences have no images, so every run"
             " uses the pixel-free model `target_MI.ctw` (as the full model does on any source without pixels),"
             " public detections with `detector.min_score: 0`." % ", ".join("%s: %s" % kv for kv in BASE.items()))
    L.append("")
    L.append("**Sequences that chose every value below: %s** (training side of docs/training.md's split, the ones"
             " with ground truth). No validation sequence (TUD-Campus, PETS09-S3MF1, MOT17-02, MOT17-10) is run."
             % ", ".join(train))
    L.append("")
    L.append("Search: coordinate descent, one sweep, in the order of the table; each key's values are tried with"
             " the others at their best so far; kept: the highest combined IDF1 + MOTA (the evaluator's"
             " combination of the sequences); ties keep the first value listed (the reference value).")
    L.append("")
    L.append("| key | value | IDF1 | MOTA | HOTA | IDSW | FP | FN |")
    L.append("|---|---|---|---|---|---|---|---|")
    for key, v, trial, c in tried:
        mark = "**" if best[key] == v else ""
        L.append("| `%s` | %s%s%s | %.1f | %.1f | %.1f | %d | %d | %d |"
                 % (key, mark, v, mark, 100 * c["IDF1"], 100 * c["MOTA"], 100 * c["HOTA"], c["IDSW"], c["FP"], c["FN"]))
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
