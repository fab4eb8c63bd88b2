#!/usr/bin/python3
"""training/report.py on the committed metrics files of both model sets, into a scratch --out: every model
of the metrics has its row, the cells are the JSON's figures, and a bad file is an error naming it.

    report_test.py SCRATCH_DIR
"""
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "support"))
from report_support import PYTHON, REPO, check, run, scratch, skip, table_row  # noqa: E402


def main():
    work = scratch(sys.argv[1])
    sets = [d for d in ["models", os.path.join("models", "cuenet-s2")]
            if os.path.exists(os.path.join(REPO, d, "metrics.json"))]
    if not sets:
        skip("no models/metrics.json (train the models: docs/training.md)")
    for d in sets:
        files = [os.path.join(REPO, d, f) for f in ["metrics.json", "metrics_ablations.json"]
                 if os.path.exists(os.path.join(REPO, d, f))]
        out = os.path.join(work, d.replace(os.sep, "_") + ".md")
        stdout, _ = run([PYTHON, "-m", "training.report"] + files + ["--out", out])
        check(stdout == "", "--out also printed to stdout: %r" % stdout[:200])
        text = open(out).read()
        pairs = {}
        for f in files:
            pairs.update(json.load(open(f)).get("pairs", {}))
        check(pairs, "%s: no pair figures" % files)
        for name, r in pairs.items():
            row = table_row(text, name)
            check(row is not None, "%s: no row for %s" % (out, name))
            want = []
            for s in ("TUD-Campus", "PETS09-S3MF1", "all_img", "runtime_img"):
                x = r.get(s)
                want += ["%.1f" % x["acc"], "%.1f" % x["auc"]] if x else ["-", "-"]
            check(row[1:] == want, "%s: %s: %s, want %s" % (out, name, row[1:], want))
        print("ok: %s (%d models)" % (out, len(pairs)))
    # A file that is not JSON is an error naming it.
    bad = os.path.join(work, "bad.json")
    open(bad, "w").write("{not json")
    r = subprocess.run([PYTHON, "-m", "training.report", bad], capture_output=True, text=True, cwd=REPO)
    check(r.returncode != 0 and bad in r.stderr and "Traceback" not in r.stderr,
          "bad JSON: exit %d, %r" % (r.returncode, r.stderr))


if __name__ == "__main__":
    main()
