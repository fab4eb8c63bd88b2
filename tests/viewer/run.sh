#!/usr/bin/env bash
# Browser test of the live viewer (docs/http.md).
#   tests/viewer/run.sh <viewer_test_server binary> <output dir>
# Installs playwright-core (pinned by package-lock.json) into <output dir>/node
# with `npm ci --prefer-offline` (from the npm cache when offline), starts the
# server, drives headless Debian chromium against it and writes
# <output dir>/viewer.png. Exit 0 pass, 1 fail, 77 skipped (no node, npm or
# chromium, or playwright-core cannot be installed).
set -u
server=${1:?usage: run.sh <viewer_test_server> <output dir>}
out=${2:?usage: run.sh <viewer_test_server> <output dir>}
here=$(cd "$(dirname "$0")" && pwd)

skip() { echo "SKIP: $*"; exit 77; }
command -v node >/dev/null 2>&1 || skip "node not found (apt-get install nodejs npm)"
command -v npm >/dev/null 2>&1 || skip "npm not found (apt-get install npm)"
export CHROMIUM=${CHROMIUM:-/usr/bin/chromium}
[ -x "$CHROMIUM" ] || skip "chromium not found at $CHROMIUM (apt-get install chromium)"
major=$(node -e 'process.stdout.write(process.versions.node.split(".")[0])')
[ "$major" -ge 18 ] 2>/dev/null || skip "node $major is too old (need >= 18)"
if [ ! -x "$server" ]; then echo "FAIL: $server is not built"; exit 1; fi

mkdir -p "$out/node" || exit 1
node_dir=$(cd "$out/node" && pwd)
if ! cmp -s "$here/package-lock.json" "$node_dir/package-lock.json" || [ ! -d "$node_dir/node_modules/playwright-core" ]; then
  cp "$here/package.json" "$here/package-lock.json" "$node_dir/" || exit 1
  (cd "$node_dir" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 timeout 300 npm ci --prefer-offline --no-audit --no-fund --loglevel=error) ||
    { rm -f "$node_dir/package-lock.json"; skip "npm ci could not install playwright-core"; }
fi

VIEWER_NODE_DIR="$node_dir" timeout 180 node "$here/viewer.test.mjs" "$server" "$out"
rc=$?
if [ $rc -eq 124 ]; then echo "FAIL: browser test timed out"; exit 1; fi
exit $rc
