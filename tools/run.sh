#!/usr/bin/env bash
# tools/run.sh: the main job. The controller node in closed loop against four simulated
# CiA 402 drives moving the rigid-body MuJoCo delta robot (true payload 0.5 kg), on the
# report's test trajectory (50)-(52) entered with a 1 s ramp from rest, for every run of
# tools/closedloop/runs.txt (no feedforward, velocity feedforward, computed-torque
# feedforward at model levels 0..3, CST computed torque, payload belief -10 %):
#
#   1. set-up (tools/setup.sh: Debian packages, idempotent) and build (build/)
#   2. the runs in one process each (delta-closedloop sim: loopback bus, lock-step,
#      simulated clock; a few seconds each)
#   3. the same runs on a kernel CAN bus (vcan) as separate processes (delta-simdrive,
#      deltactd, delta-sync, candump), in lock-step: natively if this kernel has vcan,
#      else in a QEMU guest (tools/vcan/run-suite.sh with only this test)
#   4. identification in simulation (tools/ident/demo.sh, out/ident): a robot 15-30 % off
#      the configuration with joint friction, excited, identified (delta-ident), the closed
#      loop on held-out trajectories with the nominal, identified and true parameters, and
#      a 0.5 kg pick with the payload estimated online; its tables
#   5. the tables (RMS / max Cartesian path error, peak torque, the issue's ratios) and
#      the plots in out/ (tools/plots/telemetry.py), the model figures (tools/figures.sh)
#
#   bash tools/run.sh [--duration S] [--ramp S] [--drive-rate HZ] [--no-vcan] [--no-ident] [--no-figures]
#     --duration S      trajectory length with the ramp (default 0.8 s, the guest's budget;
#                       --duration 4 --ramp 1 --drive-rate 8000 is the full in-process bench)
#     --ramp S          ramp from rest (default 0.5 s)
#     --drive-rate HZ   the simulated drives' loop and plant substep rate (default 2000)
#     --no-ident        leave out the identification (tools/ident/demo.sh runs it alone)
# Environment: DELTA_BUILD_DIR (build), DELTA_JOBS (nproc), DELTA_VCAN_MODE (auto).
# Exit status: 0 when every run completed and passed its checks (the table says whether
# the ratio targets are met), 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
DUR=0.8 RATE=2000 RAMP=0.5 VCAN=1 FIGS=1 IDENT=1
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) DUR=$2; shift 2 ;;
    --drive-rate) RATE=$2; shift 2 ;;
    --ramp) RAMP=$2; shift 2 ;;
    --no-vcan) VCAN=0; shift ;;
    --no-ident) IDENT=0; shift ;;
    --no-figures) FIGS=0; shift ;;
    *) echo "run.sh: unknown argument $1 (--duration S, --ramp S, --drive-rate HZ, --no-vcan, --no-ident, --no-figures)" >&2; exit 2 ;;
  esac
done
BUILD=${DELTA_BUILD_DIR:-build}
JOBS=${DELTA_JOBS:-$(nproc)}
OUT=$ROOT/out
say() { echo "== run.sh: $*"; }
rc=0

say "set-up (Debian packages)"
bash tools/setup.sh
say "build in $BUILD"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$BUILD" -j "$JOBS" --target delta-closedloop deltactd delta-simdrive delta-sync delta-model delta-ident
BUILD=$(cd "$BUILD" && pwd)
CL=$BUILD/tools/closedloop/delta-closedloop
mkdir -p "$OUT/closedloop/inprocess" "$OUT/closedloop/vcan" "$OUT/plots"

say "closed loop in one process per run (lock-step on a simulated clock)"
inproc=()
while read -r name mode red belief; do
  case "$name" in ''|'#'*) continue ;; esac
  d=$OUT/closedloop/inprocess
  t0=$(date +%s)
  rm -f "$d/$name.txt" "$d/$name-telemetry.csv"
  if "$CL" sim --config config/closedloop/closedloop.yaml --name "$name" --mode "$mode" --reduction "$red" \
      --belief "$belief" --duration "$DUR" --drive-rate "$RATE" --ramp "$RAMP" --trajectory "$d/$name-trajectory.csv" \
      --telemetry "$d/$name-telemetry.csv" --result "$d/$name.txt" >/dev/null 2>"$d/$name.err"; then
    say "  $name ($mode, level $red, belief $belief kg): RMS $(awk -F= '$1 == "rms_m" { printf "%.4f mm", 1e3 * $2 }' "$d/$name.txt"), $(( $(date +%s) - t0 )) s"
  else
    say "  $name FAILED: $(tail -n 3 "$d/$name.err")"
    rc=1
  fi
  [ -f "$d/$name.txt" ] && inproc+=("$d/$name.txt")
done <tools/closedloop/runs.txt
echo
say "table (in process)"
"$CL" table --out "$OUT/closedloop/inprocess.md" "${inproc[@]}" || true
echo

vcan_tel=()
if [ "$VCAN" = 1 ]; then
  say "closed loop on vcan, separate processes in lock-step (QEMU guest if this kernel has no vcan; minutes:"
  say "  each run and its progress are shown as the guest runs them)"
  man=$BUILD/closedloop-manifest.sh
  printf "vcan_test 'closedloop_vcan' '1500' '%s' '%s' '%s' '%s'\n" "$ROOT/tests/closedloop/closedloop_vcan.sh" "$DUR" "$RATE" "$RAMP" >"$man"
  res=$BUILD/closedloop-vcan-results
  if bash tools/vcan/run-suite.sh --manifest "$man" --out "$res" --build "$BUILD" --source "$ROOT"; then :; fi
  log=$res/tests/closedloop_vcan.log
  if [ -f "$log" ]; then
    # Figures and telemetry of each run from the log (a guest's files do not come back);
    # nothing left from an earlier run.
    rm -f "$OUT"/closedloop/vcan/*.txt "$OUT"/closedloop/vcan/*-telemetry.csv "$OUT"/closedloop/vcan/*.b64
    awk -v dir="$OUT/closedloop/vcan" '
      /^@@CL-RESULT / { f = dir "/" $2 ".txt"; printf "" > f; mode = "r"; next }
      /^@@CL-TELEMETRY / { f = dir "/" $2 "-telemetry.b64"; printf "" > f; mode = "t"; next }
      /^@@CL-END/ { close(f); mode = ""; next }
      mode != "" { print >> f }' "$log"
    for b in "$OUT"/closedloop/vcan/*-telemetry.b64; do
      [ -e "$b" ] || continue
      base64 -d <"$b" | gunzip >"${b%.b64}.csv" && rm -f "$b"
    done
    grep -E "^(FAIL|closedloop |delta-sync:)" "$log" || true
    read -r vrc _ <"$res/tests/closedloop_vcan.rc" || vrc=1
    [ "$vrc" = 0 ] || { say "the vcan closed-loop test failed (status $vrc): $log"; rc=1; }
    res_files=("$OUT"/closedloop/vcan/*.txt)
    if [ -e "${res_files[0]}" ]; then
      echo
      say "table (vcan)"
      "$CL" table --out "$OUT/closedloop/vcan.md" "${res_files[@]}" || true
    fi
    # plots of the runs that completed (a failed run leaves telemetry without a trajectory)
    for t in "$OUT"/closedloop/vcan/*-telemetry.csv; do
      n=$(basename "$t" -telemetry.csv)
      [ -f "$OUT/closedloop/vcan/$n.txt" ] && vcan_tel+=("$n=$t")
    done
  else
    say "the vcan suite did not run: see $res"
    rc=1
  fi
fi

if [ "$IDENT" = 1 ]; then
  say "identification in simulation (tools/ident/demo.sh: excite, fit, closed loop before and after, payload pick)"
  rm -rf "$OUT/ident"
  # at its own settings (drives at 8 kHz, 20 s of excitation: about 90 s), not --drive-rate's
  bash tools/ident/demo.sh --build "$BUILD" "$OUT/ident" ||
    { say "the identification demonstration failed: see $OUT/ident"; rc=1; }
  echo
fi

say "plots in $OUT/plots"
specs=()
if [ ${#vcan_tel[@]} -gt 0 ]; then
  specs=("${vcan_tel[@]}")
else
  for t in "$OUT"/closedloop/inprocess/*-telemetry.csv; do
    n=$(basename "$t" -telemetry.csv)
    [ -f "$OUT/closedloop/inprocess/$n.txt" ] && specs+=("$n=$t")
  done
fi
# On trajectory time (cycle x the bench's period), not the telemetry's t_s: in the guest
# t_s is the wall clock of a lock-step run, many times longer than the trajectory.
PERIOD_S=$(awk '$1 == "period_us:" { printf "%.9g", $2 * 1e-6; exit }' config/closedloop/closedloop.yaml)
if [ ${#specs[@]} -gt 0 ]; then
  /usr/bin/python3 tools/plots/telemetry.py --ramp "$RAMP" --period "${PERIOD_S:-0.004}" --out "$OUT/plots" "${specs[@]}" | sed 's/^/  /' ||
    { say "the plots failed"; rc=1; }
fi
if [ "$FIGS" = 1 ]; then
  say "model figures (tools/figures.sh)"
  DELTA_BUILD_DIR=$BUILD bash tools/figures.sh "$OUT/figures" | tail -n 20 || rc=1
fi
echo
say "done: tables in $OUT/closedloop/*.md and $OUT/ident/identification.md, plots in $OUT/plots, model figures in $OUT/figures"
exit $rc
