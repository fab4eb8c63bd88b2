#!/usr/bin/env bash
# The full model's rate against the baseline's, measured in the same
# invocation (the machine is shared, so only the ratio of two runs made side
# by side means something): `cuetrack track` on PETS09-S2L1 (vtest.avi with
# its public det.txt), 2 threads, PAIRS pairs of runs in alternating order:
#   baseline:   features {kind: histogram}, tracker {similarity: handcrafted, lifecycle: baseline}
#   full model: features {kind: cnn} (the CNN on every detection),
#               tracker {similarity: learned, lifecycle: mdp} (A+M+I)
# Prints a Markdown table (each pair's Hz and ratio, then the medians and the
# full model's stage latencies of its median run) and exits 1 when the median
# ratio is under the goal (0.2: a fifth of the baseline's rate).
#   bench/full_model_rate.sh [BUILD_DIR] [PAIRS] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
pairs=${2:-5}
threads=${3:-2}
shared=${CUETRACK_SHARED_DIR:-../shared}
vtest=/usr/share/doc/opencv-doc/examples/data/vtest.avi
det=$shared/data/mot/PETS09-S2L1/det/det.txt
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/baseline.yaml" <<'EOF'
features: {kind: histogram}
tracker: {similarity: handcrafted, lifecycle: baseline}
EOF
cat > "$tmp/full.yaml" <<'EOF'
features: {kind: cnn}
tracker: {similarity: learned, lifecycle: mdp}
EOF

run() {  # run MODEL PAIR
  "$build/bin/cuetrack" track "$vtest" --det "$det" --config "$tmp/$1.yaml" --threads "$threads" --quiet \
    --out "$tmp/$1.txt" --summary-json "$tmp/$1-$2.json" > /dev/null
}
for p in $(seq "$pairs"); do
  if [ $((p % 2)) = 1 ]; then run baseline "$p"; run full "$p"; else run full "$p"; run baseline "$p"; fi
done

/usr/bin/python3 - "$tmp" "$pairs" "$threads" <<'PY'
import json, statistics, sys
tmp, pairs, threads = sys.argv[1], int(sys.argv[2]), sys.argv[3]
load = lambda m, p: json.load(open("%s/%s-%d.json" % (tmp, m, p)))
base = [load("baseline", p)["hz"] for p in range(1, pairs + 1)]
full = [load("full", p)["hz"] for p in range(1, pairs + 1)]
ratios = [f / b for f, b in zip(full, base)]
print("| pair | baseline Hz | full model Hz | ratio |")
print("|---|---|---|---|")
for p, (b, f, r) in enumerate(zip(base, full, ratios), 1):
    print("| %d | %.1f | %.1f | %.3f |" % (p, b, f, r))
med = statistics.median(ratios)
print("| **median** | **%.1f** | **%.1f** | **%.3f** |" % (statistics.median(base), statistics.median(full), med))
# the full model's run with the median rate
order = sorted(range(pairs), key=lambda i: full[i])
j = load("full", order[pairs // 2] + 1)
print()
print("Full model, %s threads, %d frames, %.1f Hz: stage p50 / p95 / p99 ms" % (threads, j["frames"], j["hz"]))
print()
print("| capture | detection | features | scoring | association | output | total |")
print("|---|---|---|---|---|---|---|")
cells = []
for s in ["capture", "detection", "features", "scoring", "association", "output", "total"]:
    l = j["latency_ms"][s]
    cells.append("%.2f / %.2f / %.2f" % (l["p50"], l["p95"], l["p99"]))
print("| " + " | ".join(cells) + " |")
print()
print("goal: median ratio >= 0.2: %s" % ("met" if med >= 0.2 else "NOT met"))
sys.exit(0 if med >= 0.2 else 1)
PY
