#!/usr/bin/python3
"""Turns scaling_bench's Google Benchmark JSON into docs/scaling.png.

    build/bin/scaling_bench --benchmark_out=/tmp/scaling.json --benchmark_out_format=json
    /usr/bin/python3 bench/plot_scaling.py /tmp/scaling.json [MORE.json ...] [--out docs/scaling.png]

(A last argument ending in .png is the output too.)

Left: CPU milliseconds per frame (features + tracker, one thread) against
detections per frame, for people:N/clutter:0 (targets grow with the
detections, solid) and people:50/clutter:K (50 people, more detections,
dashed). Right: the same runs against live targets at the end of the run.
Also prints a Markdown table of the runs.
"""
import argparse
import json
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    runs = []
    for b in json.load(open(path))["benchmarks"]:
        if b.get("run_type", "iteration") != "iteration":
            continue
        m = re.match(r"BM_(\w+)/people:(\d+)/clutter:(\d+)", b["name"])
        if not m:
            continue
        scale = {"ms": 1.0, "us": 1e-3, "ns": 1e-6, "s": 1e3}[b["time_unit"]]
        runs.append({
            "model": m.group(1), "people": int(m.group(2)), "clutter": int(m.group(3)),
            "ms": b["cpu_time"] * scale, "wall_ms": b["real_time"] * scale,
            "features_ms": b.get("features_ms", 0.0), "tracker_ms": b.get("tracker_ms", 0.0),
            "dets": b.get("dets", 0.0), "live": b.get("live", 0.0),
        })
    return runs


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("json", nargs="*", default=["/tmp/scaling.json"], help="scaling_bench JSON files (they merge)")
    ap.add_argument("--out", default="", help="the PNG to write (default docs/scaling.png)")
    a = ap.parse_args()
    args = list(a.json)
    out = a.out
    if args and args[-1].endswith(".png"):
        out = out or args[-1]
        args.pop()
    out = out or os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "scaling.png")
    if not args:
        sys.exit("plot_scaling: no JSON file given")
    for src in args:
        if not os.path.exists(src):
            sys.exit("plot_scaling: %s: no such file" % src)
    runs = [r for src in args for r in load(src)]  # several runs (e.g. one per --benchmark_filter) merge
    if not runs:
        sys.exit("plot_scaling: no BM_*/people:N/clutter:K runs in " + " ".join(args))
    colours = {"Baseline": "tab:blue", "FullModel": "tab:red", "FullModelB16": "tab:orange"}
    labels = {"Baseline": "baseline (histogram + SORT-like)", "FullModel": "full model (CNN + MDP + learned AMI)",
              "FullModelB16": "full model, CNN batch 16"}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for model in ["Baseline", "FullModel", "FullModelB16"]:
        rs = [r for r in runs if r["model"] == model]
        grow = sorted([r for r in rs if r["clutter"] == 0], key=lambda r: r["dets"])
        clut = sorted([r for r in rs if r["people"] == 50], key=lambda r: r["dets"])
        c = colours[model]
        for ax, key in [(axes[0], "dets"), (axes[1], "live")]:
            if grow:
                ax.plot([r[key] for r in grow], [r["ms"] for r in grow], "o-", color=c,
                        label=labels[model] + ": N people")
                ax.plot([r[key] for r in grow], [r["tracker_ms"] for r in grow], "o:", color=c, alpha=0.6,
                        label=labels[model] + ": tracker stage only")
            if len(clut) > 1:
                ax.plot([r[key] for r in clut], [r["ms"] for r in clut], "s--", color=c,
                        label=labels[model] + ": 50 people + clutter")
    axes[0].set_xlabel("detections per frame")
    axes[1].set_xlabel("live targets (tracker state) at the end of the run")
    for ax in axes:
        ax.set_ylabel("CPU ms per frame (features + tracker, 1 thread)")
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=7, loc="lower right")
    fig.suptitle("cuetrack: cost per frame vs detections and targets (bench/scaling_bench.cc)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("| model | people | clutter | dets/frame | live targets | ms/frame | features ms | tracker ms |")
    print("|---|---|---|---|---|---|---|---|")
    for r in sorted(runs, key=lambda r: (r["model"], r["clutter"] > 0, r["dets"])):
        print("| %s | %d | %d | %.0f | %.0f | %.3f | %.3f | %.3f |" % (
            r["model"], r["people"], r["clutter"], r["dets"], r["live"], r["ms"], r["features_ms"],
            r["tracker_ms"]))
    print("wrote", out, file=sys.stderr)


if __name__ == "__main__":
    main()
