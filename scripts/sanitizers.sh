#!/usr/bin/env bash
# Builds the project with sanitizers and runs the C++ test suite in each
# build (docs/sanitizers.md). CI runs it from scripts/test.sh after the
# normal suite.
#   scripts/sanitizers.sh             # AddressSanitizer+UBSan, then ThreadSanitizer
#   scripts/sanitizers.sh asan        # one of them: asan | tsan
#   scripts/sanitizers.sh tsan -R mqtt   # extra arguments go to ctest
# build-asan/ and build-tsan/ hold the builds (no benchmarks, no tools).
# Tests labelled not_cxx (the Python training smoke, the Chromium viewer
# test, systemd-analyze security) exercise no C++ of ours and are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."

which=all
case "${1:-}" in asan|tsan|all) which=$1; shift ;; esac
supp="$PWD/tests/sanitizers"

# Runtime options: every finding is fatal and fails the test that hit it.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:strict_init_order=1:check_initialization_order=1:detect_stack_use_after_return=1:abort_on_error=0"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:history_size=5:suppressions=$supp/tsan.supp"

suite() {  # suite NAME SANITIZERS [ctest args...]
  local name=$1 sanitize=$2
  shift 2
  local dir="build-$name" t0=$SECONDS
  echo "sanitizers: $name ($sanitize) in $dir"
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCUETRACK_SANITIZE="$sanitize" -DCUETRACK_BUILD_BENCH=OFF -DCUETRACK_BUILD_TOOLS=OFF >/dev/null || return 1
  cmake --build "$dir" -j"$(nproc)" || return 1
  local t1=$SECONDS rc=0
  ctest --test-dir "$dir" --output-on-failure -j"$(nproc)" -LE not_cxx "$@" || rc=1
  echo "sanitizers: $name took $((t1 - t0)) s to build, $((SECONDS - t1)) s to test"
  return $rc
}

# Both run even when the first fails, so one CI run shows every finding.
failed=()
[ "$which" = tsan ] || suite asan address,undefined "$@" || failed+=(asan)
# Under TSan, OpenCV's own parallel_for_ (uninstrumented libopencv_* on
# oneTBB, handing buffers between its threads unseen by TSan) runs serially,
# so TSan checks our threads: pipeline stages, our parallel_for bodies, the
# servers. OpenCV applies the variable only through cv::setNumThreads(-1),
# which a TSan build calls at start-up (pipeline/tsan_opencv.cc). ASan
# (above) and the normal suite keep OpenCV's threads.
[ "$which" = asan ] || OPENCV_FOR_THREADS_NUM=1 suite tsan thread "$@" || failed+=(tsan)
if ((${#failed[@]})); then
  echo "sanitizers: FAILED under ${failed[*]}" >&2
  exit 1
fi
