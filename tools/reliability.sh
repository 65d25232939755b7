#!/usr/bin/env bash
# Regenerates RELIABILITY.md from results. Cheap runs are run again; expensive ones are
# reused when their results are there (the table says when each was measured):
#   run every time   the fuzzers (tools/fuzz/run.sh, 20 s each: about 4 minutes)
#   reused if there  ASan+UBSan (build-asan/sanitize.tsv), TSan (build-tsan/sanitize.tsv),
#                    clang-tidy (build-fuzz/tidy/tidy.tsv), the 30-minute soak
#                    ($DELTA_BUILD_DIR/soak/soak.tsv), the fault-injection lines of the vcan
#                    suite's logs ($DELTA_BUILD_DIR/vcan-results/tests/*.log, from
#                    `ctest --test-dir $DELTA_BUILD_DIR -L vcan`)
#   --all            also runs the sanitizers, clang-tidy and the soak again (about 1.5 h)
#   --tables         runs nothing, only rewrites RELIABILITY.md
#   --section campaign  runs nothing, rewrites only the "Fuzzing campaign" section from
#                    the last campaign's results (tools/fuzz/run.sh --campaign calls it);
#                    without them the section in RELIABILITY.md is kept as it is
#
#   bash tools/reliability.sh [--tables|--all|--section campaign]
# Environment: DELTA_BUILD_DIR (default build: the test command's tree) and the
# scripts' own (DELTA_FUZZ_SECONDS, DELTA_JOBS, DELTA_CXX, DELTA_SOAK_MINUTES, default 30);
# DELTA_SOAK_DIR: the soak's results (default $DELTA_BUILD_DIR/soak).
# Exit status 1 if any run found something (the tables say which).
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${DELTA_BUILD_DIR:-$ROOT/build}
case $BUILD in /*) ;; *) BUILD=$ROOT/$BUILD ;; esac
FUZZ_TSV=$ROOT/build-fuzz/fuzz/results.tsv
TIDY_TSV=$ROOT/build-fuzz/tidy/tidy.tsv
SAN_TSVS=("$ROOT/build-asan/sanitize.tsv" "$ROOT/build-tsan/sanitize.tsv")
SOAK_DIR=${DELTA_SOAK_DIR:-$BUILD/soak}
VCAN_LOGS=$BUILD/vcan-results/tests  # one <name>.log per vcan test (tools/vcan/run-suite.sh)
CAMPAIGN_DIR=${DELTA_FUZZ_CAMPAIGN_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/delta-ct/fuzz-campaign}
MODE=${1:-}
rc=0
out=$ROOT/RELIABILITY.md

# when FILE: the date a result file was written (UTC).
when() { date -u -r "$1" +%Y-%m-%d 2>/dev/null || echo "?"; }

# The "Fuzzing campaign" section as RELIABILITY.md has it now (kept when this machine has
# no campaign results).
old_campaign=$(awk '/^## Fuzzing campaign/ { p = 1; print; next } p && /^## / { exit } p' "$out" 2>/dev/null)

# campaign_section: the section from CAMPAIGN_DIR/campaign.tsv (tools/fuzz/run.sh --campaign).
campaign_section() {
  local tsv=$CAMPAIGN_DIR/campaign.tsv
  if [ ! -s "$tsv" ]; then
    if [ -n "$old_campaign" ]; then printf '%s\n' "$old_campaign"; return; fi
  fi
  cat <<'CAMPAIGN'
## Fuzzing campaign

`nice -n 19 bash tools/fuzz/run.sh --campaign` (options `--runs N`, default 1e7,
`--max-time S` per target, default 3600 s, `--timeout S` for one input, default 60 s): the
same fuzzers, builds and checks as above, each run until it has executed N inputs or S
seconds have passed, one after the other, continuing from the corpus grown by the earlier
campaigns (kept out of the repository, in ~/.cache/delta-ct/fuzz-campaign/corpus/NAME; the
committed seeds are added each time). Every fuzz_* target of the build takes part, a new one
included; a campaign over named targets replaces their rows only. Ended by = what stopped
the run: the executions reached, the time limit, or a finding. Exec/s = inputs run / time
(wall clock, at nice 19 on a shared machine: a lower bound of the targets' speed).

CAMPAIGN
  if [ -s "$tsv" ]; then
    echo "| Fuzz target | Inputs run | Exec/s | Ended by | cov | ft | Corpus | Time [s] | Crashes | Result | Measured |"
    echo "|---|---:|---:|---|---:|---:|---:|---:|---:|---|---|"
    awk -F'\t' '{printf "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $9, $10, $3, $4, $5, $6, $7, $8, $11}' "$tsv"
    awk -F'\t' '{n += $2; t += $6} END {printf "\nTotal: %d inputs, %d targets, %.1f h.", n, NR, t / 3600}' "$tsv"
    [ -s "$CAMPAIGN_DIR/commit" ] && printf ' At commit %s.' "$(cat "$CAMPAIGN_DIR/commit")"
    echo
    [ -s "$CAMPAIGN_DIR/notes.md" ] && { echo; cat "$CAMPAIGN_DIR/notes.md"; }
  else
    echo "(no campaign yet: run nice -n 19 bash tools/fuzz/run.sh --campaign)"
  fi
  echo
}

if [ "$MODE" = "--section" ]; then
  [ "${2:-}" = campaign ] || { echo "reliability: --section takes: campaign" >&2; exit 2; }
  new=$(campaign_section)
  tmp=$(mktemp)
  # Replace the section (up to the next "## "), or put it before "## Sanitizers".
  NEW=$new awk 'BEGIN { new = ENVIRON["NEW"] }
    /^## Fuzzing campaign/ { print new; print ""; skip = 1; done = 1; next }
    skip && /^## / { skip = 0 }
    skip { next }
    /^## Sanitizers/ && !done { print new; print ""; done = 1 }
    { print }' "$out" | cat -s >"$tmp"
  mv "$tmp" "$out"
  echo "reliability: rewrote the fuzzing campaign section of $out"
  exit 0
fi

if [ "$MODE" != "--tables" ]; then
  bash "$ROOT/tools/fuzz/run.sh" || rc=1
fi
if [ "$MODE" = "--all" ]; then
  bash "$ROOT/tools/sanitize.sh" full || rc=1
  bash "$ROOT/tools/sanitize.sh" tsan || rc=1
  bash "$ROOT/tools/tidy.sh" || rc=1
  DELTA_BUILD_DIR=$BUILD bash "$ROOT/tools/soak/soak.sh" "${DELTA_SOAK_MINUTES:-30}" --out "$SOAK_DIR" || rc=1
fi

{
  cat <<'HEAD'
# Reliability

What has been tried against the node's inputs and code, and what came of it. Every
table is regenerated by one command, `bash tools/reliability.sh`: it runs the fuzzers
again and reuses the last results of the expensive runs (sanitizers, clang-tidy, the
soak, the vcan fault-injection suite), each with the date it was measured (`--all` runs
those again too, `--tables` runs nothing). A row says `ok` only with zero crashes, zero
sanitizer reports, zero failed properties and zero unsafe frames.

## Fuzzing (libFuzzer, clang 14, ASan + UBSan + LeakSanitizer)

One target per parser (tests/fuzz/fuzz_*.cpp, what each checks is at the top of its
file), started from the committed seed corpus tests/fuzz/corpus/ (written by
tools/fuzz/make_corpus.py from valid frames and files). Inputs run = libFuzzer's
`number_of_executed_units`; cov = code edges covered, ft = coverage features, corpus =
inputs kept, all from the run's final statistics. A crash, a failed property, a hang
(over 10 s per input), a leak or undefined behaviour fails the run. The test command
runs this as the CTest test `fuzz` (label `fuzz`, `bash tools/fuzz/run.sh`).

HEAD
  if [ -s "$FUZZ_TSV" ]; then
    echo "| Fuzz target | Inputs run | cov | ft | Corpus | Time [s] | Crashes | Result |"
    echo "|---|---:|---:|---:|---:|---:|---:|---|"
    awk -F'\t' '{printf "| %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7, $8}' "$FUZZ_TSV"
    awk -F'\t' '{n += $2} END {printf "\nTotal: %d inputs, %d targets.\n", n, NR}' "$FUZZ_TSV"
  else
    echo "(no results yet: run bash tools/fuzz/run.sh)"
  fi
  [ -s "$FUZZ_TSV" ] && echo "Measured $(when "$FUZZ_TSV")."
  echo
  campaign_section
  cat <<'MID'
## Sanitizers

The unit tests built with sanitizers (tools/sanitize.sh, -O1 -g, -fno-sanitize-recover=all,
so the first report fails the test): AddressSanitizer + UndefinedBehaviorSanitizer +
LeakSanitizer over the native tests in build-asan (`tools/sanitize.sh asan`: the subset meant for
the test command; `tools/sanitize.sh full`: every native test; what is left out and
why is written in tools/sanitize.sh), ThreadSanitizer over the test binaries that run
threads in build-tsan. Time includes the build (through ccache: a cold cache is the
cost on a fresh clone).

MID
  echo "| Run | Scope | Tests | Passed | Time [s] | Result | Measured |"
  echo "|---|---|---:|---:|---:|---|---|"
  for t in "${SAN_TSVS[@]}" "$ROOT/build-asan/sanitize-full.tsv"; do
    [ -s "$t" ] && awk -F'\t' -v w="$(when "$t")" '{printf "| %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, w}' "$t"
  done
  if [ ! -s "$ROOT/build-asan/sanitize.tsv" ] && [ ! -s "$ROOT/build-asan/sanitize-full.tsv" ]; then
    echo
    echo "ASan + UBSan: no completed run yet (\`bash tools/sanitize.sh asan\`, \`full\`)."
  fi
  cat <<'TAIL'

## Static analysis

clang-tidy with the committed .clang-tidy (bugprone, performance, the static analyzer's
core/C++/unix checks and a few modernize/readability checks; the exclusions and their
reasons are in the file), every warning an error (tools/tidy.sh), over the product's code:
every .cpp under src/ and tools/ (not the tests). A full pass (`bash tools/tidy.sh`, 10 to 22
minutes on 2 cores) writes tools/tidy-baseline: per file, a key over clang-tidy's version, the
configuration, the compile command, the file and every project header it includes. The
test command runs `bash tools/tidy.sh --changed`: only the files whose key differs from
the baseline's (edited, a header they include edited, new), failing on any warning.
Rows: the last full pass, the last pass over named files, the test command's last gate.

TAIL
  echo "| Tool | Scope | Warnings | Time [s] | Result | Measured |"
  echo "|---|---|---:|---:|---|---|"
  for t in "$TIDY_TSV" "$(dirname "$TIDY_TSV")/tidy-files.tsv" "$(dirname "$TIDY_TSV")/tidy-changed.tsv"; do
    [ -s "$t" ] && awk -F'\t' -v w="$(when "$t")" '{printf "| %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, w}' "$t"
  done
  cat <<'SOAK'

## Soak

`bash tools/soak/soak.sh 30` (tools/soak/soak.cpp): ONE controller node running
continuously, natively, in lock-step with ONE set of four simulated CiA 402 drives and
ONE MuJoCo robot (0.5 kg payload) on ONE loopback bus (250 Hz, CSP with torque
feedforward, cubic interpolation in the drives), started once (boot, SDO configuration,
enable) and shut down once at the end. Its pose source repeats (control/loop_source.hpp):
0.5 s dwell at rest at home, a 0.5 s quintic blend onto the report's test trajectory
(50)-(52), the trajectory up to t = 2.6 s, a 0.3 s quintic from that state back to rest at
home (position, velocity and acceleration continuous); 851 cycles per repetition. RSS and
open fds sampled every 30 s. Checks: RSS growth after the warm-up (the first 10 % of the
samples) within 256 KiB, the same fd count, no overrun growth (SYNC overruns, frames not
sent, telemetry dropped, drive substeps skipped), the node Running throughout with no
warning, every desired pose the source's sample bit for bit; the last repetition's RMS
and maximum path error, RMS path error over the trajectory stretch and RMS crank error
identical to the first's, bit for bit, and from the second repetition on each one (its
dwell included) identical to the one before: the robot returns to exactly the same rest
state every time. A half-minute run of the same is the CTest test `soak.short` (label
native). Per repetition: $DELTA_BUILD_DIR/soak/reps.tsv.
Plot: $DELTA_BUILD_DIR/soak/soak.png.

SOAK
  if [ -s "$SOAK_DIR/soak.tsv" ]; then
    echo "| Wall time [s] | Repetitions | Node cycles | RSS after warm-up [KiB] | RSS max [KiB] | fds start / end | Overruns warm-up / end | RMS path error first repetition [m] | last repetition [m] | Last vs first | Result | Measured |"
    echo "|---:|---:|---:|---:|---:|---|---|---:|---:|---:|---|---|"
    w=$(when "$SOAK_DIR/soak.tsv")
    [ -s "$SOAK_DIR/when.tsv" ] && w=$(awk -F'\t' '{print $1 " at " $2}' "$SOAK_DIR/when.tsv")
    awk -F'\t' -v w="$w" '{printf "| %s | %s | %s | %s | %s | %s / %s | %s / %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, w}' "$SOAK_DIR/soak.tsv"
    # RSS at the first and the last sample, and the run's own summary line.
    if [ -s "$SOAK_DIR/samples.tsv" ]; then
      awk -F'\t' 'NR == 2 { a = $4 } NR > 1 { z = $4 } END { if (NR > 1) printf "\nRSS at the first sample / at the end: %s / %s KiB.\n", a, z }' "$SOAK_DIR/samples.tsv"
    fi
    if [ -s "$SOAK_DIR/soak.log" ]; then
      echo
      grep -E '^soak: [0-9]' "$SOAK_DIR/soak.log" | tail -1 | sed 's/^/Summary of that run: /'
    fi
  else
    echo "(no soak results in $SOAK_DIR: run bash tools/soak/soak.sh 30)"
  fi
  cat <<'FAULTS'

## Fault injection (vcan, in the QEMU guest)

The scenarios of tests/vcan_faults (their lib.sh says how each runs and what the capture
check proves), each printing one `RELIABILITY-FAULT` line into its test log; collected
from the vcan suite's logs ($DELTA_BUILD_DIR/vcan-results/tests/*.log, written by
`ctest -L vcan` or the test command).

FAULTS
  if compgen -G "$VCAN_LOGS/*.log" >/dev/null; then
    rows=$(grep -h -a $'^RELIABILITY-FAULT\t' "$VCAN_LOGS"/*.log 2>/dev/null || true)
    if [ -n "$rows" ]; then
      echo "| Scenario | Fault injected | Safe state after | Unsafe frames | Result |"
      echo "|---|---|---|---:|---|"
      awk -F'\t' '{printf "| %s | %s | %s | %s | %s |\n", $2, $3, $4, $5, $6}' <<<"$rows"
      awk -F'\t' '{n++; if ($6 != "ok") bad++} END {printf "\n%d scenarios, %d not ok.", n, bad}' <<<"$rows"
      grep -q -v $'\tok$' <<<"$rows" && rc=1
      newest=$(ls -t "$VCAN_LOGS"/*.log | head -1)
      echo " Measured $(when "$newest")."
    else
      echo "(no RELIABILITY-FAULT lines in $VCAN_LOGS/*.log)"
    fi
  else
    echo "(no vcan results in $VCAN_LOGS: run ctest --test-dir $DELTA_BUILD_DIR -L vcan)"
  fi
  echo
  echo "Machine: $(nproc) cores, $(uname -m), $(. /etc/os-release 2>/dev/null && echo "$PRETTY_NAME")."
  echo "Generated $(date -u +%Y-%m-%d) at commit $(git -C "$ROOT" rev-parse --short HEAD)."
} >"$out"
echo "reliability: wrote $out"
exit $rc
