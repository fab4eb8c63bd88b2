"""Shared by the tests of the report commands (tests/bench/*_test.py, tests/training/report_test.py).

Each test runs one command that writes a page of docs/ on the smallest input that exercises it, into a
scratch folder of the build tree, and checks what it wrote. Exit 0 = pass, 1 = fail, 77 = skipped (ctest
SKIP_RETURN_CODE) with the reason on stdout.
"""
import json
import os
import re
import shutil
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # tests/support/ -> repo
PYTHON = "/usr/bin/python3"
SKIP = 77


def skip(why):
    print("skipped: " + why)
    sys.exit(SKIP)


def fail(why):
    print("FAIL: " + why)
    sys.exit(1)


def check(cond, why):
    if not cond:
        fail(why)


def data_dir():
    """The research data as bench/accuracy_report.py finds it, or None."""
    for d in [os.environ.get("CUETRACK_DATA", ""), os.path.join(REPO, "..", "shared", "data"), "/work/shared/data"]:
        if d and os.path.isdir(os.path.join(d, "mot")):
            return os.path.abspath(d)
    return None


def need_sequences(names):
    """The data folder, after checking that every sequence in `names` is there (else the test is skipped)."""
    d = data_dir()
    if d is None:
        skip("no research data (CUETRACK_DATA, ../shared/data beside the repository, or /work/shared/data)")
    for n in names:
        if not os.path.isfile(os.path.join(d, "mot", n, "gt", "gt.txt")):
            skip("sequence %s is not in %s/mot" % (n, d))
    return d


def need_executable(path):
    if not os.access(path, os.X_OK):
        fail("%s is not built (cmake --build BUILD_DIR)" % path)


def scratch(path):
    """An empty scratch folder (removed and re-made: a previous run's files prove nothing)."""
    shutil.rmtree(path, ignore_errors=True)
    os.makedirs(path)
    return path


def run(cmd, env=None, timeout=570):
    """Runs cmd; fails the test (with its output) when it exits non-zero. Returns stdout.
    The timeout stays under ctest's 600 s for the report tests, so a slow run still shows its output."""
    t0 = time.time()
    e = dict(os.environ)
    e.update(env or {})
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=e, timeout=timeout,
                       cwd=REPO)
    print("%.1f s: %s" % (time.time() - t0, " ".join(cmd)))
    if r.returncode != 0:
        fail("exit %d: %s\nstdout:\n%s\nstderr:\n%s" % (r.returncode, " ".join(cmd), r.stdout, r.stderr))
    return r.stdout, r.stderr


def eval_json(cuetrack, gt, res):
    """`cuetrack eval --json` of one result file: the sequence's metrics."""
    out, _ = run([cuetrack, "eval", "--gt", gt, "--res", res, "--json"])
    return json.loads(out)["sequences"][0]["metrics"]


def table_row(text, first_cell):
    """The cells of the Markdown table row whose first cell is `first_cell`, or None."""
    for line in text.splitlines():
        if line.startswith("| "):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells[0] == first_cell:
                return cells
    return None


def with_tail(path, marker, tail):
    """Writes an old report whose hand-written part (after `marker`) is `tail`: the command must keep it."""
    with open(path, "w") as f:
        f.write("# an old generated part that must be replaced\n\nSTALE\n\n%s\n%s" % (marker, tail))


TAIL = "## Hand-written\n\nThis paragraph is kept.\n"


def run_report(script, marker, cuetrack, work, out_name, seqs, args):
    """Runs bench/`script` as the report tests do: on the research data holding `seqs` (else the test is
    skipped), with --cuetrack, --out WORK/`out_name` over an old report whose hand-written part (after
    `marker`) is TAIL, --keep WORK/keep, then `args`. Checks what every such report must do: the old generated
    part replaced, the tail kept, the marker once, no issue number, load average or date in what it generated.
    Returns (data folder, out path, keep folder, the generated part)."""
    need_executable(cuetrack)
    data = need_sequences(seqs)
    out = os.path.join(work, out_name)
    keep = os.path.join(work, "keep")
    with_tail(out, marker, TAIL)
    run([PYTHON, os.path.join(REPO, "bench", script), "--cuetrack", cuetrack, "--out", out, "--keep", keep] + args,
        env={"CUETRACK_DATA": data})
    text = open(out).read()
    gen, _, tail = text.partition(marker)
    check("STALE" not in text, "the old generated part was not replaced")
    check(tail.strip() == TAIL.strip(), "the hand-written tail was not kept: %r" % tail)
    check(text.count(marker) == 1, "marker not exactly once")
    check(not re.search(r"[Ii]ssue \d|load average|\d{4}-\d\d-\d\d \d\d:\d\d", gen),
          "the generated part holds an issue number, a load average or a date")
    return data, out, keep, gen
