#!/usr/bin/python3
"""bench/tune_tracker.py (docs/tracker-tuning.md) on its smallest input: one key with two values on one short
training sequence (TUD-Stadtmitte), into a scratch --out; the report checked against the kept runs.

    tune_tracker_test.py CUETRACK_BINARY SCRATCH_DIR
"""
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
from report_support import (PYTHON, REPO, check, eval_json, need_executable, need_sequences, run,  # noqa: E402
                            scratch, table_row)

sys.path.insert(0, os.path.join(REPO, "bench"))
import tune_tracker as tt  # noqa: E402

SEQ = "TUD-Stadtmitte"


def main():
    cuetrack, work = os.path.abspath(sys.argv[1]), scratch(sys.argv[2])
    need_executable(cuetrack)
    data = need_sequences([SEQ])
    key, values = tt.KEYS[0][0], tt.KEYS[0][1][:2]
    arg = "%s=%s" % (key, ",".join(str(v) for v in values))
    out = os.path.join(work, "tracker-tuning.md")
    keep = os.path.join(work, "keep")
    stdout, _ = run([PYTHON, os.path.join(REPO, "bench", "tune_tracker.py"), "--cuetrack", cuetrack, "--out", out,
                     "--keep", keep, "--seqs", SEQ, "--key", arg], env={"CUETRACK_DATA": data})
    text = open(out).read()
    check(text.startswith("# Tracker thresholds chosen on the training sequences\n"), "title: %r" % text[:60])
    check("--seqs %s --key %s" % (SEQ, arg) in text, "the report's command line does not name the subset it ran")
    check(not re.search(r"[Ii]ssue \d|load average|\d{4}-\d\d-\d\d \d\d:\d\d", text),
          "the report holds an issue number, a load average or a date")
    check("Sequences that chose every value below: %s**" % SEQ in text, "the report does not name the sequence")
    for v in tt.KEYS[1:]:
        check("`%s`" % v[0] not in text.split("Chosen:")[0], "key %s was not asked for" % v[0])
    rows = [line for line in text.splitlines() if line.startswith("| `%s` |" % key)]
    check(len(rows) == 2, "%d rows for %s, want 2:\n%s" % (len(rows), key, text))
    chosen = re.search(r"Chosen: `%s: ([^`]+)`" % key, text)
    check(chosen is not None, "no Chosen line")
    bold = [line for line in rows if "**" in line]
    check(len(bold) == 1 and ("**%s**" % chosen.group(1)) in bold[0], "the chosen value is not the one marked")
    # The values were tried in order: run c00 is the first (reference) value; its figures are the evaluator's.
    m = eval_json(cuetrack, os.path.join(data, "mot", SEQ, "gt", "gt.txt"), os.path.join(keep, "c00", SEQ + ".txt"))
    cells = [c.strip() for c in rows[0].strip().strip("|").split("|")]
    check(cells[2:4] == ["%.1f" % (100 * m["IDF1"]), "%.1f" % (100 * m["MOTA"])],
          "first value: report %s, cuetrack eval IDF1 %.1f MOTA %.1f" % (cells[2:4], 100 * m["IDF1"], 100 * m["MOTA"]))
    check(table_row(text, SEQ) is not None, "no per-sequence line for %s" % SEQ)
    print("ok: %s" % out)


if __name__ == "__main__":
    main()
