#!/usr/bin/env bash
# Sets everything up and runs the main job on the default feed: cuetrackd
# tracks people in vtest.avi (PETS09-S2L1) with the built-in detector and
# streams the tracks; `cuetrack watch` prints them, then the daemon prints
# its Hz and per-stage latency when the feed ends.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
config=config/cuetrackd.yaml
port=$(grep -E '^\s*port:' "$config" | head -1 | awk '{print $2}')
build/bin/cuetrackd --config "$config" --wait-for-clients 1 &
daemon=$!
trap 'kill $daemon 2>/dev/null || true' EXIT
for _ in $(seq 50); do
  build/bin/cuetrack watch "127.0.0.1:${port}" && break
  sleep 0.2
done
wait $daemon
