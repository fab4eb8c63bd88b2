#!/usr/bin/env bash
# Latency on the live path: `cuetrack track vtest.avi` with the built-in
# detector and the full model (features {kind: cnn}, tracker {similarity:
# learned, lifecycle: mdp}), 2 threads, RUNS runs. Prints each run's Hz and
# its stage and total latencies (p50 / p95 / p99 ms: the time a frame spends
# in the stages, capture to output), and exits 1 when the median run's total
# p99 is over the goal (30 ms).
#   bench/live_latency.sh [BUILD_DIR] [RUNS] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
runs=${2:-3}
threads=${3:-2}
vtest=/usr/share/doc/opencv-doc/examples/data/vtest.avi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/full.yaml" <<'EOF'
detector: {kind: builtin}
features: {kind: cnn}
tracker: {similarity: learned, lifecycle: mdp}
EOF
for r in $(seq "$runs"); do
  "$build/bin/cuetrack" track "$vtest" --config "$tmp/full.yaml" --threads "$threads" --quiet \
    --out "$tmp/out.txt" --summary-json "$tmp/run-$r.json" > /dev/null
done

/usr/bin/python3 - "$tmp" "$runs" "$threads" <<'PY'
import json, statistics, sys
tmp, runs, threads = sys.argv[1], int(sys.argv[2]), sys.argv[3]
js = [json.load(open("%s/run-%d.json" % (tmp, r))) for r in range(1, runs + 1)]
stages = ["capture", "detection", "features", "scoring", "association", "output", "total"]
print("Built-in detector + full model, vtest.avi, %s threads; stage p50 / p95 / p99 ms" % threads)
print()
print("| run | frames | Hz | " + " | ".join(stages) + " |")
print("|---" * (len(stages) + 3) + "|")
for r, j in enumerate(js, 1):
    cells = ["%.2f / %.2f / %.2f" % (j["latency_ms"][s]["p50"], j["latency_ms"][s]["p95"], j["latency_ms"][s]["p99"])
             for s in stages]
    print("| %d | %d | %.1f | %s |" % (r, j["frames"], j["hz"], " | ".join(cells)))
p99 = statistics.median(j["latency_ms"]["total"]["p99"] for j in js)
print()
print("goal: median total p99 <= 30 ms: %.2f ms, %s" % (p99, "met" if p99 <= 30 else "NOT met"))
sys.exit(0 if p99 <= 30 else 1)
PY
