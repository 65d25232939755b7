#!/usr/bin/env bash
# interpolation-bench.sh [--duration S] [--drive-rate HZ] [--rates "250 500 1000"]
#                        [--motions "report pick_place"] [--interpolations "linear cubic hold"]
#                        [--build DIR] OUTDIR
#
# The closed-loop bench's one table: drive interpolation x rate x trajectory, the RMS path
# error of no feedforward (csp_none), velocity feedforward (csp_velocity) and computed-
# torque feedforward (csp_torque, model level 0), true payload 0.5 kg, each run in one
# process (delta-closedloop sim: loopback bus, lock-step on a simulated clock). Rates and
# their buses (tools/closedloop/bench-config.sh):
#   250 Hz   classic CAN 1 Mbit/s, the bench file's PDO layout (csp_offsets)
#   500 Hz   classic CAN with the 8-byte PDO presets: csp_velocity8 for velocity FF,
#            csp_torque8 for none and CT-FF (not run, with a note and exit status 1, where
#            the node has no such presets)
#   1 kHz    CAN FD 1/8 Mbit/s, the bench file's PDO layout
# Trajectories: the report's (50)-(52) entered with a 1 s ramp (window from 1 s), and the
# pick-and-place cycle (model/pick_place.hpp; window from 0.4 s, the second cycle on).
# Prints the table (delta-closedloop grid) and leaves OUTDIR/table.md, OUTDIR/*.txt (the
# figures of each run), *.log and the configurations.
#   defaults: --duration 4 --drive-rate 8000 (the full bench), all rates, both
#             trajectories, the three interpolations; --build build
# Exit status: that of `delta-closedloop grid` (1 when a cell is missing or the target,
# CT-FF >= 5x below velocity FF on the pick-and-place cycle with cubic drives at 500 Hz
# classic and 1 kHz FD, is missed), 1 when a run fails.
set -euo pipefail
DUR=4 DRATE=8000 RATES="250 500 1000" MOTIONS="report pick_place" INTERPS="linear cubic hold"
BUILD=${DELTA_BUILD_DIR:-} OUT=
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) DUR=$2; shift 2 ;;
    --drive-rate) DRATE=$2; shift 2 ;;
    --rates) RATES=$2; shift 2 ;;
    --motions) MOTIONS=$2; shift 2 ;;
    --interpolations) INTERPS=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    -*) echo "interpolation-bench.sh: unknown option $1" >&2; exit 2 ;;
    *) OUT=$1; shift ;;
  esac
done
[ -n "$OUT" ] || { echo "usage: interpolation-bench.sh [--duration S] [--drive-rate HZ] [--rates LIST] [--motions LIST] [--interpolations LIST] OUTDIR" >&2; exit 2; }
# OUTDIR and --build relative to where the script was started; the default build/ is the tree's.
. "$(dirname "$0")/bench-lib.sh"
bench_locate "$0"
rm -f "$OUT"/*.txt

# The configuration of a rate for a control mode; empty when the node has no layout for it
# (the 8-byte presets, documented in config/delta.yaml where the node has them).
config_for() {  # RATE MODE -> path
  local rate=$1 mode=$2 preset= f
  if [ "$rate" -gt 250 ] && [ "$rate" -lt 1000 ]; then
    case "$mode" in csp_velocity) preset=csp_velocity8 ;; *) preset=csp_torque8 ;; esac
    grep -q "$preset" config/delta.yaml || return 0
    f=$OUT/closedloop-$rate-$preset.yaml
    sh tools/closedloop/bench-config.sh "$rate" --classic --pdo "$preset" >"$f"
  else
    f=$OUT/closedloop-$rate.yaml
    sh tools/closedloop/bench-config.sh "$rate" >"$f"
  fi
  echo "$f"
}

rc=0 n=0 skipped=()
t_all=$(date +%s)
for motion in $MOTIONS; do
  case "$motion" in report) ramp=1 ;; pick_place) ramp=0.4 ;; *) echo "interpolation-bench.sh: motion '$motion'" >&2; exit 2 ;; esac
  for rate in $RATES; do
    for ip in $INTERPS; do
      for run in "none csp_none" "velocity csp_velocity" "ct csp_torque"; do
        set -- $run
        name=$motion-$rate-$ip-$1
        cfg=$(config_for "$rate" "$2")
        if [ -z "$cfg" ] || ! "$CL" sim --config "$cfg" --name "$name" --mode "$2" --reduction 0 --belief 0.5 \
            --motion "$motion" --interpolation "$ip" --duration "$DUR" --ramp "$ramp" --drive-rate "$DRATE" \
            --result "$OUT/$name.txt" --trajectory "$OUT/$name-trajectory.csv" \
            --telemetry "$OUT/$name-telemetry.csv" >"$OUT/$name.log" 2>&1; then
          if [ -z "$cfg" ]; then
            skipped+=("$name")
          else
            echo "$name FAILED: $(tail -n 3 "$OUT/$name.log")"
            rm -f "$OUT/$name.txt"
            rc=1
          fi
          continue
        fi
        rm -f "$OUT/$name-trajectory.csv" "$OUT/$name-telemetry.csv"
        n=$((n + 1))
        echo "$name: RMS $(awk -F= '$1 == "rms_m" { printf "%.4f mm", 1e3 * $2 }' "$OUT/$name.txt")" \
             "($(( $(date +%s) - t_all )) s)"
      done
    done
  done
done
# a cell the node cannot run (no such PDO preset) is not run, said so, and fails the command
[ ${#skipped[@]} -eq 0 ] || { echo "not run (the node has no PDO preset for them): ${skipped[*]}"; rc=1; }
echo "$n runs in $(( $(date +%s) - t_all )) s"
echo
"$CL" grid --out "$OUT/table.md" "$OUT"/*.txt || rc=1
exit $rc
