#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang in build-fuzz and runs each for
# a bounded time from its committed seed corpus; prints the table of RELIABILITY.md.
#
#   bash tools/fuzz/run.sh                 configure + build build-fuzz, run every fuzzer
#   bash tools/fuzz/run.sh NAME...         the same, only the fuzzers named
#   bash tools/fuzz/run.sh --run-only BUILD NAME   run one already built fuzzer (CTest)
#
# Environment: DELTA_FUZZ_SECONDS (default 20) per fuzzer, DELTA_FUZZ_BUILD (default
# build-fuzz), DELTA_JOBS (default 2).
# Each run: -max_total_time, -timeout=10 (a hang), -rss_limit_mb=2048, leaks detected
# (ASan's LeakSanitizer), UBSan without recovery. New inputs go to BUILD/fuzz/corpus/NAME,
# never into the committed seeds; a crash leaves its input in BUILD/fuzz/artifacts/NAME/.
# Results: BUILD/fuzz/results.tsv (name, runs, cov, ft, corpus, seconds, status).
# Exit status 1 if any fuzzer found something.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SECS=${DELTA_FUZZ_SECONDS:-20}
JOBS=${DELTA_JOBS:-2}

# run_one BUILD NAME: runs BUILD/tests/fuzz/fuzz_NAME, appends a line to results.tsv.
run_one() {
  local build=$1 name=$2
  local bin=$build/tests/fuzz/fuzz_$name
  local seeds=$ROOT/tests/fuzz/corpus/$name
  local work=$build/fuzz/corpus/$name art=$build/fuzz/artifacts/$name log=$build/fuzz/logs/$name.log
  [ -x "$bin" ] || { echo "fuzz: $bin not built" >&2; return 1; }
  [ -d "$seeds" ] || { echo "fuzz: no seed corpus $seeds" >&2; return 1; }
  rm -rf "$work" "$art"
  mkdir -p "$work" "$art" "$(dirname "$log")"
  local rc=0 t0 t1
  t0=$(date +%s)
  # LeakSanitizer runs at exit and on each input libFuzzer suspects; UBSan aborts.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:symbolize=1 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    "$bin" -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 -max_len=4096 \
      -error_exitcode=77 -timeout_exitcode=78 -print_final_stats=1 \
      -artifact_prefix="$art/" "$work" "$seeds" >"$log" 2>&1 || rc=$?
  t1=$(date +%s)
  local runs cov ft corp status
  runs=$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -1)
  cov=$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -1 | sed -n 's/.*cov: \([0-9]*\).*/\1/p')
  ft=$(grep -E '^#[0-9]+.*ft: ' "$log" | tail -1 | sed -n 's/.*ft: \([0-9]*\).*/\1/p')
  corp=$(grep -E '^#[0-9]+.*corp: ' "$log" | tail -1 | sed -n 's/.*corp: \([0-9]*\)\/.*/\1/p')
  local crashes
  crashes=$(find "$art" -type f | wc -l)
  if [ "$rc" -eq 0 ] && [ "$crashes" -eq 0 ]; then status=ok; else status="FAILED(rc=$rc)"; fi
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "${runs:-0}" "${cov:-0}" "${ft:-0}" \
    "${corp:-0}" "$((t1 - t0))" "$crashes" "$status" >>"$build/fuzz/results.tsv"
  if [ "$status" != ok ]; then
    echo "fuzz: $name: $status, log $log, inputs in $art" >&2
    grep -E -m5 'ERROR|SUMMARY|runtime error|property failed|Timeout|leak' "$log" >&2 || true
    return 1
  fi
  echo "fuzz: $name: $runs runs, cov $cov, ft $ft, ${SECS}s: ok"
}

print_table() {
  local tsv=$1
  echo "| Fuzz target | Inputs run | Coverage (cov) | Features (ft) | Corpus | Time [s] | Crashes | Result |"
  echo "|---|---:|---:|---:|---:|---:|---:|---|"
  awk -F'\t' '{printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7, $8}' "$tsv"
}

if [ "${1:-}" = "--run-only" ]; then
  build=$2
  shift 2
  mkdir -p "$build/fuzz"
  : >"$build/fuzz/results.tsv"
  rc=0
  for n in "$@"; do run_one "$build" "$n" || rc=1; done
  exit $rc
fi

BUILD=${DELTA_FUZZ_BUILD:-$ROOT/build-fuzz}
command -v clang++ >/dev/null || { echo "fuzz: clang++ not found (tools/setup.sh installs clang)" >&2; exit 1; }
# A clang build of the libraries the fuzzers need, instrumented for libFuzzer + ASan +
# UBSan; -O1 keeps the build short and the stacks readable; asserts stay on.
mkdir -p "$BUILD"
CC=clang CXX=clang++ cmake -S "$ROOT" -B "$BUILD" -G Ninja \
  -DDELTA_FUZZ=ON -DDELTA_WERROR=OFF -DDELTA_WITH_MUJOCO=OFF -DDELTA_BUILD_BENCHMARKS=OFF \
  -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DCMAKE_C_FLAGS_DEBUG="-O1 -g" \
  >"$BUILD/fuzz-configure.log" 2>&1 || { cat "$BUILD/fuzz-configure.log" >&2; exit 1; }
cmake --build "$BUILD" --target delta_fuzzers -j "$JOBS" >"$BUILD/fuzz-build.log" 2>&1 \
  || { tail -50 "$BUILD/fuzz-build.log" >&2; exit 1; }

names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  mapfile -t names < <(find "$BUILD/tests/fuzz" -maxdepth 1 -type f -executable -name 'fuzz_*' \
                         -printf '%f\n' | sed 's/^fuzz_//' | sort)
fi
mkdir -p "$BUILD/fuzz"
: >"$BUILD/fuzz/results.tsv"
rc=0
for n in "${names[@]}"; do run_one "$BUILD" "$n" || rc=1; done
echo
print_table "$BUILD/fuzz/results.tsv"
exit $rc
