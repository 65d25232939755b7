#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang in build-fuzz and runs each for
# a bounded time from its committed seed corpus; prints the table of RELIABILITY.md.
#
#   bash tools/fuzz/run.sh                 configure + build build-fuzz, run every fuzzer
#   bash tools/fuzz/run.sh NAME...         the same, only the fuzzers named
#   bash tools/fuzz/run.sh --run-only BUILD NAME   run one already built fuzzer (CTest)
#   bash tools/fuzz/run.sh --campaign [--runs N] [--max-time S] [--timeout S] [--dir DIR] [NAME...]
#        the long campaign: each fuzzer (every fuzz_* binary the build makes, so a new
#        target joins by itself) runs until N executions (default 1e7) or S seconds
#        (default 3600) have passed, whichever comes first, continuing from the corpus
#        grown by earlier campaigns in DIR (default ~/.cache/delta-ct/fuzz-campaign, out
#        of the repository); its table goes into RELIABILITY.md ("Fuzzing campaign",
#        tools/reliability.sh --section campaign; a campaign over some targets replaces
#        their rows and keeps the others'). Meant to run in the background:
#        `nice -n 19 bash tools/fuzz/run.sh --campaign`. --timeout: one input running
#        longer is a hang (default 60 s: libFuzzer measures it on the wall clock, and a
#        niced run on a busy machine gets a small share of a CPU).
#
# Environment: DELTA_FUZZ_SECONDS (default 20) per fuzzer, DELTA_FUZZ_BUILD (default
# build-fuzz), DELTA_JOBS (default 2).
# Each run: -max_total_time, -timeout=10 (a hang; slow units reported from there on, not
# from libFuzzer's 10 s of wall clock, which a niced run on a busy machine reaches with
# inputs of a fraction of a second of CPU), -rss_limit_mb=2048, leaks detected
# (ASan's LeakSanitizer), UBSan without recovery. New inputs go to BUILD/fuzz/corpus/NAME,
# never into the committed seeds; a crash leaves its input in BUILD/fuzz/artifacts/NAME/.
# Results: BUILD/fuzz/results.tsv (name, runs, cov, ft, corpus, seconds, status).
# Exit status 1 if any fuzzer found something.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SECS=${DELTA_FUZZ_SECONDS:-20}
HANG_S=10
JOBS=${DELTA_JOBS:-2}

# run_one BUILD NAME [WORKDIR RUNS]: runs BUILD/tests/fuzz/fuzz_NAME for $SECS seconds (or
# RUNS executions, if given, whichever ends first), appends a line to WORKDIR/results.tsv
# (default BUILD/fuzz). With a WORKDIR the grown corpus there is kept from the last run.
run_one() {
  local build=$1 name=$2 dir=${3:-$1/fuzz} maxruns=${4:-}
  local bin=$build/tests/fuzz/fuzz_$name
  local seeds=$ROOT/tests/fuzz/corpus/$name
  local work=$dir/corpus/$name art=$dir/artifacts/$name log=$dir/logs/$name.log
  [ -x "$bin" ] || { echo "fuzz: $bin not built" >&2; return 1; }
  [ -d "$seeds" ] || { echo "fuzz: no seed corpus $seeds" >&2; return 1; }
  [ -n "$maxruns" ] || rm -rf "$work"
  rm -rf "$art"
  mkdir -p "$work" "$art" "$(dirname "$log")"
  local rc=0 t0 t1 limits=(-max_total_time="$SECS")
  [ -z "$maxruns" ] || limits+=(-runs="$maxruns")
  t0=$(date +%s)
  # LeakSanitizer runs at exit and on each input libFuzzer suspects; UBSan aborts.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:symbolize=1 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    "$bin" "${limits[@]}" -timeout="$HANG_S" -report_slow_units="$HANG_S" -rss_limit_mb=2048 -max_len=4096 \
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
    "${corp:-0}" "$((t1 - t0))" "$crashes" "$status" >>"$dir/results.tsv"
  if [ "$status" != ok ]; then
    echo "fuzz: $name: $status, log $log, inputs in $art" >&2
    grep -E -m5 'ERROR|SUMMARY|runtime error|property failed|Timeout|leak' "$log" >&2 || true
    return 1
  fi
  echo "fuzz: $name: $runs runs, cov $cov, ft $ft, $((t1 - t0)) s: ok"
}

print_table() {
  local tsv=$1
  echo "| Fuzz target | Inputs run | Coverage (cov) | Features (ft) | Corpus | Time [s] | Crashes | Result |"
  echo "|---|---:|---:|---:|---:|---:|---:|---|"
  awk -F'\t' '{printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7, $8}' "$tsv"
}

CAMPAIGN=0
if [ "${1:-}" = "--campaign" ]; then
  CAMPAIGN=1
  shift
  CRUNS=10000000
  SECS=3600
  HANG_S=60
  CDIR=${DELTA_FUZZ_CAMPAIGN_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/delta-ct/fuzz-campaign}
  while [ $# -gt 0 ]; do
    case $1 in
      --runs) CRUNS=$2; shift 2 ;;
      --max-time) SECS=$2; shift 2 ;;
      --timeout) HANG_S=$2; shift 2 ;;
      --dir) CDIR=$2; shift 2 ;;
      -*) echo "fuzz: unknown option $1 (--runs N, --max-time S, --timeout S, --dir DIR)" >&2; exit 2 ;;
      *) break ;;
    esac
  done
  [[ $CRUNS =~ ^[1-9][0-9]*$ && $SECS =~ ^[1-9][0-9]*$ && $HANG_S =~ ^[1-9][0-9]*$ ]] \
    || { echo "fuzz: --runs, --max-time and --timeout take a positive whole number" >&2; exit 2; }
fi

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
# The commit the fuzzers are built from (a long campaign outlives the checkout's HEAD).
SRC_COMMIT=$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || true)
[ -z "$SRC_COMMIT" ] || [ -z "$(git -C "$ROOT" status --porcelain --untracked-files=no 2>/dev/null)" ] || SRC_COMMIT="$SRC_COMMIT with local changes"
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
if [ $CAMPAIGN -eq 1 ]; then
  # One fuzzer after the other (the corpus of each grows in CDIR/corpus/NAME and stays
  # for the next campaign); campaign.tsv adds the rate and what ended the run.
  mkdir -p "$CDIR"
  : >"$CDIR/results.tsv"
  : >"$CDIR/campaign.tsv.new"
  rc=0
  i=0
  for n in "${names[@]}"; do
    i=$((i + 1))
    echo "fuzz campaign: $n ($i of ${#names[@]}): up to $CRUNS runs or $SECS s, corpus $CDIR/corpus/$n"
    run_one "$BUILD" "$n" "$CDIR" "$CRUNS" || rc=1
    tail -1 "$CDIR/results.tsv" | awk -F'\t' -v want="$CRUNS" -v secs="$SECS" -v day="$(date -u +%Y-%m-%d)" \
      'BEGIN { OFS = "\t" } { rate = $6 > 0 ? $2 / $6 : 0
        ended = $2 >= want ? "runs" : ($8 == "ok" ? "time (" secs " s)" : "finding")
        print $1, $2, $3, $4, $5, $6, $7, $8, sprintf("%.0f", rate), ended, day }' >>"$CDIR/campaign.tsv.new"
  done
  # the targets of this campaign replace their rows of an earlier one; the others stay
  if [ -s "$CDIR/campaign.tsv" ]; then
    awk -F'\t' 'NR == FNR { run[$1] = 1; next } !($1 in run)' "$CDIR/campaign.tsv.new" "$CDIR/campaign.tsv" >>"$CDIR/campaign.tsv.new"
  fi
  sort -t$'\t' -k1,1 "$CDIR/campaign.tsv.new" >"$CDIR/campaign.tsv"
  rm -f "$CDIR/campaign.tsv.new"
  [ -z "$SRC_COMMIT" ] || echo "$SRC_COMMIT" >"$CDIR/commit"
  echo
  print_table "$CDIR/results.tsv"
  DELTA_FUZZ_CAMPAIGN_DIR=$CDIR bash "$ROOT/tools/reliability.sh" --section campaign || rc=1
  exit $rc
fi

mkdir -p "$BUILD/fuzz"
: >"$BUILD/fuzz/results.tsv"
rc=0
for n in "${names[@]}"; do run_one "$BUILD" "$n" || rc=1; done
echo
print_table "$BUILD/fuzz/results.tsv"
exit $rc
