#!/bin/sh
# The closed-loop proof on a kernel CAN bus: every run of tools/closedloop/runs.txt with
# tools/closedloop/vcan-run.sh (separate processes, lock-step), then the table and the
# issue's ratios. Each run's figures and telemetry are also printed between markers
# (@@CL-RESULT / @@CL-TELEMETRY, gzip + base64) so tools/run.sh can take them out of the
# log of a guest run.
#   closedloop_vcan.sh [DURATION_S [DRIVE_RATE_HZ [RAMP_S [RUN...]]]]
#     trajectory length with the ramp (0.8 s), the drives' loop and plant substep rate
#     (2000 Hz), the ramp from rest (0.5 s), only the named runs (all). The defaults fit the
#     guest's budget of about 10 minutes for all runs: there one MuJoCo step of the rigid
#     robot costs milliseconds instead of 30 us (0.3 s of (50)-(52) after the ramp).
set -u
S=$DELTA_SOURCE_DIR B=$DELTA_BUILD_DIR
OUT=$B/closedloop-vcan
DUR=${1:-0.8}
RATE=${2:-2000}
RAMP=${3:-0.5}
[ $# -gt 0 ] && shift
[ $# -gt 0 ] && shift
[ $# -gt 0 ] && shift
ONLY=" $* "
rm -rf "$OUT"
mkdir -p "$OUT"
. "$DELTA_VCAN_TOOLS/lib.sh"
rc=0
total=$(awk '$1 !~ /^#/ && NF >= 4' "$S/tools/closedloop/runs.txt" | while read -r n _; do
  [ "$ONLY" = "  " ] || case "$ONLY" in *" $n "*) ;; *) continue ;; esac; echo "$n"; done | grep -c .)
k=0
while read -r name mode red belief; do
  case "$name" in ''|'#'*) continue ;; esac
  [ "$ONLY" = "  " ] || case "$ONLY" in *" $name "*) ;; *) continue ;; esac
  k=$((k + 1))
  vcan_progress "closedloop run $k of $total: $name ($mode, level $red, belief $belief kg)"
  t0=$(date +%s)
  sh "$S/tools/closedloop/vcan-run.sh" "$VCAN0" "$name" "$mode" "$red" "$belief" "$OUT" "$DUR" "$RATE" "$RAMP" || rc=1
  vcan_progress "closedloop $name: $( [ -f "$OUT/$name.txt" ] && awk -F= '$1 == "rms_m" { printf "RMS path error %.4f mm, ", 1e3 * $2 }' "$OUT/$name.txt")$(( $(date +%s) - t0 )) s"
  echo "closedloop $name: $(( $(date +%s) - t0 )) s"
  if [ -f "$OUT/$name.txt" ]; then
    echo "@@CL-RESULT $name"; cat "$OUT/$name.txt"; echo "@@CL-END"
  fi
  if [ -f "$OUT/$name-telemetry.csv" ]; then
    echo "@@CL-TELEMETRY $name"; gzip -c "$OUT/$name-telemetry.csv" | base64; echo "@@CL-END"
  fi
done <"$S/tools/closedloop/runs.txt"
"$B/tools/closedloop/delta-closedloop" table "$OUT"/*.txt || { echo "FAIL: a ratio target is missed or a run is missing"; rc=1; }
exit $rc
