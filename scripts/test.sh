#!/usr/bin/env bash
# Sets everything up and runs the whole test suite (CI runs exactly this).
set -euo pipefail
cd "$(dirname "$0")/.."
CUETRACK_WITH_TRAINING=1 CUETRACK_WITH_BROWSER=1 scripts/setup.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
# The libFuzzer targets, a bounded run each (docs/fuzzing.md).
scripts/fuzz.sh
# The C++ suite again under ASan+UBSan, then under ThreadSanitizer
# (docs/sanitizers.md); both run even when the first fails.
scripts/sanitizers.sh
