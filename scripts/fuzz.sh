#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz, docs/fuzzing.md) with clang,
# ASan and UBSan into build-fuzz/, then runs each for a bounded time from a
# COPY of its committed corpus (the repository is never written). Fails on
# any crash, contract violation, leak, timeout or out-of-memory, printing the
# fuzzer's report; the input that did it is kept in build-fuzz/fuzz-artifacts/.
#   scripts/fuzz.sh                          # every target, 15 s each (CI)
#   scripts/fuzz.sh config_fuzz http_fuzz    # some targets
#   CUETRACK_FUZZ_SECONDS=300 scripts/fuzz.sh mot_format_fuzz
# Needs clang and libclang-rt-14-dev (scripts/setup.sh installs both).
set -euo pipefail
cd "$(dirname "$0")/.."

BUILD=${CUETRACK_FUZZ_BUILD:-build-fuzz}
SECONDS_EACH=${CUETRACK_FUZZ_SECONDS:-15}
ALL=(mot_format_fuzz seqinfo_fuzz config_fuzz messages_fuzz watch_fuzz track_server_fuzz http_fuzz native_cnn_fuzz snapshot_fuzz)
TARGETS=("${ALL[@]}")
(($#)) && TARGETS=("$@")

cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCUETRACK_FUZZ=ON -DCUETRACK_SANITIZE=address,undefined \
  -DCUETRACK_BUILD_TESTS=OFF -DCUETRACK_BUILD_BENCH=OFF -DCUETRACK_BUILD_TOOLS=OFF >/dev/null
cmake --build "$BUILD" -j"$(nproc)" --target "${TARGETS[@]}"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
work=$(mktemp -d /tmp/cuetrack-fuzz.XXXXXX)
trap 'rm -rf "$work"' EXIT
# Absolute paths: config_fuzz runs in a temporary directory of its own.
case $BUILD in /*) ;; *) BUILD="$PWD/$BUILD" ;; esac
artifacts="$BUILD/fuzz-artifacts"
mkdir -p "$artifacts"
failed=()
for t in "${TARGETS[@]}"; do
  mkdir -p "$work/$t"
  cp tests/fuzz/corpus/"$t"/* "$work/$t/"
  opts=(-max_total_time="$SECONDS_EACH" -timeout=5 -rss_limit_mb=2048 -max_len=8192
        -print_final_stats=1 -artifact_prefix="$artifacts/$t-")
  [ -f tests/fuzz/"$t".dict ] && opts+=(-dict="$PWD/tests/fuzz/$t.dict")
  start=$(date +%s)
  if nice "$BUILD/fuzz/$t" "${opts[@]}" "$work/$t" >"$work/$t.log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$t.log")
    echo "fuzz: $t ok (${runs:-?} inputs in $(( $(date +%s) - start )) s)"
  else
    echo "fuzz: $t FAILED; its report:"
    grep -v -E '^#[0-9]+' "$work/$t.log" | tail -60 || true
    failed+=("$t")
  fi
done
if ((${#failed[@]})); then
  echo "fuzz: failures in ${failed[*]}; inputs in $artifacts/ (add each as a regression test, docs/fuzzing.md)"
  exit 1
fi
echo "fuzz: all ${#TARGETS[@]} targets clean"
