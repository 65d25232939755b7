#!/usr/bin/env bash
# tools/ident/demo.sh [options] OUTDIR
#
# Identification shown end to end, in simulation, with the closed-loop bench
# (delta-closedloop sim: the node, four simulated CiA 402 drives, the rigid MuJoCo robot):
#
#   for each seed: a robot that is not the configuration (delta-ident draw: every inertial
#   parameter 15-30 % off, reflected motor inertia added, joint friction of ~2 % of the
#   peak torque) is the simulated robot (--plant-config);
#   1. excite: delta-ident excite writes an excitation trajectory for the nominal
#      configuration; the node runs it on the true robot (1 kHz CAN FD), its telemetry
#      (encoder counts and the drives' 0x6077 torque resolution as configured) is the data;
#   2. fit: delta-ident fit identifies the robot from that telemetry (model.shaft: rigid,
#      the simulated robot's structure) and predicts held-out runs of the true robot (the
#      report's trajectory and the pick-and-place cycle): the measured torque and the true
#      robot's model (--truth), identified beside nominal;
#   3. closed loop on the held-out trajectories, 1 kHz CAN FD and 250 Hz classic, CSP with
#      computed-torque feedforward: the controller given the nominal, the identified and
#      the true parameters;
#   then 4. the payload online: the pick-and-place cycle with 0.5 kg picked at a dwell and
#   released at a dwell at the other end some strokes later, 1 kHz, the identified robot of the first seed:
#   the controller believing 0 kg, estimating (report) and adapting (adapt).
#
# Options: --seeds "1 2 3" (default "1"), --excite S (excitation length, default 20),
#   --held S (report's trajectory length with its 0.5 s ramp, default 2), --drive-rate HZ
#   (default 8000), --build DIR (default build), --no-payload, --no-closed-loop,
#   --fourth-rated-torque MNM (the fourth axis' drive's rated torque 0x6076 [mN m], which
#   sets its 0x6077 resolution: 1 per mille of it times the gear; default the bench's 6000,
#   the cranks' motor, 0.06 N m steps at the joint for an axis of 5 N m at most).
# Leaves in OUTDIR: the configurations, trajectories, telemetry, each fit's report
# (sSEED/report/report.md with SVG plots) and OUTDIR/identification.md (the tables),
# which it prints. Exit status: 0 when every step ran (the tables say which targets are
# met), 1 when one failed.
set -euo pipefail
START=$(pwd)
SEEDS="1" EXD=20 HELD=2 DRATE=8000 BUILD=${DELTA_BUILD_DIR:-} OUT= PAYLOAD=1 CLOSED=1 PHI_RATED=
while [ $# -gt 0 ]; do
  case "$1" in
    --seeds) SEEDS=$2; shift 2 ;;
    --excite) EXD=$2; shift 2 ;;
    --held) HELD=$2; shift 2 ;;
    --drive-rate) DRATE=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    --no-payload) PAYLOAD=0; shift ;;
    --no-closed-loop) CLOSED=0; shift ;;
    --fourth-rated-torque) PHI_RATED=$2; shift 2
      [[ $PHI_RATED =~ ^[1-9][0-9]*$ ]] || { echo "demo.sh: --fourth-rated-torque takes whole mN m, not '$PHI_RATED'" >&2; exit 2; } ;;
    -*) echo "demo.sh: unknown option $1" >&2; exit 2 ;;
    *) OUT=$1; shift ;;
  esac
done
[ -n "$OUT" ] || { echo "usage: demo.sh [--seeds LIST] [--excite S] [--held S] [--drive-rate HZ] OUTDIR" >&2; exit 2; }
absolute() { case "$1" in /*) echo "$1" ;; *) echo "$START/$1" ;; esac; }
OUT=$(absolute "$OUT")
cd "$(dirname "$0")/../.."
BUILD=$( [ -n "$BUILD" ] && absolute "$BUILD" || echo "$(pwd)/build")
CL=$BUILD/tools/closedloop/delta-closedloop
ID=$BUILD/src/app/delta-ident/delta-ident
for x in "$CL" "$ID"; do [ -x "$x" ] || { echo "demo.sh: $x not built" >&2; exit 1; }; done
mkdir -p "$OUT"
say() { echo "== ident: $*" >&2; }
key() { awk -F= -v k="$2" '$1 == k { print $2 }' "$1"; }
T0=$(date +%s)

# The nominal configuration at both rates: the bench's, with the shaft as the simulated
# robot has it; 1 kHz on CAN FD as tools/closedloop/rate-bench.sh sets it.
for R in 1000 250; do
  P=$((1000000 / R))
  fd=()
  [ "$R" = 1000 ] && fd=(-e "s|^  fd: .*|  fd: true\n  data_bitrate: 8000000\n  bus_load_ceiling: 0.9|")
  phi=()
  [ -n "$PHI_RATED" ] && phi=(-e "s|^\(  - {name: phi, node_id: 4, .*\)rated_torque: [0-9]*,|\1rated_torque: $PHI_RATED,|")
  sed -e "s|^  reduction: .*|  reduction: 0\n  shaft: rigid|" -e "s|^  period_us: .*|  period_us: $P|" "${fd[@]}" "${phi[@]}" \
      config/closedloop/closedloop.yaml >"$OUT/nominal-$R.yaml"
  grep -q "^  shaft: rigid" "$OUT/nominal-$R.yaml" || { echo "demo.sh: no model section to set the shaft" >&2; exit 1; }
  [ -z "$PHI_RATED" ] || grep -q "^  - {name: phi, node_id: 4, .*rated_torque: $PHI_RATED," "$OUT/nominal-$R.yaml" ||
    { echo "demo.sh: no fourth-axis drive line to set its rated torque" >&2; exit 1; }
  # held-out trajectories at the rate: the report's (ramped in from rest) and the pick-and-place cycle
  "$CL" trajectory --out "$OUT/report-$R.csv" --period "$(awk -v r=$R 'BEGIN { printf "%.17g", 1 / r }')" \
    --ramp 0.5 --duration "$HELD" >/dev/null
  "$CL" trajectory --out "$OUT/pp-$R.csv" --period "$(awk -v r=$R 'BEGIN { printf "%.17g", 1 / r }')" \
    --motion pick_place >/dev/null
done

sim() {  # sim NAME CONFIG PLANT TRAJECTORY DIR [extra...]: one in-process run, its result file
  local name=$1 cfg=$2 plant=$3 traj=$4 dir=$5
  shift 5
  "$CL" sim --config "$cfg" --plant-config "$plant" --trajectory-in "$traj" --name "$name" --mode csp_torque \
    --reduction 0 --belief 0 --payload 0 --ramp 0.5 --drive-rate "$DRATE" --trajectory "$dir/$name-trajectory.csv" \
    --telemetry "$dir/$name-telemetry.csv" --result "$dir/$name.txt" "$@" >"$dir/$name.log" 2>&1 ||
    { echo "demo.sh: run $name failed: $(tail -n 2 "$dir/$name.log")" >&2; return 1; }
}

rc=0
FITS=() LOOPS=()
for S in $SEEDS; do
  D=$OUT/s$S
  mkdir -p "$D"
  say "seed $S: the simulated robot (delta-ident draw)"
  for R in 1000 250; do "$ID" draw --config "$OUT/nominal-$R.yaml" --seed "$S" --out "$D/true-$R.yaml" >"$D/draw-$R.txt"; done
  say "seed $S: excitation (delta-ident excite) and its run on the true robot"
  "$ID" excite --config "$OUT/nominal-1000.yaml" --out "$D/excite.csv" --duration "$EXD" --seed "$S" >"$D/excite.txt" 2>"$D/excite.log"
  sim excite "$OUT/nominal-1000.yaml" "$D/true-1000.yaml" "$D/excite.csv" "$D" || rc=1
  for H in report pp; do sim "held-$H" "$OUT/nominal-1000.yaml" "$D/true-1000.yaml" "$OUT/$H-1000.csv" "$D" || rc=1; done
  say "seed $S: fit (delta-ident fit)"
  if "$ID" fit --config "$OUT/nominal-1000.yaml" --telemetry "$D/excite-telemetry.csv" --out "$D/ident-1000.yaml" \
      --report "$D/report" --validate "$D/held-report-telemetry.csv" --validate "$D/held-pp-telemetry.csv" \
      --truth "$D/true-1000.yaml" >"$D/fit.txt" 2>&1 &&
     "$ID" fit --config "$OUT/nominal-250.yaml" --telemetry "$D/excite-telemetry.csv" --out "$D/ident-250.yaml" \
      >/dev/null 2>&1; then
    FITS+=("$S")
  else
    echo "demo.sh: fit of seed $S failed: $(tail -n 3 "$D/fit.txt")" >&2
    rc=1
    continue
  fi
  [ "$CLOSED" = 1 ] || continue
  say "seed $S: closed loop on the held-out trajectories (nominal, identified, true parameters; 1 kHz FD, 250 Hz classic)"
  for R in 1000 250; do
    for H in report pp; do
      for C in nominal ident true; do
        case $C in nominal) cfg=$OUT/nominal-$R.yaml ;; ident) cfg=$D/ident-$R.yaml ;; true) cfg=$D/true-$R.yaml ;; esac
        sim "cl-$R-$H-$C" "$cfg" "$D/true-$R.yaml" "$OUT/$H-$R.csv" "$D" || rc=1
      done
    done
  done
  LOOPS+=("$S")
done

# ---------------------------------------------------------------- the tables
MD=$OUT/identification.md
{
  echo "### Identification: the base parameters (excitation $EXD s at 1 kHz, drives at $DRATE Hz, model.shaft: rigid)"
  echo
  echo "| seed | condition number | base parameters | largest error vs truth | residual RMS cranks [N m] |"
  echo "|---|---|---|---|---|"
  for S in "${FITS[@]}"; do
    f=$OUT/s$S/fit.txt
    cond=$(sed -n 's/.*condition number \([0-9.e+-]*\) (bound.*/\1/p' "$f" | head -n 1)
    nb=$(grep -c '^| .* \[.*\] | ' "$f" || true)
    worst=$(sed -n 's/^largest error of a fitted base parameter against the truth: \(.*\)$/\1/p' "$f")
    res=$(awk -F'|' '/^\| crank [123] \|/ { gsub(/ /, "", $3); s = s (s ? " / " : "") $3 } END { print s }' "$f")
    echo "| $S | $cond | $nb | $worst | $res |"
  done
  echo
  echo "Torque prediction on held-out runs of the true robot, E_max = max_t sum_i |tau_i - tau_i,ref| / max |tau_ref| (target <= 1 %):"
  echo
  echo "| seed | held-out run | identified vs measured | nominal vs measured | identified vs true model | nominal vs true model |"
  echo "|---|---|---|---|---|---|"
  for S in "${FITS[@]}"; do
    awk -F'|' -v s="$S" '/^\| held-[a-z]*-telemetry.csv \|/ {
      gsub(/ /, "", $2); n = $2; sub(/-telemetry.csv/, "", n); sub(/held-/, "", n)
      printf "| %s | %s | %s | %s | %s | %s |\n", s, (n == "pp" ? "pick-and-place" : "report (50)-(52)"), $3, $4, $7, $8 }' "$OUT/s$S/fit.txt"
  done
  if [ ${#LOOPS[@]} -gt 0 ]; then
    echo
    echo "Closed loop on the held-out trajectories (CSP + computed-torque feedforward, cubic drives): RMS path error [mm]"
    echo "with the controller given the nominal, the identified and the true parameters (target identified <= 1.2 x true):"
    echo
    echo "| seed | rate | trajectory | nominal | identified | true | identified / true | nominal / true |"
    echo "|---|---|---|---|---|---|---|---|"
    for S in "${LOOPS[@]}"; do
      for R in 1000 250; do
        for H in report pp; do
          d=$OUT/s$S
          n=$(key "$d/cl-$R-$H-nominal.txt" rms_m) i=$(key "$d/cl-$R-$H-ident.txt" rms_m) t=$(key "$d/cl-$R-$H-true.txt" rms_m)
          awk -v s="$S" -v r="$R" -v h="$H" -v n="$n" -v i="$i" -v t="$t" 'BEGIN {
            printf "| %s | %s | %s | %.5f | %.5f | %.5f | %.3f | %.3f |\n", s, (r == 1000 ? "1 kHz FD" : "250 Hz classic"),
              (h == "pp" ? "pick-and-place" : "report (50)-(52)"), 1e3 * n, 1e3 * i, 1e3 * t, i / t, n / t }'
        done
      done
    done
  fi
} >"$MD"

if [ "$PAYLOAD" = 1 ] && [ ${#FITS[@]} -gt 0 ]; then
  S=${FITS[0]}
  D=$OUT/payload
  mkdir -p "$D"
  say "payload: pick 0.5 kg at a dwell, release at a later one (1 kHz, identified robot of seed $S)"
  # The dwells of the pick-and-place cycle (stretches at rest after it moved): the pick at the
  # first dwell inside the path-error window (after the 0.5 s ramp), the release at the first
  # dwell at the other end of the stroke 1.2 s or more later (the payload carried across several
  # strokes, with motion left after the release for the estimate to return).
  read -r PICK PLACE < <(awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i; next }
    { v = sqrt($c["xd"]^2 + $c["yd"]^2 + $c["zd"]^2); t = $c["t"]
      if (v > 1e-9) { moved = 1; rest = 0; next }
      if (!moved || rest) next
      rest = 1
      if (pick == "" && t >= 0.5) { pick = t; side = $c["x"] > 0 }
      else if (pick != "" && place == "" && t >= pick + 1.2 && ($c["x"] > 0) != side) place = t }
    END { if (place != "") printf "%.6f %.6f\n", pick + 0.01, place + 0.01 }' "$OUT/pp-1000.csv") ||
    { echo "demo.sh: no pick and place dwells in $OUT/pp-1000.csv" >&2; exit 1; }
  SCHED="$PICK:0.5,$PLACE:0"
  for E in off report adapt; do
    sim "payload-$E" "$OUT/s$S/ident-1000.yaml" "$OUT/s$S/true-1000.yaml" "$OUT/pp-1000.csv" "$D" \
      --payload-schedule "$SCHED" --payload-estimation "$E" || rc=1
  done
  {
    echo
    echo "### The payload online (pick-and-place cycle, 0.5 kg picked at t = $PICK s, released at t = $PLACE s, 1 kHz)"
    echo
    echo "| control.payload_estimation | RMS path error [mm] | vs believing 0 kg | estimate within 5 % after motion starts [s] | below 0.025 kg after the release, after motion [s] | error at the release / end [kg] |"
    echo "|---|---|---|---|---|---|"
    r0=$(key "$D/payload-off.txt" rms_m)
    for E in off report adapt; do
      f=$D/payload-$E.txt
      awk -v e="$E" -v r="$(key "$f" rms_m)" -v r0="$r0" -v s1="$(key "$f" payload_settle1_s)" -v s2="$(key "$f" payload_settle2_s)" \
          -v e1="$(key "$f" payload_end_err1_kg)" -v e2="$(key "$f" payload_end_err2_kg)" 'BEGIN {
        printf "| %s | %.5f | %.3f | %s | %s | %s / %s |\n", e, 1e3 * r, r / r0, (s1 == "" ? "-" : s1), (s2 == "" ? "-" : s2),
          (e1 == "" ? "-" : e1), (e2 == "" ? "-" : e2) }'
    done
  } >>"$MD"
fi
echo "(tools/ident/demo.sh --seeds \"$SEEDS\" --excite $EXD --held $HELD --drive-rate $DRATE${PHI_RATED:+ --fourth-rated-torque $PHI_RATED}, $(date -u +%Y-%m-%d), $(( $(date +%s) - T0 )) s)" >>"$MD"
cat "$MD"
exit $rc
