#!/usr/bin/python3
"""Accuracy report: every tracker configuration (the ROWS table) on the held-out sequences.

    bench/accuracy_report.py [BUILD_DIR] [--out docs/accuracy.md] [--models models] [--rows r1,r2,...]
                             [--seqs s1,s2,...] [--set KEY=VALUE]... [--speed-repeats N] [--speed-frames N]
                             [--keep DIR]

Runs the product path for every row and every held-out sequence:
    BUILD_DIR/bin/cuetrack track SEQ --config ROW-KIND.yaml --out RES/ROW/SEQ.txt --threads 2 --quiet
then scores each row's folder with
    BUILD_DIR/bin/cuetrack eval --gt DATA/mot --res RES/ROW --json
(per sequence, and combined as the evaluator combines: counts summed, scores
from the sums) and writes the Markdown report (default docs/accuracy.md).

Held-out sequences are the validation side of training's split
(docs/training.md, training/common.py): TUD-Campus and PETS09-S3MF1 with their
images, MOT17-02-DPM and MOT17-10-DPM without images (public detections with
detector.min_score 0, as docs/tracker.md). Data: CUETRACK_DATA, else
../shared/data beside the repository, else /work/shared/data.

Re-runnable: the configs are written from the ROWS table below; the models
are whatever models/ holds when the command runs (their hashes go into
the report). Exit code 1 when a run fails.

With --rows, --seqs and --speed-frames the same code runs on a subset (CI
runs one row on short sequences into a scratch --out, tests/bench/); the
report's command line then names the subset.
"""
import argparse
import hashlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SEQS_IMG = ["TUD-Campus", "PETS09-S3MF1"]
SEQS_BOX = ["MOT17-02-DPM", "MOT17-10-DPM"]

# The thresholds bench/tune_tracker.py chose for the MDP with the hand-crafted similarity on the training sequences
# (docs/tracker-tuning.md), where they differ from the code's defaults (the full model's choice). The shipped
# config holds them too while it runs that row.
HANDCRAFTED_TUNED = {"mdp.search_widths": 2.0, "mdp.ambiguity_weight": 0.0,
                     "mdp.track_min_iou": 0.3, "mdp.camera_motion_min_targets": 3}

# name, label, paper table, tracker keys, relative to `tracker:` and dotted by section ("learned.cues")
# (features kind cnn whenever the similarity is learned).
ROWS = [
    ("baseline", "Baseline (foundation): hand-crafted similarity, baseline lifecycle, colour histograms", "-",
     {"lifecycle": "baseline", "similarity": "handcrafted"}),
    ("mdp_handcrafted", "MDP lifecycle + hand-crafted similarity, colour histograms", "-",
     dict({"lifecycle": "mdp", "similarity": "handcrafted"}, **HANDCRAFTED_TUNED)),
    ("full", "**Full model**: MDP + CNN features + learned A+M+I (target LSTM)", "T2 / T3 'A+M+I'",
     {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "AMI", "learned.variant": "lstm"}),
    ("A", "MDP + learned A", "T3", {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "A"}),
    ("M", "MDP + learned M", "T3", {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "M"}),
    ("I", "MDP + learned I", "T3", {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "I"}),
    ("AM", "MDP + learned A+M", "T3", {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "AM"}),
    ("AI", "MDP + learned A+I", "T3", {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "AI"}),
    ("MI", "MDP + learned M+I", "T3", {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "MI"}),
    ("fcO", "MDP + learned A+M+I, FC instead of the target LSTM O", "T2 Exp 1",
     {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "AMI", "learned.variant": "fcO"}),
    ("fcall", "MDP + learned A+M+I, FC for all RNNs", "T2 Exp 2",
     {"lifecycle": "mdp", "similarity": "learned", "learned.cues": "AMI", "learned.variant": "fcall"}),
]

COLS = ["MOTA", "IDF1", "HOTA", "MT", "ML", "FP", "FN", "IDSW", "Frag"]


def data_dir():
    for d in [os.environ.get("CUETRACK_DATA", ""), os.path.join(REPO, "..", "shared", "data"), "/work/shared/data"]:
        if d and os.path.isdir(os.path.join(d, "mot")):
            return os.path.abspath(d)
    sys.exit("accuracy_report: no research data (CUETRACK_DATA, ../shared/data or /work/shared/data)")


def model_file(models, keys, pixels):
    """The model file a learned row uses on a sequence (as tracker.cc picks it), or None when none fits."""
    cues = keys.get("learned.cues", "AMI")
    suffix = "" if keys.get("learned.variant", "lstm") == "lstm" else "_" + keys["learned.variant"]
    if pixels or "A" not in cues:
        name = "target_%s%s.ctw" % (cues, suffix)
    else:
        rest = cues.replace("A", "")
        name = "target_%s%s.ctw" % (rest, suffix) if rest else None
    if name is None or not os.path.exists(os.path.join(models, name)):
        return None
    return name


def yaml_config(keys, pixels, models, max_frames=0):
    lines = ["# written by bench/accuracy_report.py"]
    if max_frames > 0:
        lines += ["source:", "  max_frames: %d" % max_frames]
    if not pixels:
        lines += ["detector:", "  min_score: 0"]
    if keys.get("similarity") == "learned":
        lines += ["features:", "  kind: cnn", "  model: %s/appearance_cnn_b1.onnx" % models]
        # The CNN's input size as the training run wrote it (models/config.json), if it says.
        try:
            _, h, w = json.load(open(os.path.join(models, "config.json")))["appearance_cnn"]["input"]
            lines += ["  input_width: %d" % w, "  input_height: %d" % h]
        except (OSError, KeyError, ValueError, TypeError):
            pass
    else:
        lines += ["features:", "  kind: histogram"]
    keys = dict(keys)
    if keys.get("similarity") == "learned":
        keys["learned.model_dir"] = models
    lines.append("tracker:")
    lines += nested_yaml(keys, "  ")
    return "\n".join(lines) + "\n"


def nested_yaml(keys, indent):
    """YAML lines of dotted keys ({"mdp.max_lost": 20} -> mdp:\n  max_lost: 20), in first-seen order."""
    tree = {}
    for k, v in keys.items():
        node = tree
        *parents, leaf = k.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = v

    def emit(node, pad):
        for k, v in node.items():
            if isinstance(v, dict):
                yield "%s%s:" % (pad, k)
                yield from emit(v, pad + "  ")
            else:
                yield "%s%s: %s" % (pad, k, v)
    return list(emit(tree, indent))


def run(cmd, log):
    t0 = time.time()
    r = subprocess.run(["nice", "-n", "10"] + cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log.append((cmd, time.time() - t0, r.returncode))
    if r.returncode != 0:
        raise RuntimeError("%s failed (%d): %s" % (" ".join(cmd), r.returncode, r.stderr.strip()[-2000:]))
    return r.stdout


def gt_folder(work, gt_root, seqs):
    """A folder of links to the ground truth of just these sequences."""
    d = os.path.join(work, "gt-" + "+".join(seqs))
    os.makedirs(d, exist_ok=True)
    for s in seqs:
        if not os.path.lexists(os.path.join(d, s)):
            os.symlink(os.path.join(gt_root, s), os.path.join(d, s))
    return d


def evaluate(cuetrack, gt_root, res_dir, log):
    j = json.loads(run([cuetrack, "eval", "--gt", gt_root, "--res", res_dir, "--json"], log))
    return {s["name"]: s["metrics"] for s in j["sequences"]}, j["combined"]


IDS = {}  # row -> seq -> (distinct ids, highest id) of its result file


def result_ids(path):
    """Distinct track ids in a MOTChallenge result file, and the highest one."""
    ids = set()
    with open(path) as f:
        for line in f:
            parts = line.split(",")
            if len(parts) > 1:
                ids.add(int(float(parts[1])))
    return len(ids), max(ids) if ids else 0


def fmt(m, bold=False):
    cells = ["%.1f" % (100 * m["MOTA"]), "%.1f" % (100 * m["IDF1"]), "%.1f" % (100 * m["HOTA"])]
    cells += [str(m[k]) for k in ["MT", "ML", "FP", "FN", "IDSW", "Frag"]]
    if bold:
        cells = ["**%s**" % c for c in cells]
    return " | ".join(cells)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("build", nargs="?", default="build")
    ap.add_argument("--out", default=os.path.join(REPO, "docs", "accuracy.md"))
    ap.add_argument("--models", default=os.path.join(REPO, "models"))
    ap.add_argument("--rows", default="", help="comma-separated subset of rows (default: all; with a subset,"
                    " give --out another file, or the report loses the other rows)")
    ap.add_argument("--seqs", default="", help="comma-separated subset of the held-out sequences (default: all four)")
    ap.add_argument("--speed-repeats", type=int, default=3, help="runs of the speed line (0: none)")
    ap.add_argument("--speed-frames", type=int, default=0, help="frames of each speed run (0: the whole video)")
    ap.add_argument("--keep", default="", help="keep configs and results in this folder")
    ap.add_argument("--cuetrack", default="", help="the cuetrack binary (default BUILD_DIR/bin/cuetrack)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a tracker key added to every row (repeatable; a measurement of one key, e.g."
                         " mdp.templates=10: give --out another file)")
    a = ap.parse_args()
    cuetrack = cuetrack_binary(a, "accuracy_report")
    extra = {}
    for kv in a.set:
        k, eq, v = kv.partition("=")
        if not eq or not k or not v:
            sys.exit("accuracy_report: --set %s: expected KEY=VALUE (a tracker key)" % kv)
        extra[k] = v
    models = os.path.abspath(a.models)
    data = data_dir()
    gt_root = os.path.join(data, "mot")
    rows = [(n, l, t, dict(k, **extra)) for (n, l, t, k) in ROWS if not a.rows or n in a.rows.split(",")]
    unknown = set(a.rows.split(",")) - {r[0] for r in ROWS} if a.rows else set()
    if unknown:
        sys.exit("accuracy_report: --rows: unknown row %s (known: %s)" % (", ".join(sorted(unknown)),
                                                                        ", ".join(r[0] for r in ROWS)))
    seqs = chosen_seqs(a.seqs, "accuracy_report")
    work = a.keep or tempfile.mkdtemp(prefix="cuetrack-acc-")
    os.makedirs(work, exist_ok=True)
    t_start = time.time()
    log = []
    results = {}  # row -> (per-seq metrics, combined all, combined images, missing seqs)
    for name, label, table, keys in rows:
        seq_ok = []
        missing = []
        for seq in seqs:
            pixels = seq in SEQS_IMG
            if keys.get("similarity") == "learned" and model_file(models, keys, pixels) is None:
                missing.append(seq)
                continue
            cfg = os.path.join(work, "%s-%s.yaml" % (name, "img" if pixels else "box"))
            with open(cfg, "w") as f:
                f.write(yaml_config(keys, pixels, models))
            for sub in ["all", "img"] if pixels else ["all"]:
                os.makedirs(os.path.join(work, name, sub), exist_ok=True)
            out = os.path.join(work, name, "all", seq + ".txt")
            run([cuetrack, "track", os.path.join(gt_root, seq), "--config", cfg, "--out", out, "--threads", "2",
                 "--quiet"], log)
            if pixels:
                link = os.path.join(work, name, "img", seq + ".txt")
                if os.path.lexists(link):
                    os.remove(link)
                os.symlink(out, link)
            seq_ok.append(seq)
            IDS.setdefault(name, {})[seq] = result_ids(out)
        # The evaluator scores every sequence of a gt root: one root per set of sequences run.
        per, comb_all = evaluate(cuetrack, gt_folder(work, gt_root, seq_ok), os.path.join(work, name, "all"),
                                 log) if seq_ok else ({}, None)
        comb_img = None
        img_ok = [s for s in seq_ok if s in SEQS_IMG]
        if img_ok:
            _, comb_img = evaluate(cuetrack, gt_folder(work, gt_root, img_ok), os.path.join(work, name, "img"), log)
        results[name] = (per, comb_all, comb_img, missing)
        print("%-16s %s" % (name, "done" if not missing else "done (no model for %s)" % ", ".join(missing)),
              flush=True)
    sp = speed(cuetrack, work, data, models, a.speed_repeats, a.speed_frames, log) if a.speed_repeats > 0 else None
    elapsed = time.time() - t_start
    write_report(a, rows, seqs, results, models, log, cuetrack, sp)
    print("wrote %s in %.0f s" % (a.out, elapsed))


VTEST = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"
STAGES = ["capture", "detection", "features", "scoring", "association", "output", "total"]


def cuetrack_binary(a, tool):
    """--cuetrack, else BUILD_DIR/bin/cuetrack; exits naming the file when it is not there."""
    cuetrack = os.path.abspath(a.cuetrack or os.path.join(a.build, "bin", "cuetrack"))
    if not os.access(cuetrack, os.X_OK):
        sys.exit("%s: %s not found (ninja -C %s cuetrack)" % (tool, cuetrack, a.build))
    return cuetrack


def chosen_seqs(arg, tool):
    """The held-out sequences named by --seqs (in the report's order), or all four."""
    every = SEQS_IMG + SEQS_BOX
    if not arg:
        return every
    names = arg.split(",")
    unknown = [n for n in names if n not in every]
    if unknown:
        sys.exit("%s: --seqs: unknown sequence %s (known: %s)" % (tool, ", ".join(unknown), ", ".join(every)))
    return [s for s in every if s in names]


def speed(cuetrack, work, data, models, repeats, frames, log):
    """The full model on PETS09-S2L1 (vtest.avi + its public det.txt), 2 threads: best of `repeats` runs."""
    det = os.path.join(data, "mot", "PETS09-S2L1", "det", "det.txt")
    if not os.path.exists(VTEST) or not os.path.exists(det):
        return None
    keys = dict(ROWS[[r[0] for r in ROWS].index("full")][3])
    cfg = os.path.join(work, "speed-full.yaml")
    with open(cfg, "w") as f:
        f.write(yaml_config(keys, True, models, frames))
    best = None
    for r in range(repeats):
        js = os.path.join(work, "speed-%d.json" % r)
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        run([cuetrack, "track", VTEST, "--det", det, "--config", cfg, "--out", os.path.join(work, "speed.txt"),
             "--threads", "2", "--quiet", "--summary-json", js], log)
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        j = json.load(open(js))
        # CPU seconds of the run (both threads): on a shared, loaded machine wall time measures the others too.
        j["cpu_s"] = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
        if best is None or j["hz"] > best["hz"]:
            best = j
    return best


def models_line(models):
    out = []
    for f in sorted(os.listdir(models)):
        if f.endswith(".ctw") or f.endswith(".onnx"):
            p = os.path.join(models, f)
            h = hashlib.sha256(open(p, "rb").read()).hexdigest()[:10]
            out.append("`%s` (%s)" % (f, h))
    return ", ".join(out)


def write_report(a, rows, seqs, results, models, log, cuetrack, sp):
    L = []
    build = os.path.relpath(os.path.dirname(os.path.dirname(cuetrack)), REPO)
    default_models = os.path.abspath(models) == os.path.join(REPO, "models")
    default_out = os.path.abspath(a.out) == os.path.join(REPO, "docs", "accuracy.md")
    args = build
    if not default_models:
        args += " --models %s" % os.path.relpath(models, REPO)
    if not default_out:
        args += " --out %s" % os.path.relpath(os.path.abspath(a.out), REPO)
    if a.rows:
        args += " --rows %s" % a.rows
    if a.seqs:
        args += " --seqs %s" % a.seqs
    for kv in a.set:
        args += " --set %s" % kv
    if a.speed_repeats != 3:
        args += " --speed-repeats %d" % a.speed_repeats
    if a.speed_frames:
        args += " --speed-frames %d" % a.speed_frames
    every = seqs == SEQS_IMG + SEQS_BOX
    scope = "all four" if every else "all run"
    if default_models:
        L.append("# Accuracy report")
    else:
        L.append("# Accuracy report, the model set `%s/`" % os.path.relpath(models, REPO))
        L.append("")
        L.append("The same report as [accuracy.md](accuracy.md) (analysis, tuning protocol and caveats are there)"
                 " on another model set, with `--models %s`." % os.path.relpath(models, REPO))
    L.append("")
    L.append("Generated by one command (%d `cuetrack track` runs and %d `cuetrack eval` runs):"
             % (sum(1 for c, _, _ in log if c[1] == "track"), sum(1 for c, _, _ in log if c[1] == "eval")))
    L.append("")
    L.append("    bench/accuracy_report.py %s" % args)
    L.append("")
    L.append("Every row runs the product path: `cuetrack track SEQ --config ROW.yaml --out RES/ROW/SEQ.txt"
             " --threads 2`, then `cuetrack eval --gt DATA/mot --res RES/ROW --json`. The configs are written by"
             " the script (its `ROWS` table; `--keep DIR` keeps them and the result files).")
    L.append("")
    L.append("**Sequences, all held out of training** (docs/training.md, split by sequence): TUD-Campus and"
             " PETS09-S3MF1 run with their images (optical flow in the MDP; colour-histogram or CNN features);"
             " MOT17-02-DPM and MOT17-10-DPM have no images: they run on their public detections with"
             " `detector.min_score: 0` (as docs/tracker.md), the MDP's Kalman prediction stands in for the"
             " flow, and **the learned rows use the model of their cues without A** (docs/learned-model.md,"
             " \"Without appearance\": A+M+I -> `target_MI.ctw`, A+M -> `target_M.ctw`, A+I -> `target_I.ctw`)."
             " A row whose cue set has no pixel-free model file in the model set is not run there, and its"
             " \"%s\" cells are then missing%s." % (scope, ": " + ", ".join(
                 "`%s`" % n for n, _, _, _ in rows if results[n][3]) if any(results[n][3] for n, _, _, _ in rows)
                 else " (none here)"))
    L.append("")
    # The share of the ground truth in the sequences without images, from the evaluator's own counts.
    gt = next((per for per, _, _, _ in results.values() if all(q in per for q in seqs)), {})
    box = sum(gt[q]["GT_boxes"] for q in seqs if q in SEQS_BOX and q in gt)
    share = 100.0 * box / max(1, sum(gt[q]["GT_boxes"] for q in seqs if q in gt))
    L.append("**Overall** = the evaluator's combination (`cuetrack eval` on the row's folder: counts summed,"
             " scores from the sums, HOTA per TrackEval's `combine_sequences`), never a mean of the per-sequence"
             " scores. The MOT17 sequences hold about %.0f %% of the ground-truth boxes, so \"%s\" is dominated"
             " by the pixel-less case; \"with images\" is TUD-Campus + PETS09-S3MF1 alone." % (share, scope))
    L.append("")
    L.append("Models: %s." % models_line(models))
    L.append("")
    L.append("## Overall")
    L.append("")
    L.append("| row | paper | with images: MOTA | IDF1 | HOTA | %s: MOTA | IDF1 | HOTA | MT | ML | FP | FN | IDSW | Frag |"
             % scope)
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, label, table, keys in rows:
        per, ca, ci, missing = results[name]
        img = "%.1f | %.1f | %.1f" % (100 * ci["MOTA"], 100 * ci["IDF1"], 100 * ci["HOTA"]) if ci else "- | - | -"
        if ca and not missing:
            al = fmt(ca, bold=(name == "full"))
        else:
            al = " | ".join(["-"] * 9)
        L.append("| %s (`%s`) | %s | %s | %s |" % (label, name, table, img, al))
    L.append("")
    if "baseline" in results and "full" in results:
        b, f = results["baseline"][1], results["full"][1]
        bi, fi = results["baseline"][2], results["full"][2]
        if b and f:
            verdict = "beats" if f["MOTA"] > b["MOTA"] and f["IDF1"] > b["IDF1"] else "does NOT beat"
            line = ("Full model vs baseline, %s: MOTA %.1f vs %.1f, IDF1 %.1f vs %.1f: the full model"
                    " %s the baseline on both." % ("all four sequences" if every else "the sequences run",
                                                   100 * f["MOTA"], 100 * b["MOTA"], 100 * f["IDF1"],
                                                   100 * b["IDF1"], verdict))
            if bi and fi:
                line += (" With images only: MOTA %.1f vs %.1f, IDF1 %.1f vs %.1f."
                         % (100 * fi["MOTA"], 100 * bi["MOTA"], 100 * fi["IDF1"], 100 * bi["IDF1"]))
            L.append(line)
            L.append("")
    if "mdp_handcrafted" in results and "full" in results:
        h, f = results["mdp_handcrafted"][1], results["full"][1]
        hi, fi = results["mdp_handcrafted"][2], results["full"][2]
        def d(x, y, k):  # the difference of the two figures as the table shows them
            return float("%.1f" % (100 * x[k])) - float("%.1f" % (100 * y[k]))
        if h and f:
            line = ("The learned similarity against the hand-crafted one, both under the MDP (`full` minus"
                    " `mdp_handcrafted`), %s: MOTA %+.1f, IDF1 %+.1f points." % (
                        "all four sequences" if every else "the sequences run", d(f, h, "MOTA"), d(f, h, "IDF1")))
            if hi and fi:
                line += " With images only: MOTA %+.1f, IDF1 %+.1f." % (d(fi, hi, "MOTA"), d(fi, hi, "IDF1"))
            L.append(line)
            L.append("")
    if sp:
        L.append("## Speed: the full model on PETS09-S2L1, 2 threads")
        L.append("")
        L.append("`vtest.avi` (768x576, %d frames) with its public `det.txt`, the `full` row's config (CNN on every"
                 " detection, MDP with optical flow, learned A+M+I), `--threads 2`, best of %d runs: **%.1f Hz** of wall time"
                 " (goal: >= 130 Hz); the run took %.1f s of CPU (both threads, start-up and model loading"
                 " included), i.e. %.1f frames per CPU second, which two otherwise idle cores can at best double."
                 % (sp["frames"], a.speed_repeats, sp["hz"], sp["cpu_s"], sp["frames"] / max(sp["cpu_s"], 1e-9)))
        L.append("")
        L.append("    cuetrack track %s --det DATA/mot/PETS09-S2L1/det/det.txt --config speed-full.yaml"
                 " --threads 2 --summary-json S.json" % VTEST)
        L.append("")
        L.append("| stage | p50 ms | p95 ms | p99 ms | mean ms |")
        L.append("|---|---|---|---|---|")
        for st in STAGES:
            l = sp["latency_ms"][st]
            L.append("| %s | %.3f | %.3f | %.3f | %.3f |" % (st, l["p50"], l["p95"], l["p99"], l["mean"]))
        L.append("")
    L.append("## Per row")
    L.append("")
    for name, label, table, keys in rows:
        per, ca, ci, missing = results[name]
        L.append("### %s (`%s`)" % (label.replace("**", ""), name))
        L.append("")
        L.append("Tracker keys: `%s`%s." % (", ".join("%s: %s" % kv for kv in keys.items()),
                                             "; features: cnn" if keys.get("similarity") == "learned"
                                             else "; features: histogram"))
        L.append("")
        L.append("| sequence | MOTA | IDF1 | HOTA | MT | ML | FP | FN | IDSW | Frag |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for seq in seqs:
            if seq in per:
                note = ""
                if keys.get("similarity") == "learned":
                    note = " (`%s`)" % model_file(models, keys, seq in SEQS_IMG)
                L.append("| %s%s | %s |" % (seq, note, fmt(per[seq])))
            else:
                L.append("| %s | not run: no pixel-free model file for this row | | | | | | | | |" % seq)
        if ci:
            L.append("| overall, with images | %s |" % fmt(ci))
        if ca and not missing:
            L.append("| **overall, %s** | %s |" % (scope, fmt(ca, bold=True)))
        L.append("")
        cells = ["%s %d / %d / %d" % (seq, IDS[name][seq][0], IDS[name][seq][1], per[seq]["GT_IDs"])
                 for seq in seqs if seq in per and seq in IDS.get(name, {}) and "GT_IDs" in per[seq]]
        if cells:
            L.append("Ids (distinct in the result file / highest / ground-truth people): %s." % ", ".join(cells))
            L.append("")
    # The hand-written part (analysis, tuning protocol, speed) lives after this marker and is kept.
    write_keeping_tail(a.out, L, MARKER)


MARKER = "<!-- end of generated part: everything below is kept by bench/accuracy_report.py -->"


def write_keeping_tail(path, lines, marker):
    """Writes the generated `lines` to `path` (atomically), then keeps whatever the old
    file had from `marker` on: the hand-written part below the generated one."""
    tail = ""
    if os.path.exists(path):
        old = open(path).read()
        k = old.find(marker)
        if k >= 0:
            tail = old[k:]
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
        f.write("\n" + (tail if tail else marker + "\n"))
    os.replace(path + ".tmp", path)

if __name__ == "__main__":
    main()
