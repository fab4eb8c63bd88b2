#!/usr/bin/env bash
# The unit's hardening: systemd-analyze must rate it 2.0 or lower.
# Exit 77 (skipped) where systemd-analyze is absent.
set -euo pipefail
unit=$1
command -v systemd-analyze >/dev/null || { echo "skip: systemd-analyze not installed"; exit 77; }
out=$(systemd-analyze security --offline=true "$unit" 2>&1)
score=$(printf '%s\n' "$out" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
[ -n "$score" ] || { printf '%s\n' "$out"; echo "no exposure score found"; exit 1; }
echo "exposure level: $score"
awk -v s="$score" 'BEGIN { exit !(s <= 2.0) }' || { printf '%s\n' "$out" | grep '✗'; echo "exposure $score > 2.0"; exit 1; }
