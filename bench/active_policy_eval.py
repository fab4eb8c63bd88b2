#!/usr/bin/python3
"""The MDP with and without its learned Active policy, on the held-out sequences.

    bench/active_policy_eval.py [BUILD_DIR] [--models models] [--keep DIR] [--cuetrack BIN]
                                [--seqs s1,s2,...] [--rows r1,r2]

For the cuetrack rows `mdp_handcrafted` and `full` of bench/accuracy_report.py (their configs, imported from
it), runs `cuetrack track SEQ --config ...` on TUD-Campus, PETS09-S3MF1, MOT17-02-DPM and MOT17-10-DPM twice:
with `detector.family: none` (no policy: Active targets are accepted by consistency alone) and with the
default `auto` (the family's policy of models/active/). On the MOT17 sequences it also runs both without the
report's `detector.min_score: 0` filter (every box of det.txt given to the tracker), and on the two sequences
with images it runs `mdp_handcrafted` on the built-in detector (source SEQ/img1, `detector.kind: builtin`),
whose family has no trained policy (auto falls back to `generic`). Scores every run with
`cuetrack eval --json` and prints one Markdown table: per sequence, and combined as the evaluator combines.
--seqs and --rows run a subset (CI runs one short sequence of each kind, tests/bench/).
"""
import argparse
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import accuracy_report as ar  # noqa: E402

ROWS = ["mdp_handcrafted", "full"]
POLICIES = ["none", "auto"]


def with_family(text, family, keep_filter=True):
    """A config of accuracy_report.yaml_config with detector.family set (and its min_score dropped if asked)."""
    lines = text.splitlines()
    if not keep_filter:
        lines = [ln for ln in lines if not ln.startswith("  min_score:")]
        if "detector:" in lines and (lines.index("detector:") + 1 == len(lines)
                                     or not lines[lines.index("detector:") + 1].startswith("  ")):
            lines.remove("detector:")
    if "detector:" in lines:
        lines.insert(lines.index("detector:") + 1, "  family: %s" % family)
    else:
        lines += ["detector:", "  family: %s" % family]
    return "\n".join(lines) + "\n"


def cells(m):
    return "%.1f | %.1f | %.1f | %d | %d | %d" % (100 * m["MOTA"], 100 * m["IDF1"], 100 * m["HOTA"], m["IDSW"],
                                                 m["FP"], m["FN"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("build", nargs="?", default="build")
    ap.add_argument("--models", default=os.path.join(ar.REPO, "models"))
    ap.add_argument("--keep", default="", help="keep configs and results in this folder")
    ap.add_argument("--cuetrack", default="", help="the cuetrack binary (default BUILD_DIR/bin/cuetrack)")
    ap.add_argument("--seqs", default="", help="comma-separated subset of the held-out sequences (default: all four)")
    ap.add_argument("--rows", default=",".join(ROWS), help="comma-separated cuetrack rows (default: %(default)s)")
    a = ap.parse_args()
    cuetrack = os.path.abspath(a.cuetrack or os.path.join(a.build, "bin", "cuetrack"))
    all_seqs = ar.SEQS_IMG + ar.SEQS_BOX
    chosen = a.seqs.split(",") if a.seqs else all_seqs
    for x in chosen:
        if x not in all_seqs:
            sys.exit("active_policy_eval: %s is not a held-out sequence (%s)" % (x, ", ".join(all_seqs)))
    seqs_img = [x for x in ar.SEQS_IMG if x in chosen]
    seqs_box = [x for x in ar.SEQS_BOX if x in chosen]
    row_names = a.rows.split(",")
    for r in row_names:
        if r not in ROWS:
            sys.exit("active_policy_eval: unknown row %s (%s)" % (r, ", ".join(ROWS)))
    if not os.access(cuetrack, os.X_OK):
        sys.exit("active_policy_eval: %s not found (ninja -C %s cuetrack)" % (cuetrack, a.build))
    models = os.path.abspath(a.models)
    gt_root = os.path.join(ar.data_dir(), "mot")
    work = a.keep or tempfile.mkdtemp(prefix="cuetrack-active-")
    rows = {r[0]: r for r in ar.ROWS}
    log = []
    runs = []  # (row, policy, filter label, sequences)
    for row in row_names:
        for pol in POLICIES:
            runs.append((row, pol, True, seqs_img + seqs_box))
        for pol in POLICIES if seqs_box else []:
            runs.append((row, pol, False, seqs_box))
    print("| sequence | row | Active policy | MOT17 score filter | MOTA | IDF1 | HOTA | IDSW | FP | FN |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for row, pol, keep, seqs in runs:
        name = "%s-%s-%s" % (row, pol, "filter" if keep else "nofilter")
        os.makedirs(os.path.join(work, name), exist_ok=True)
        for seq in seqs:
            pixels = seq in seqs_img
            cfg = os.path.join(work, "%s-%s.yaml" % (name, seq))
            with open(cfg, "w") as f:
                f.write(with_family(ar.yaml_config(rows[row][3], pixels, models), pol, keep))
            ar.run([cuetrack, "track", os.path.join(gt_root, seq), "--config", cfg, "--out",
                    os.path.join(work, name, seq + ".txt"), "--threads", "2", "--quiet"], log)
        per, comb = ar.evaluate(cuetrack, ar.gt_folder(work, gt_root, seqs), os.path.join(work, name), log)
        groups = [(label, g) for label, g in [("with images, combined", seqs_img), ("MOT17, combined", seqs_box)]
                  if g and (keep or g is seqs_box)]
        filt = ("score >= 0" if keep else "none")
        for seq in seqs:
            print("| %s | `%s` | %s | %s | %s |" % (seq, row, pol, filt if seq in seqs_box else "-", cells(per[seq])))
        for label, g in groups:
            _, c = ar.evaluate(cuetrack, ar.gt_folder(work, gt_root, g), os.path.join(work, name), log)
            print("| %s | `%s` | %s | %s | %s |" % (label, row, pol, filt if g is seqs_box else "-", cells(c)),
                  flush=True)
    for pol in POLICIES if seqs_img and "mdp_handcrafted" in row_names else []:
        name = "builtin-%s" % pol
        os.makedirs(os.path.join(work, name), exist_ok=True)
        for seq in seqs_img:
            cfg = os.path.join(work, "%s-%s.yaml" % (name, seq))
            with open(cfg, "w") as f:
                f.write(with_family(ar.yaml_config(rows["mdp_handcrafted"][3], True, models) +
                                    "detector:\n  kind: builtin\n", pol))
            ar.run([cuetrack, "track", os.path.join(gt_root, seq, "img1"), "--config", cfg, "--out",
                    os.path.join(work, name, seq + ".txt"), "--threads", "2", "--quiet"], log)
        per, comb = ar.evaluate(cuetrack, ar.gt_folder(work, gt_root, seqs_img), os.path.join(work, name), log)
        for seq in seqs_img:
            print("| %s, built-in detector | `mdp_handcrafted` | %s | - | %s |" % (seq, pol, cells(per[seq])))
        print("| with images, combined, built-in detector | `mdp_handcrafted` | %s | - | %s |" % (pol, cells(comb)),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
