#!/usr/bin/python3
"""cuetrack against the trackers people use today (SORT, ByteTrack, OC-SORT) on the same detections.

    bench/compare_trackers.py [BUILD_DIR] [--out docs/comparison.md] [--models models] [--keep DIR]
                              [--seqs s1,s2,...]

On the held-out sequences of bench/accuracy_report.py (TUD-Campus, PETS09-S3MF1, MOT17-02-DPM,
MOT17-10-DPM) it runs
  - cuetrack's rows `baseline`, `mdp_handcrafted` and `full`, with the configs accuracy_report.py
    writes (imported from it: its ROWS and yaml_config), through `cuetrack track SEQ --config ...`;
  - the reference trackers of bench/reference_trackers/ (run.py sort|bytetrack|ocsort), on the SAME
    det.txt with the SAME score filter: the `detector.min_score` of the config accuracy_report.py
    writes for that sequence (none with images; 0 on the MOT17 sequences), read from that config;
and scores every tracker's folder with `cuetrack eval --gt ... --res ... --json` (per sequence and
combined as the evaluator combines). Writes the Markdown report (default docs/comparison.md); the
hand-written part after the report's marker is kept. No figure in the report is typed in by hand.
--seqs runs a subset (CI runs two short sequences into a scratch --out, tests/bench/).
"""
import argparse
import os
import re
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import accuracy_report as ar  # noqa: E402

sys.path.insert(0, os.path.join(HERE, "reference_trackers"))
import common as ref_common  # noqa: E402

REPO = ar.REPO
SEQS = ar.SEQS_IMG + ar.SEQS_BOX
CUETRACK_ROWS = ["baseline", "mdp_handcrafted", "full"]
SHORT = {"sort": "SORT", "bytetrack": "ByteTrack", "ocsort": "OC-SORT", "bytetrack-cdf": "ByteTrack (score CDF)",
         "ocsort-cdf": "OC-SORT (score CDF)"}
REFERENCE = [("sort", "SORT (Bewley et al. 2016)"), ("bytetrack", "ByteTrack (Zhang et al. 2022)"),
             ("ocsort", "OC-SORT (Cao et al. 2023)")]
# Sensitivity check, not the comparison's rule: the scores mapped to their per-sequence CDF
# (reference_trackers/common.py). SORT reads no score, so only the two thresholded trackers get this row.
SENSITIVITY = [("bytetrack-cdf", "ByteTrack, scores mapped to their per-sequence CDF (sensitivity check)"),
               ("ocsort-cdf", "OC-SORT, scores mapped to their per-sequence CDF (sensitivity check)")]
COLS = ["MOTA", "IDF1", "HOTA", "IDSW", "FP", "FN"]
MARKER = "<!-- end of generated part: everything below is kept by bench/compare_trackers.py -->"


def seqinfo(path):
    d = {}
    for line in open(os.path.join(path, "seqinfo.ini")):
        if "=" in line:
            k, v = line.strip().split("=", 1)
            d[k.strip()] = v.strip()
    return int(d["seqLength"]), float(d.get("frameRate", 30))


def min_score_of(cfg_text):
    """detector.min_score in a config written by accuracy_report.yaml_config, or None (keep every box)."""
    m = re.search(r"^detector:\n(?:  .*\n)*?  min_score: *(\S+)", cfg_text, re.M)
    return float(m.group(1)) if m else None


def cells(m):
    return ["%.1f" % (100 * m["MOTA"]), "%.1f" % (100 * m["IDF1"]), "%.1f" % (100 * m["HOTA"]),
            str(m["IDSW"]), str(m["FP"]), str(m["FN"])]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("build", nargs="?", default="build")
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "comparison.md"))
    ap.add_argument("--models", default=os.path.join(REPO, "models"))
    ap.add_argument("--keep", default="", help="keep configs, filtered det files and results in this folder")
    ap.add_argument("--seqs", default="", help="comma-separated subset of the held-out sequences (default: all four)")
    ap.add_argument("--cuetrack", default="", help="the cuetrack binary (default BUILD_DIR/bin/cuetrack)")
    a = ap.parse_args()
    cuetrack = a.cuetrack = ar.cuetrack_binary(a, "compare_trackers")
    seqs = ar.chosen_seqs(a.seqs, "compare_trackers")
    models = os.path.abspath(a.models)
    data = ar.data_dir()
    gt_root = os.path.join(data, "mot")
    work = a.keep or tempfile.mkdtemp(prefix="cuetrack-cmp-")
    os.makedirs(work, exist_ok=True)
    t0 = time.time()
    log = []
    rows = {r[0]: r for r in ar.ROWS}
    trackers = ([(n, "cuetrack `%s`: %s" % (n, rows[n][1].replace("**", ""))) for n in CUETRACK_ROWS] + REFERENCE
                + SENSITIVITY)
    filters = {}
    rules = {}  # the score rule the reference trackers' main rows get per sequence (raw | one)
    for seq in seqs:
        pixels = seq in ar.SEQS_IMG
        for name in CUETRACK_ROWS:
            keys = rows[name][3]
            if keys.get("similarity") == "learned" and ar.model_file(models, keys, pixels) is None:
                sys.exit("compare_trackers: no model file for row %s on %s" % (name, seq))
            text = ar.yaml_config(keys, pixels, models)
            ms = min_score_of(text)
            if filters.setdefault(seq, ms) != ms:
                sys.exit("compare_trackers: the cuetrack rows filter %s's detections differently" % seq)
            cfg = os.path.join(work, "%s-%s.yaml" % (name, "img" if pixels else "box"))
            with open(cfg, "w") as f:
                f.write(text)
            os.makedirs(os.path.join(work, name), exist_ok=True)
            ar.run([cuetrack, "track", os.path.join(gt_root, seq), "--config", cfg, "--out",
                    os.path.join(work, name, seq + ".txt"), "--threads", "2", "--quiet"], log)
        n, fps = seqinfo(os.path.join(gt_root, seq))
        for name, _ in REFERENCE + SENSITIVITY:
            os.makedirs(os.path.join(work, name), exist_ok=True)
            cmd = ["/usr/bin/python3", os.path.join(HERE, "reference_trackers", "run.py"), name.split("-")[0],
                   "--det", os.path.join(gt_root, seq, "det", "det.txt"), "--out",
                   os.path.join(work, name, seq + ".txt"), "--frames", str(n)]
            if filters[seq] is not None:
                cmd += ["--min-score", repr(filters[seq])]
            rules[seq] = ref_common.scores_by_rule(ref_common.read_dets(
                os.path.join(gt_root, seq, "det", "det.txt"), -float("inf") if filters[seq] is None else filters[seq]),
                "auto")[1]
            if name.endswith("-cdf"):
                cmd += ["--scores", "cdf"]
            ar.run(cmd, log)
        print("%-14s done" % seq, flush=True)
    # Combined scopes: every sequence run, those with images, those without (when the run has both kinds).
    img = [s for s in seqs if s in ar.SEQS_IMG]
    box = [s for s in seqs if s in ar.SEQS_BOX]
    scopes = [(1, "all four" if seqs == SEQS else "all run",
               "Combined, all four sequences" if seqs == SEQS else "Combined, " + " + ".join(seqs), seqs)]
    if img and box:
        scopes += [(2, "with images", "Combined, with images (%s)" % " + ".join(img), img),
                   (3, "MOT17, no images", "Combined, %s (no images)" % " + ".join(box), box)]
    res = {}
    for name, _ in trackers:
        per, comb = ar.evaluate(cuetrack, ar.gt_folder(work, gt_root, seqs), os.path.join(work, name), log)
        combs = {1: comb}
        for idx, _, _, ss in scopes[1:]:
            # A scope of one sequence combines to that sequence's own figures (counts summed over one).
            combs[idx] = per[ss[0]] if len(ss) == 1 else ar.evaluate(
                cuetrack, ar.gt_folder(work, gt_root, ss), os.path.join(work, name), log)[1]
        res[name] = (per, combs[1], combs.get(2), combs.get(3))
    write_report(a, seqs, scopes, trackers, res, filters, rules, log)
    print("wrote %s in %.0f s" % (a.out, time.time() - t0))


def verdict(scopes, res, refs):
    """Where each cuetrack row wins and loses against each of `refs`, on the combined MOTA, IDF1, HOTA."""
    L = []
    for c in CUETRACK_ROWS:
        for idx, scope, _, _ in scopes:
            won, lost = [], []
            for r in refs:
                for k in ["MOTA", "IDF1", "HOTA"]:
                    d = 100 * (res[c][idx][k] - res[r][idx][k])
                    (won if d > 0 else lost).append("%s %s %+.1f" % (SHORT[r], k, d))
            L.append("- `%s`, %s: ahead on %d of %d; %s." % (
                c, scope, len(won), len(won) + len(lost),
                "behind or level on: " + ", ".join(lost) if lost else "behind on none"))
    return L


def seq_losses(seqs, res, c, refs):
    """Per sequence, the (reference, score) pairs where cuetrack row c is behind or level."""
    L = []
    for seq in seqs:
        lost = []
        for r in refs:
            for k in ["MOTA", "IDF1", "HOTA"]:
                d = 100 * (res[c][0][seq][k] - res[r][0][seq][k])
                if d <= 0:
                    lost.append("%s %s %+.1f" % (SHORT[r], k, d))
        L.append("- %s: %s." % (seq, "behind or level on: " + ", ".join(lost) if lost else "ahead on every score"))
    return L


def write_report(a, seqs, scopes, trackers, res, filters, rules, log):
    args = os.path.relpath(os.path.dirname(os.path.dirname(a.cuetrack)), REPO)
    if os.path.abspath(a.models) != os.path.join(REPO, "models"):
        args += " --models %s" % os.path.relpath(os.path.abspath(a.models), REPO)
    if os.path.abspath(a.out) != os.path.join(REPO, "docs", "comparison.md"):
        args += " --out %s" % os.path.relpath(os.path.abspath(a.out), REPO)
    if a.seqs:
        args += " --seqs %s" % a.seqs
    L = ["# cuetrack against SORT, ByteTrack and OC-SORT on the same detections", ""]
    L.append("Generated by one command (%d `cuetrack track` runs, %d reference-tracker runs and %d"
             " `cuetrack eval` runs):" % (sum(1 for c, _, _ in log if c[1] == "track"),
                                          sum(1 for c, _, _ in log if c[0] == "/usr/bin/python3"),
                                          sum(1 for c, _, _ in log if c[1] == "eval")))
    L += ["", "    bench/compare_trackers.py %s" % args, ""]
    L.append("Sequences: the held-out ones of [accuracy.md](accuracy.md) (never used in training). Every tracker"
             " gets the sequence's public `det/det.txt` with the same score filter, the `detector.min_score` of"
             " the cuetrack config `bench/accuracy_report.py` writes: %s. cuetrack's rows run exactly as in"
             " accuracy.md (images and optical flow on TUD-Campus and PETS09-S3MF1; none on MOT17); the reference"
             " trackers use boxes and scores only. Their parameters are the published defaults"
             " of their official MOT evaluations (see \"Reference trackers\" below), nothing tuned. Detection scores given to ByteTrack and OC-SORT: %s."
             % ("; ".join("%s %s" % (s, "none (every box)" if v is None else "score >= %g" % v)
                          for s, v in filters.items()),
                "; ".join("%s %s" % (s, "raw (probabilities)" if r == "raw" else "1 for every box (not probabilities)")
                          for s, r in rules.items())))
    L.append("")
    L.append("Scores: `cuetrack eval --gt GT --res RES --json` ([evaluator.md](evaluator.md)); combined = the"
             " evaluator's combination (counts summed, HOTA per TrackEval), not a mean. The MOT17 sequences hold"
             " most of the ground truth, so \"all four\" is dominated by them.")
    L.append("")
    for idx, _, title, _ in scopes:
        L += ["## " + title, "", "| tracker | " + " | ".join(COLS) + " |", "|---" * (len(COLS) + 1) + "|"]
        for n, label in trackers:
            L.append("| %s | %s |" % (label, " | ".join(cells(res[n][idx]))))
        L.append("")
    L += ["## Per sequence", ""]
    for seq in seqs:
        L += ["### " + seq, "", "| tracker | " + " | ".join(COLS) + " |", "|---" * (len(COLS) + 1) + "|"]
        for n, label in trackers:
            L.append("| %s | %s |" % (label, " | ".join(cells(res[n][0][seq]))))
        L.append("")
    L += ["## Where cuetrack wins and loses", "",
          "Differences in points (cuetrack row minus reference tracker; written out where cuetrack is behind or"
          " level) of the combined MOTA, IDF1 and HOTA, against the reference trackers under the comparison's rule"
          " (raw scores where they are probabilities, else every box scores 1):", ""]
    L += verdict(scopes, res, [n for n, _ in REFERENCE])
    L += ["", "The same against the sensitivity rows (ByteTrack and OC-SORT on the per-sequence score CDF):", ""]
    L += verdict(scopes, res, [n for n, _ in SENSITIVITY])
    L += ["", "Per sequence, the full model (`full`) against all five reference rows:", ""]
    L += seq_losses(seqs, res, "full", [n for n, _ in REFERENCE + SENSITIVITY])
    L.append("")
    L.append("Per sequence, the best tracker on each score:")
    L.append("")
    for seq in seqs:
        best = []
        for k in ["MOTA", "IDF1", "HOTA"]:
            n = max(trackers, key=lambda t: res[t[0]][0][seq][k])[0]
            best.append("%s `%s` (%.1f)" % (k, n, 100 * res[n][0][seq][k]))
        L.append("- %s: %s." % (seq, ", ".join(best)))
    L.append("")
    ar.write_keeping_tail(a.out, L, MARKER)


if __name__ == "__main__":
    main()
