#!/usr/bin/python3
"""bench/active_policy_eval.py end to end on the smallest input that exercises it: the `mdp_handcrafted` row
on one sequence with images (TUD-Campus, also with the built-in detector) and one without (MOT17-10-DPM,
with and without the score filter), with and without the learned Active policy.

    active_policy_eval_test.py CUETRACK_BINARY SCRATCH_DIR
"""
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
from report_support import (PYTHON, REPO, check, eval_json, need_executable, need_sequences, run,  # noqa: E402
                            scratch)

SEQS = ["TUD-Campus", "MOT17-10-DPM"]


def main():
    cuetrack, work = os.path.abspath(sys.argv[1]), scratch(sys.argv[2])
    need_executable(cuetrack)
    data = need_sequences(SEQS)
    keep = os.path.join(work, "keep")
    out, _ = run([PYTHON, os.path.join(REPO, "bench", "active_policy_eval.py"), "--cuetrack", cuetrack, "--keep", keep,
                  "--seqs", ",".join(SEQS), "--rows", "mdp_handcrafted"], env={"CUETRACK_DATA": data})
    rows = [line for line in out.splitlines() if line.startswith("| ") and not line.startswith("| sequence")]
    # TUD-Campus x 2 policies (+ its combined line), MOT17-10-DPM x 2 policies x 2 filters (+ combined), built-in x 2 (+ combined)
    check(len(rows) == 2 * 2 + 4 * 2 + 2 * 2, "%d table rows:\n%s" % (len(rows), out))
    for line in rows:
        cells = [c.strip() for c in line.strip().strip("|").split("|")][4:]
        check(len(cells) == 6 and all(re.fullmatch(r"-?\d+(\.\d)?", c) for c in cells), "row %r" % line)

    def row(first, pol, filt):
        for line in rows:
            c = [x.strip() for x in line.strip().strip("|").split("|")]
            if c[0] == first and c[2] == pol and c[3] == filt:
                return c[4:]
        check(False, "no row %s / %s / %s in:\n%s" % (first, pol, filt, out))

    # Figures are the evaluator's: the MOT17-10-DPM line equals `cuetrack eval` of its kept result file.
    gt = os.path.join(data, "mot", "MOT17-10-DPM", "gt", "gt.txt")
    for pol in ["none", "auto"]:
        m = eval_json(cuetrack, gt, os.path.join(keep, "mdp_handcrafted-%s-filter" % pol, "MOT17-10-DPM.txt"))
        check(row("MOT17-10-DPM", pol, "score >= 0") == ["%.1f" % (100 * m["MOTA"]), "%.1f" % (100 * m["IDF1"]),
                                                          "%.1f" % (100 * m["HOTA"]), str(m["IDSW"]), str(m["FP"]),
                                                          str(m["FN"])], "MOT17-10-DPM %s row vs cuetrack eval" % pol)
    # The policy decides: on DPM boxes it rejects false alarms the consistency rule accepts.
    for filt in ["score >= 0", "none"]:
        fp_none, fp_auto = int(row("MOT17-10-DPM", "none", filt)[4]), int(row("MOT17-10-DPM", "auto", filt)[4])
        check(fp_auto < fp_none, "MOT17-10-DPM (filter %s): FP %d with the policy, %d without" % (filt, fp_auto, fp_none))
    # The configs say which policy ran, and the unfiltered one has no score floor.
    cfg = open(os.path.join(keep, "mdp_handcrafted-auto-nofilter-MOT17-10-DPM.yaml")).read()
    check("family: auto" in cfg and "min_score" not in cfg, "config:\n" + cfg)
    cfg = open(os.path.join(keep, "mdp_handcrafted-none-filter-MOT17-10-DPM.yaml")).read()
    check("family: none" in cfg and "min_score: 0" in cfg, "config:\n" + cfg)
    check(row("TUD-Campus, built-in detector", "auto", "-") is not None, "built-in detector rows")
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
