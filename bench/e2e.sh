#!/usr/bin/env bash
# End-to-end benchmark: Hz and per-stage latency of `cuetrack track` on
# PETS09-S2L1 (vtest.avi with its public det.txt) and MOT17-04-DPM (no
# images), at 1 and 2 threads. Prints a Markdown table (docs/benchmarks.md
# holds the last one, with the machine it ran on).
#   bench/e2e.sh [BUILD_DIR] [REPEATS] [CONFIG]
# CONFIG (optional) is passed as --config. Without it `cuetrack track` runs
# the product's default (docs/config.md); the baseline is
#   features: {kind: histogram}
#   tracker: {lifecycle: baseline, similarity: handcrafted}
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
repeats=${2:-3}
config_args=()
if [ -n "${3:-}" ]; then config_args=(--config "$3"); fi
shared=${CUETRACK_SHARED_DIR:-../shared}
vtest=/usr/share/doc/opencv-doc/examples/data/vtest.avi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

declare -A inputs=(
  [PETS09-S2L1]="$vtest --det $shared/data/mot/PETS09-S2L1/det/det.txt"
  [MOT17-04-DPM]="$shared/data/mot/MOT17-04-DPM"
)
echo "| sequence | threads | frames | Hz (best of $repeats) | stage p50 / p95 / p99 ms: capture | detection | features | scoring | association | output | total |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for seq in PETS09-S2L1 MOT17-04-DPM; do
  for threads in 1 2; do
    best=""
    for r in $(seq "$repeats"); do
      # shellcheck disable=SC2086
      "$build/bin/cuetrack" track ${inputs[$seq]} --threads "$threads" "${config_args[@]}" --quiet \
        --out "$tmp/$seq.txt" --summary-json "$tmp/$seq-$threads-$r.json" > /dev/null
      hz=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['hz'])" "$tmp/$seq-$threads-$r.json")
      if [ -z "$best" ] || /usr/bin/python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) > float(sys.argv[2]) else 1)" "$hz" "$best"; then
        best=$hz; best_file="$tmp/$seq-$threads-$r.json"
      fi
    done
    /usr/bin/python3 - "$best_file" "$seq" "$threads" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
cells = []
for s in ["capture", "detection", "features", "scoring", "association", "output", "total"]:
    l = j["latency_ms"][s]
    cells.append("%.3f / %.3f / %.3f" % (l["p50"], l["p95"], l["p99"]))
print("| %s | %s | %d | %.1f | %s |" % (sys.argv[2], sys.argv[3], j["frames"], j["hz"], " | ".join(cells)))
PY
  done
done
