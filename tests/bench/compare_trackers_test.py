#!/usr/bin/python3
"""bench/compare_trackers.py end to end on the smallest input that exercises it: every tracker on one short
sequence with images (TUD-Campus) and one without (MOT17-10-DPM, where the score filter applies), into a
scratch --out whose old hand-written tail must survive.

    compare_trackers_test.py CUETRACK_BINARY SCRATCH_DIR
"""
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
from report_support import REPO, check, eval_json, run_report, scratch, table_row  # noqa: E402

sys.path.insert(0, os.path.join(REPO, "bench"))
import compare_trackers as ct  # noqa: E402

SEQS = ["TUD-Campus", "MOT17-10-DPM"]


def main():
    cuetrack, work = os.path.abspath(sys.argv[1]), scratch(sys.argv[2])
    data, out, keep, gen = run_report("compare_trackers.py", ct.MARKER, cuetrack, work, "comparison.md", SEQS,
                                      ["--seqs", ",".join(SEQS)])

    check(gen.startswith("# cuetrack against SORT, ByteTrack and OC-SORT"), "title: %r" % gen[:60])
    check("--seqs TUD-Campus,MOT17-10-DPM" in gen, "the report's command line does not name the subset it ran")
    check("TUD-Campus none (every box)" in gen and "MOT17-10-DPM score >= 0" in gen,
          "the report does not state the score filter of each sequence")
    for title in ["## Combined, TUD-Campus + MOT17-10-DPM", "## Combined, with images (TUD-Campus)",
                  "## Combined, MOT17-10-DPM (no images)", "### TUD-Campus", "### MOT17-10-DPM",
                  "## Where cuetrack wins and loses"]:
        check(title + "\n" in gen, "no section %r" % title)
    check("PETS09-S3MF1" not in gen.split("## Combined")[1], "a sequence that was not run is in the tables")

    # Every tracker has a row of figures in every table (3 combined + 2 per sequence).
    labels = [label for _, label in ct.REFERENCE + ct.SENSITIVITY] + ["cuetrack `%s`" % n for n in ct.CUETRACK_ROWS]
    for label in labels:
        rows = [line for line in gen.splitlines() if line.startswith("| " + label)]
        check(len(rows) == 5, "%d table rows for %r, want 5" % (len(rows), label))
        for line in rows:
            cells = [c.strip() for c in line.strip().strip("|").split("|")][1:]
            check(len(cells) == len(ct.COLS) and all(re.fullmatch(r"-?\d+(\.\d)?", c) for c in cells),
                  "row %r" % line)

    # Figures are the evaluator's: SORT's MOT17-10-DPM line equals `cuetrack eval` of its kept result file.
    m = eval_json(cuetrack, os.path.join(data, "mot", "MOT17-10-DPM", "gt", "gt.txt"),
                  os.path.join(keep, "sort", "MOT17-10-DPM.txt"))
    section = gen.split("### MOT17-10-DPM")[1]
    row = table_row(section, dict(ct.REFERENCE)["sort"])
    check(row[1:] == ct.cells(m), "SORT on MOT17-10-DPM: report %s, cuetrack eval %s" % (row[1:], ct.cells(m)))
    print("ok: %s" % out)


if __name__ == "__main__":
    main()
