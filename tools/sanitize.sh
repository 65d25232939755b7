#!/usr/bin/env bash
# Runs the unit tests under sanitizers:
#   build-asan  AddressSanitizer + UndefinedBehaviorSanitizer (+ LeakSanitizer):
#                 asan  the test command's subset (DELTA_ASAN_TARGETS below)
#                 full  every native test (ctest -L native over tests/all)
#   build-tsan  ThreadSanitizer, the test binaries with threads: the real-time layer
#               (queues, log hand-off, statistics, clocks), the loopback bus and the
#               simulated drive sets (DELTA_TSAN_TESTS to change the list)
# Both -O1 -g, -fno-sanitize-recover=all: the first report fails the test.
#
#   bash tools/sanitize.sh                 asan and tsan (what the test command runs)
#   bash tools/sanitize.sh asan|full|tsan  one of them
#
# Environment: DELTA_CXX (default g++; clang++ works too), DELTA_JOBS (default 2).
# Results: build-asan/sanitize.tsv (asan), build-asan/sanitize-full.tsv (full),
# build-tsan/sanitize.tsv (RELIABILITY.md's table).
# Exit status 1 if a sanitizer reported anything or a test failed.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
JOBS=${DELTA_JOBS:-2}
CXX_=${DELTA_CXX:-g++}
case "$CXX_" in *clang*) CC_=clang ;; *) CC_=gcc ;; esac
WHAT=${1:-all}

# The test command's ASan subset: the unit and integration tests of every layer (model,
# configuration and its parsers, CANopen, transports, real-time layer, control laws and
# supervisor, node with its closed loop and status socket, simulated drives, the replay
# stream), and delta-eds, the EDS reader's command (its test, delta_eds.cli, runs it on
# the EDS files of tests/canopen/eds). Left out, to the full run: the MuJoCo tests (test_mujoco, test_mujoco_alloc,
# test_delta_plant) and the closed-loop bench (closedloop_bench, csp_interpolation), which
# build MuJoCo's plant and run seconds of RK4 simulation per test (minutes under ASan),
# and the two tests of programs (test_model_estimator, test_delta_model_cli) that build
# the delta-model tool; their code is outside the node's control path.
# Not under any sanitizer: the binaries linked with delta_rt_alloc_hooks (rt_guard_test,
# node_cycle_guard, test_canopen_noalloc, test_mujoco_alloc, test_delta_plant). The hooks
# replace malloc by glibc's __libc_malloc, so blocks bypass the sanitizer's allocator (its
# free() then aborts on them: "munmap_chunk(): invalid pointer"), and their seccomp filter
# traps the sanitizer runtime's own system calls (the tests hang). They prove the cycle's
# allocation and system-call freedom in the normal build, where they run in every test pass.
ASAN_TARGETS=${DELTA_ASAN_TARGETS:-"tests/model/all test_config_yaml test_config_robot test_config_trajectory_csv \
test_canopen test_canopen_simdrive io_tests rt_unit_test tests/control/all \
node_config node_status node_closed_loop test_sim_drives test_replay_stream delta-eds"}

# The binaries that start threads (tests/rt, tests/io, tests/sim).
TSAN_TESTS=${DELTA_TSAN_TESTS:-"rt_unit_test io_tests test_sim_drives"}

# Tests left out under sanitizers, with the reason: the sanitizer runtimes turn mlock /
# mlockall into no-ops that return success (sanitizer_common's interceptors), and their
# shadow memory adds page faults to every stack access, so these two measurements of the
# real-time setup cannot hold there. They run in the normal build.
SAN_EXCLUDE=${DELTA_SAN_EXCLUDE:-"RtSetup.StackPrefaultRemovesLaterPageFaults:RtSetup.ProcessSetupLocksMemoryAndPrefaultsHeap"}
CTEST_EXCLUDE=$(sed 's/\./\\./g; s/:/|/g' <<<"$SAN_EXCLUDE")
# The test suites of the binaries linked with delta_rt_alloc_hooks (see above): excluded by
# name too, so a stale binary from an earlier full build is never run either.
HOOKED_SUITES="AllocGuard|AllocGuardDeathTest|CycleProof|SyscallGuard|NodeCycleGuard|MasterNoAlloc|MujocoInverseAlloc|DeltaPlant|DeltaPlantDrives"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1

# ccache when it is there (a warm cache makes the second run mostly hits).
LAUNCHER=()
if command -v ccache >/dev/null; then
  LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi

configure() {  # configure BUILD SANITIZERS
  CC=$CC_ CXX=$CXX_ cmake -S "$ROOT" -B "$1" -G Ninja -DDELTA_SANITIZE="$2" "${LAUNCHER[@]}" \
    -DDELTA_WERROR=OFF -DDELTA_BUILD_BENCHMARKS=OFF -DDELTA_FUZZ_TEST=OFF \
    -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DCMAKE_C_FLAGS_DEBUG="-O1 -g" \
    >"$1/configure.log" 2>&1 || { cat "$1/configure.log" >&2; return 1; }
}

rc=0

run_asan() {  # run_asan asan|full
  local B=$ROOT/build-asan t0 t1 out status scope=$1 tsv targets label
  mkdir -p "$B"
  t0=$(date +%s)
  configure "$B" "address,undefined"
  # Only what the tests need: the test targets (and, through their dependencies, the
  # libraries and the programs they run), not every program. Keep going past a test that
  # does not build (its tests show up as *_NOT_BUILT and are counted as build failures,
  # not run); tests of binaries not in the scope are *_NOT_BUILT too and not run.
  if [ "$scope" = full ]; then
    targets=tests/all; tsv=$B/sanitize-full.tsv; label="ctest -L native (all)"
  else
    targets=$ASAN_TARGETS; tsv=$B/sanitize.tsv; label="ctest -L native (tests of model, config, canopen, io, rt, control, node, sim, replay)"
  fi
  local build_failed=0
  # shellcheck disable=SC2086
  cmake --build "$B" -j "$JOBS" --target $targets -- -k 0 >"$B/build.log" 2>&1 || build_failed=1
  out=$B/ctest-$scope.log
  status=ok
  if [ "$build_failed" -ne 0 ]; then
    echo "asan: some test targets did not build (see $B/build.log):" >&2
    grep -E '^FAILED: ' "$B/build.log" | sed 's/^/  /' >&2
    status="FAILED(build)"
  fi
  ctest --test-dir "$B" -L native -E "^($CTEST_EXCLUDE)\$|^($HOOKED_SUITES)\.|_NOT_BUILT" -j "$JOBS" --output-on-failure \
    --timeout 600 >"$out" 2>&1 || status=FAILED
  t1=$(date +%s)
  local summary passed total
  summary=$(grep -E 'tests passed, [0-9]+ tests failed out of' "$out" | tail -1)
  total=$(sed -n 's/.*out of \([0-9]*\).*/\1/p' <<<"$summary")
  passed=$(( ${total:-0} - $(sed -n 's/.* \([0-9]*\) tests failed.*/\1/p' <<<"$summary") ))
  printf 'ASan+UBSan (%s -O1)\t%s\t%s\t%s\t%s\t%s\n' "$CXX_" "$label" "${total:-0}" "$passed" \
    "$((t1 - t0))" "$status" >"$tsv"
  echo "asan ($scope): $summary ($((t1 - t0)) s incl. build)"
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
  asan) run_asan asan || rc=1 ;;
  full) run_asan full || rc=1 ;;
  tsan) run_tsan || rc=1 ;;
  all) run_asan asan || rc=1; run_tsan || rc=1 ;;
  *) echo "usage: $0 [asan|full|tsan]" >&2; exit 2 ;;
esac
exit $rc
