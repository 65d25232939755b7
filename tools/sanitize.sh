#!/usr/bin/env bash
# Runs the unit tests under sanitizers:
#   build-asan  AddressSanitizer + UndefinedBehaviorSanitizer (+ LeakSanitizer), every
#               native test (ctest -L native)
#   build-tsan  ThreadSanitizer, the test binaries with threads: the real-time layer
#               (queues, log hand-off, statistics, clocks), the loopback bus and the
#               simulated drive sets (DELTA_TSAN_TESTS to change the list)
# Both -O1 -g, -fno-sanitize-recover=all: the first report fails the test.
#
#   bash tools/sanitize.sh            both
#   bash tools/sanitize.sh asan|tsan  one of them
#
# Environment: DELTA_CXX (default g++; clang++ works too), DELTA_JOBS (default 2).
# Results: build-asan/sanitize.tsv and build-tsan/sanitize.tsv (RELIABILITY.md's table).
# Exit status 1 if a sanitizer reported anything or a test failed.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
JOBS=${DELTA_JOBS:-2}
CXX_=${DELTA_CXX:-g++}
case "$CXX_" in *clang*) CC_=clang ;; *) CC_=gcc ;; esac
WHAT=${1:-all}

# The binaries that start threads (tests/rt, tests/io, tests/sim).
TSAN_TESTS=${DELTA_TSAN_TESTS:-"rt_unit_test io_tests test_sim_drives"}

# Tests left out under sanitizers, with the reason: the sanitizer runtimes turn mlock /
# mlockall into no-ops that return success (sanitizer_common's interceptors), and their
# shadow memory adds page faults to every stack access, so these two measurements of the
# real-time setup cannot hold there. They run in the normal build.
SAN_EXCLUDE=${DELTA_SAN_EXCLUDE:-"RtSetup.StackPrefaultRemovesLaterPageFaults:RtSetup.ProcessSetupLocksMemoryAndPrefaultsHeap"}
CTEST_EXCLUDE=$(sed 's/\./\\./g; s/:/|/g' <<<"$SAN_EXCLUDE")

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1

configure() {  # configure BUILD SANITIZERS
  CC=$CC_ CXX=$CXX_ cmake -S "$ROOT" -B "$1" -G Ninja -DDELTA_SANITIZE="$2" \
    -DDELTA_WERROR=OFF -DDELTA_BUILD_BENCHMARKS=OFF -DDELTA_FUZZ_TEST=OFF \
    -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DCMAKE_C_FLAGS_DEBUG="-O1 -g" \
    >"$1/configure.log" 2>&1 || { cat "$1/configure.log" >&2; return 1; }
}

rc=0

run_asan() {
  local B=$ROOT/build-asan t0 t1 out status
  mkdir -p "$B"
  t0=$(date +%s)
  configure "$B" "address,undefined"
  # Only what the tests need: the targets under tests/ (and, through their
  # dependencies, the libraries and the programs they run), not every program.
  # Keep going past a test that does not build (its tests show up as *_NOT_BUILT and are
  # counted as build failures, not run).
  local build_failed=0
  cmake --build "$B" -j "$JOBS" --target tests/all -- -k 0 >"$B/build.log" 2>&1 || build_failed=1
  out=$B/ctest.log
  status=ok
  if [ "$build_failed" -ne 0 ]; then
    echo "asan: some test targets did not build (see $B/build.log):" >&2
    grep -E '^FAILED: ' "$B/build.log" | sed 's/^/  /' >&2
    status="FAILED(build)"
  fi
  ctest --test-dir "$B" -L native -E "^($CTEST_EXCLUDE)\$|_NOT_BUILT" -j "$JOBS" --output-on-failure \
    --timeout 600 >"$out" 2>&1 || status=FAILED
  t1=$(date +%s)
  local summary passed total
  summary=$(grep -E 'tests passed, [0-9]+ tests failed out of' "$out" | tail -1)
  total=$(sed -n 's/.*out of \([0-9]*\).*/\1/p' <<<"$summary")
  passed=$(( ${total:-0} - $(sed -n 's/.* \([0-9]*\) tests failed.*/\1/p' <<<"$summary") ))
  printf 'ASan+UBSan (%s -O1)\tctest -L native\t%s\t%s\t%s\t%s\n' "$CXX_" "${total:-0}" "$passed" \
    "$((t1 - t0))" "$status" >"$B/sanitize.tsv"
  echo "asan: $summary ($((t1 - t0)) s incl. build)"
  if [ "$status" != ok ]; then
    grep -E -A3 'ERROR: AddressSanitizer|ERROR: LeakSanitizer|runtime error|\*\*\*Failed|\*\*\*Exception' "$out" | head -60 >&2
    return 1
  fi
}

run_tsan() {
  local B=$ROOT/build-tsan t0 t1 status=ok total=0 passed=0
  mkdir -p "$B"
  t0=$(date +%s)
  configure "$B" "thread"
  # shellcheck disable=SC2086
  cmake --build "$B" -j "$JOBS" --target $TSAN_TESTS >"$B/build.log" 2>&1 || { tail -40 "$B/build.log" >&2; return 1; }
  : >"$B/tsan.log"
  for t in $TSAN_TESTS; do
    local bin
    bin=$(find "$B/tests" -type f -executable -name "$t" | head -1)
    [ -n "$bin" ] || { echo "tsan: $t not built" >&2; status=FAILED; continue; }
    local log=$B/$t.log n
    if (cd "$(dirname "$bin")" && "$bin" --gtest_brief=1 --gtest_filter="-$SAN_EXCLUDE") >"$log" 2>&1; then
      n=$(sed -n 's/.*PASSED.* \([0-9]*\) tests\{0,1\}\..*/\1/p' "$log" | tail -1)
      total=$((total + ${n:-0})); passed=$((passed + ${n:-0}))
      echo "tsan: $t: ${n:-0} tests passed"
    else
      status=FAILED
      echo "tsan: $t FAILED (log $log)" >&2
      grep -E -A12 'WARNING: ThreadSanitizer|FAILED|Failure' "$log" | head -60 >&2
    fi
  done
  t1=$(date +%s)
  printf 'TSan (%s -O1)\t%s\t%s\t%s\t%s\t%s\n' "$CXX_" "$TSAN_TESTS" "$total" "$passed" \
    "$((t1 - t0))" "$status" >"$B/sanitize.tsv"
  [ "$status" = ok ]
}

case "$WHAT" in
  asan) run_asan || rc=1 ;;
  tsan) run_tsan || rc=1 ;;
  all) run_asan || rc=1; run_tsan || rc=1 ;;
  *) echo "usage: $0 [asan|tsan]" >&2; exit 2 ;;
esac
exit $rc
