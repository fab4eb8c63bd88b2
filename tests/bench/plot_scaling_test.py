#!/usr/bin/python3
"""bench/plot_scaling.py on the smallest real input: scaling_bench's JSON for the baseline at 10 and 50 people
(the growing curve) and 50 people with clutter (the clutter curve), a few iterations each, drawn into a
scratch --out.

    plot_scaling_test.py SCALING_BENCH_BINARY SCRATCH_DIR
"""
import importlib.util
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
from report_support import PYTHON, REPO, check, need_executable, run, scratch, skip, table_row  # noqa: E402


def main():
    bench, work = os.path.abspath(sys.argv[1]), scratch(sys.argv[2])
    need_executable(bench)
    if importlib.util.find_spec("matplotlib") is None:
        skip("matplotlib is not installed (apt-get install python3-matplotlib)")
    js = os.path.join(work, "scaling.json")
    png = os.path.join(work, "scaling.png")
    run([bench, "--benchmark_filter=BM_Baseline/people:(10|50)/clutter:(0|50)$", "--benchmark_min_time=0.01",
         "--benchmark_out=" + js, "--benchmark_out_format=json"])
    out, err = run([PYTHON, os.path.join(REPO, "bench", "plot_scaling.py"), js, "--out", png])
    check(open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n", "%s is not a PNG" % png)
    check(os.path.getsize(png) > 10000, "%s is too small to hold the two panels" % png)
    check("wrote " + png in err, "no 'wrote' line: %r" % err)
    check(table_row(out, "model") is not None, "no table header")
    rows = [line for line in out.splitlines() if line.startswith("| Baseline |")]
    check(len(rows) == 3, "%d table rows, want 3 (people 10 and 50, 50 with clutter 50):\n%s" % (len(rows), out))
    for people, clutter in [("10", "0"), ("50", "0"), ("50", "50")]:
        check(any(r.split("|")[2].strip() == people and r.split("|")[3].strip() == clutter for r in rows),
              "no row for people %s clutter %s" % (people, clutter))
    # A missing input is a clear error naming it, and nothing is drawn.
    missing = os.path.join(work, "missing.json")
    r = subprocess.run([PYTHON, os.path.join(REPO, "bench", "plot_scaling.py"), missing, "--out",
                        os.path.join(work, "x.png")], capture_output=True, text=True)
    check(r.returncode != 0 and missing in r.stderr and not os.path.exists(os.path.join(work, "x.png")),
          "a missing JSON file: exit %d, %r" % (r.returncode, r.stderr))
    print("ok: %s" % png)


if __name__ == "__main__":
    main()
