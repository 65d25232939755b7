#!/usr/bin/env bash
# rate-bench.sh [--rate HZ] [--duration S] [--ramp S] [--drive-rate HZ] [--build DIR] OUTDIR
#
# The in-process closed-loop bench (every run of tools/closedloop/runs.txt with
# delta-closedloop sim) at another SYNC rate than the bench file's 250 Hz, then the table.
# The configuration is config/closedloop/closedloop.yaml with the bus changed so the rate
# fits (tools/closedloop/bench-config.sh): period_us = 1e6 / HZ, above 250 Hz CAN FD with an
# 8 Mbit/s data phase and a bus-load ceiling of 0.9 (at 1 kHz four CSP drives with offsets
# load it to about 80 %; a classic 1 Mbit/s bus fits 250 Hz only with them). Everything
# else, the drive gains and interpolation: cubic in particular, is the bench's. Leaves OUTDIR/closedloop-HZ.yaml, OUTDIR/NAME.txt (figures),
# NAME-trajectory.csv, NAME-telemetry.csv, NAME.log and OUTDIR/table.md.
#   defaults: --rate 1000 --duration 4 --ramp 1 --drive-rate 8000 (the full bench),
#             --build build
# Exit status: that of `delta-closedloop table` (1 when a ratio target is missed or a run
# is missing), 1 when a run fails.
set -euo pipefail
RATE=1000 DUR=4 RAMP=1 DRATE=8000 BUILD=${DELTA_BUILD_DIR:-} OUT=
while [ $# -gt 0 ]; do
  case "$1" in
    --rate) RATE=$2; shift 2 ;;
    --duration) DUR=$2; shift 2 ;;
    --ramp) RAMP=$2; shift 2 ;;
    --drive-rate) DRATE=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    -*) echo "rate-bench.sh: unknown option $1" >&2; exit 2 ;;
    *) OUT=$1; shift ;;
  esac
done
[ -n "$OUT" ] || { echo "usage: rate-bench.sh [--rate HZ] [--duration S] [--ramp S] [--drive-rate HZ] OUTDIR" >&2; exit 2; }
# OUTDIR and --build relative to where the script was started; the default build/ is the tree's.
. "$(dirname "$0")/bench-lib.sh"
bench_locate "$0"
CFG=$OUT/closedloop-$RATE.yaml
sh tools/closedloop/bench-config.sh "$RATE" >"$CFG" || exit 2
PERIOD_US=$((1000000 / RATE))
for k in "  period_us: $PERIOD_US" "     interpolation: cubic}"; do
  grep -q "^$k" "$CFG" || { echo "rate-bench.sh: '$k' missing in $CFG" >&2; exit 1; }
done
rc=0 files=()
while read -r name mode red belief; do
  case "$name" in ''|'#'*) continue ;; esac
  t0=$(date +%s)
  if "$CL" sim --config "$CFG" --name "$name" --mode "$mode" --reduction "$red" --belief "$belief" \
      --duration "$DUR" --ramp "$RAMP" --drive-rate "$DRATE" --result "$OUT/$name.txt" \
      --trajectory "$OUT/$name-trajectory.csv" --telemetry "$OUT/$name-telemetry.csv" \
      >"$OUT/$name.log" 2>&1; then
    echo "$name: RMS $(awk -F= '$1 == "rms_m" { printf "%.4f mm", 1e3 * $2 }' "$OUT/$name.txt"), $(( $(date +%s) - t0 )) s"
    files+=("$OUT/$name.txt")
  else
    echo "$name FAILED: $(tail -n 3 "$OUT/$name.log")"
    rc=1
  fi
done <tools/closedloop/runs.txt
"$CL" table --out "$OUT/table.md" "${files[@]}" || rc=1
exit $rc
