#!/usr/bin/python3
"""bench/accuracy_report.py end to end on the smallest input that exercises it: the baseline, the MDP with
the hand-crafted similarity and the full model on one short sequence with images (TUD-Campus) and one without (MOT17-10-DPM), a speed line of one
30-frame run, into a scratch --out whose old hand-written tail must survive.

    accuracy_report_test.py CUETRACK_BINARY SCRATCH_DIR
"""
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
from report_support import PYTHON, REPO, check, eval_json, run, run_report, scratch, table_row  # noqa: E402

sys.path.insert(0, os.path.join(REPO, "bench"))
import accuracy_report as ar  # noqa: E402

SEQS = ["TUD-Campus", "MOT17-10-DPM"]


def main():
    cuetrack, work = os.path.abspath(sys.argv[1]), scratch(sys.argv[2])
    data, out, keep, gen = run_report(
        "accuracy_report.py", ar.MARKER, cuetrack, work, "accuracy.md", SEQS,
        ["--rows", "baseline,mdp_handcrafted,full", "--seqs", ",".join(SEQS), "--speed-repeats", "1",
         "--speed-frames", "30"])

    check(gen.startswith("# Accuracy report\n"), "title: %r" % gen[:60])
    check("--rows baseline,mdp_handcrafted,full --seqs TUD-Campus,MOT17-10-DPM --speed-repeats 1 --speed-frames 30"
          in gen,
          "the report's command line does not name the subset it ran")
    check("PETS09-S3MF1" not in gen.split("## Per row")[1], "a sequence that was not run is in the per-row tables")
    check("cells are then missing (none here)." in gen, "rows not run without images: the report names some")


    # The overall table has every row with figures in every cell.
    overall = {}
    for name in ["baseline", "mdp_handcrafted", "full"]:
        label = [r[1] for r in ar.ROWS if r[0] == name][0]
        row = table_row(gen, "%s (`%s`)" % (label, name))
        check(row is not None, "no overall row for %s" % name)
        check(all(re.fullmatch(r"\**-?\d+(\.\d)?\**", c) for c in row[2:]), "overall row %s: %s" % (name, row))
        overall[name] = [float(c.strip("*")) for c in row[2:8]]  # with images MOTA, IDF1, HOTA; all run the same

    # The two generated comparisons quote the table.
    f, b, h = overall["full"], overall["baseline"], overall["mdp_handcrafted"]
    want = ("Full model vs baseline, the sequences run: MOTA %.1f vs %.1f, IDF1 %.1f vs %.1f" % (f[3], b[3], f[4], b[4]))
    check(want in gen, "no line %r" % want)
    want = ("(`full` minus `mdp_handcrafted`), the sequences run: MOTA %+.1f, IDF1 %+.1f points. With images only:"
            " MOTA %+.1f, IDF1 %+.1f." % (f[3] - h[3], f[4] - h[4], f[0] - h[0], f[1] - h[1]))
    check(want in gen, "no line %r" % want)

    # Figures are the evaluator's: the per-row TUD-Campus line equals `cuetrack eval` of the kept result file.
    m = eval_json(cuetrack, os.path.join(data, "mot", "TUD-Campus", "gt", "gt.txt"),
                  os.path.join(keep, "baseline", "all", "TUD-Campus.txt"))
    base = gen.split("### ")[1]
    row = table_row(base, "TUD-Campus")
    check(row is not None, "no TUD-Campus line in the baseline's table")
    want = ["%.1f" % (100 * m["MOTA"]), "%.1f" % (100 * m["IDF1"]), "%.1f" % (100 * m["HOTA"])] + \
        [str(m[k]) for k in ["MT", "ML", "FP", "FN", "IDSW", "Frag"]]
    check(row[1:] == want, "baseline TUD-Campus: report %s, cuetrack eval %s" % (row[1:], want))
    # The MOT17 share of the ground truth, from the evaluator's box counts.
    m17 = eval_json(cuetrack, os.path.join(data, "mot", "MOT17-10-DPM", "gt", "gt.txt"),
                    os.path.join(keep, "baseline", "all", "MOT17-10-DPM.txt"))
    want = "hold about %.0f %% of the ground-truth boxes" % (100.0 * m17["GT_boxes"] / (m17["GT_boxes"] + m["GT_boxes"]))
    check(want in gen, "no %r" % want)
    full = [s for s in gen.split("### ") if "(`full`)" in s.split("\n")[0]][0]
    check("MOT17-10-DPM (`target_MI.ctw`)" in full, "the full model's MOT17 line does not name the pixel-free model")

    # The speed line ran the 30 frames asked for (skipped by the script when vtest.avi or its det.txt is absent).
    if os.path.exists(ar.VTEST) and os.path.exists(os.path.join(data, "mot", "PETS09-S2L1", "det", "det.txt")):
        check("(768x576, 30 frames)" in gen, "speed line: not 30 frames")
        for st in ar.STAGES:
            check(table_row(gen, st) is not None, "speed table: no %s row" % st)
    # --set adds a tracker key to every row and the command line names it; a malformed one is refused.
    out2 = os.path.join(work, "accuracy-set.md")
    run([PYTHON, os.path.join(REPO, "bench", "accuracy_report.py"), "--cuetrack", cuetrack, "--out", out2,
         "--keep", os.path.join(work, "keep-set"), "--rows", "mdp_handcrafted", "--seqs", "MOT17-10-DPM",
         "--speed-repeats", "0", "--set", "mdp.templates=10"], env={"CUETRACK_DATA": data})
    gen2 = open(out2).read()
    check("--set mdp.templates=10" in gen2, "the report's command line does not name --set")
    check("mdp.templates: 10" in gen2, "the row's tracker keys do not show the key set")
    bad = subprocess.run([PYTHON, os.path.join(REPO, "bench", "accuracy_report.py"), "--cuetrack", cuetrack,
                          "--out", out2, "--set", "mdp_templates"], capture_output=True, text=True)
    check(bad.returncode != 0 and "--set mdp_templates: expected KEY=VALUE" in bad.stderr,
          "a malformed --set: %d %r" % (bad.returncode, bad.stderr))
    print("ok: %s" % out)


if __name__ == "__main__":
    main()
