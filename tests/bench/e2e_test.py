#!/usr/bin/python3
"""bench/e2e.sh (the end-to-end table of docs/benchmarks.md) on its smallest input: one repeat, 30 frames of
each sequence (the baseline's config with source.max_frames), and the table it prints checked against the runs.

    e2e_test.py CUETRACK_BINARY SCRATCH_DIR
"""
import os
import re
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
from report_support import REPO, check, need_executable, need_sequences, run, scratch, skip  # noqa: E402

VTEST = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"
FRAMES = 30


def main():
    cuetrack, work = os.path.abspath(sys.argv[1]), scratch(sys.argv[2])
    need_executable(cuetrack)
    data = need_sequences(["MOT17-04-DPM"])
    if not os.path.isfile(os.path.join(data, "mot", "PETS09-S2L1", "det", "det.txt")):
        skip("no PETS09-S2L1 det.txt in %s/mot" % data)
    if not os.path.exists(VTEST):
        skip("%s is not installed (apt-get install opencv-doc)" % VTEST)
    cfg = os.path.join(work, "short.yaml")
    with open(cfg, "w") as f:
        f.write("source:\n  max_frames: %d\nfeatures:\n  kind: histogram\ntracker:\n  lifecycle: baseline\n"
                "  similarity: handcrafted\n" % FRAMES)  # the baseline, as docs/benchmarks.md's table
    build = os.path.dirname(os.path.dirname(cuetrack))
    out, _ = run(["bash", os.path.join(REPO, "bench", "e2e.sh"), build, "1", cfg],
                 env={"CUETRACK_SHARED_DIR": os.path.dirname(data)})
    rows = [line for line in out.splitlines() if re.match(r"\| (PETS09-S2L1|MOT17-04-DPM) \|", line)]
    check(out.startswith("| sequence | threads | frames | Hz (best of 1) |"), "header: %r" % out[:80])
    check(len(rows) == 4, "%d rows, want 4 (2 sequences x 1 and 2 threads):\n%s" % (len(rows), out))
    for line, (seq, threads) in zip(rows, [("PETS09-S2L1", "1"), ("PETS09-S2L1", "2"), ("MOT17-04-DPM", "1"),
                                           ("MOT17-04-DPM", "2")]):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        check(cells[:3] == [seq, threads, str(FRAMES)], "row %r" % line)
        check(float(cells[3]) > 0, "Hz in %r" % line)
        check(len(cells) == 11 and all(re.fullmatch(r"\d+\.\d{3} / \d+\.\d{3} / \d+\.\d{3}", c) for c in cells[4:]),
              "latency cells in %r" % line)
    print("ok")


if __name__ == "__main__":
    main()
