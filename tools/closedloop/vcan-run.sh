#!/bin/sh
# vcan-run.sh IFACE NAME MODE REDUCTION BELIEF OUTDIR [DURATION_S [DRIVE_RATE_HZ [RAMP_S]]]
#
# One closed-loop run on a kernel CAN bus (vcan), as separate processes, in lock-step:
#   delta-simdrive --lockstep --brake --plant delta         four CiA 402 drives moving the
#     --payload 0.5 --node-config RUN.yaml                  rigid MuJoCo robot (true payload),
#                                                           held by brakes until enabled
#                                                           (CLOSEDLOOP_SIMDRIVE_ARGS: others)
#   deltactd --lockstep-sync-consumer                       the node, one cycle per SYNC,
#                                                           pose input: the ramped-in test
#                                                           trajectory file (node's own source)
#   delta-sync --wait <TPDOs, RPDOs>                        the next SYNC once the cycle's
#                                                           frames are all on the bus
#   candump -L                                              the capture
# The node stops at the end of the trajectory (controlled stop); then SIGTERM: disable,
# exit. Leaves in OUTDIR: NAME.yaml, NAME-trajectory.csv, NAME-telemetry.csv, NAME-bus.log,
# NAME-deltactd.log, NAME.txt (the figures, delta-closedloop analyze). Exit status 0 if the
# run completed with the state sequence idle>booting>enabling>running>stopping>stopped>idle
# and the capture check passed. POSIX sh (busybox ash in the guest).
set -u
IF=$1 NAME=$2 MODE=$3 RED=$4 BELIEF=$5 OUT=$6 DUR=${7:-4} RATE=${8:-8000} RAMP=${9:-1}
B=${DELTA_BUILD_DIR:?} S=${DELTA_SOURCE_DIR:?}
CL=$B/tools/closedloop/delta-closedloop
SIMD=$B/src/app/delta-simdrive/delta-simdrive
NODE=$B/src/app/deltactd/deltactd
SYNC=$B/src/app/delta-sync/delta-sync
mkdir -p "$OUT"
rc=0
fail() { echo "FAIL $NAME: $*"; rc=1; }
say() { echo "closedloop $NAME: $*"; }

if ! "$SIMD" --help 2>&1 | grep -q -- "--plant"; then
  echo "FAIL $NAME: delta-simdrive has no --plant option (the MuJoCo delta plant); cannot run"
  exit 1
fi

"$CL" trajectory --out "$OUT/$NAME-trajectory.csv" --period 0.004 --ramp "$RAMP" --duration "$DUR" >/dev/null || exit 1
# the robot starts at rest where the trajectory starts
P0=$(awk -F, 'NR == 2 { printf "%.17g,%.17g,%.17g", $2, $3, $4 }' "$OUT/$NAME-trajectory.csv")
sh "$S/tools/closedloop/make-config.sh" "$MODE" "$RED" "$BELIEF" "$OUT/$NAME-trajectory.csv" >"$OUT/$NAME.yaml" || exit 1
# Until delta-sync locks (its first cycle with every --wait frame, once the node sends its
# RPDOs while enabling) it sends SYNC freely, one per PRELOCK_US of wall-clock time. In a
# loaded TCG guest a 4 ms pace outran the processes: the drives' TPDOs came late for four
# cycles and the node's feedback watchdog (3 cycles) faulted the run while enabling, or a
# CST robot, its brake released at zero torque, sagged for more cycles than in process.
# So the free SYNCs are paced slowly enough for each cycle to complete, and the watchdog
# gets 100 cycles for the free-running stretch (in lock-step every cycle's feedback is
# fresh: delta-sync waits for the TPDOs). The watchdog is the only key that differs from
# the in-process run of delta-closedloop sim. And once the drives answer SYNC, a free SYNC
# also waits for their TPDOs (--free-wait): a guest whose drives take longer than
# PRELOCK_US per cycle (MuJoCo's steps in TCG) would otherwise queue SYNCs in them, and the
# node's SDO requests of the boot behind those, until they time out.
PRELOCK_US=${CLOSEDLOOP_PRELOCK_US:-50000}
sed -i 's/^  feedback_timeout_cycles: .*/  feedback_timeout_cycles: 100/' "$OUT/$NAME.yaml"
grep -q '^  feedback_timeout_cycles: 100$' "$OUT/$NAME.yaml" || { echo "FAIL $NAME: no feedback_timeout_cycles in the bench file"; exit 1; }

case "$MODE" in
  cst_*) WAIT=0x181,0x182,0x183,0x184,0x281,0x282,0x283,0x284,0x201,0x202,0x203,0x204 ;;
  *) WAIT=0x181,0x182,0x183,0x184,0x281,0x282,0x283,0x284,0x201,0x202,0x203,0x204,0x301,0x302,0x303,0x304 ;;
esac

. "$DELTA_VCAN_TOOLS/lib.sh"
vcan_start_candump "$IF" "$OUT/$NAME-bus.log" || exit 1
# CLOSEDLOOP_SIMDRIVE_ARGS: the drives' enabling and brakes (default --brake, the whole
# robot held until every drive is enabled; e.g. --axis-brakes --enable-delay 3:200).
# shellcheck disable=SC2086
"$SIMD" --iface "$IF" --node-config "$OUT/$NAME.yaml" --lockstep ${CLOSEDLOOP_SIMDRIVE_ARGS:---brake} --plant delta \
  --payload 0.5 --initial-pose "$P0" --rate "$RATE" 2>"$OUT/$NAME-simdrive.log" &
sim=$!
# The node once the drives are there: delta-simdrive listening and its four boot-up frames
# on the bus (building the MuJoCo robot takes seconds in a guest; a node started before
# would meet drives that boot in the middle of its own boot).
_e=$(($(date +%s) + 120))
until [ "$(grep -c " $IF 70[1-4]#00" "$OUT/$NAME-bus.log" 2>/dev/null)" -ge 4 ] || [ "$(date +%s)" -ge $_e ]; do
  kill -0 $sim 2>/dev/null || break
  sleep 0.2
done
[ "$(grep -c " $IF 70[1-4]#00" "$OUT/$NAME-bus.log" 2>/dev/null)" -ge 4 ] || fail "the drives did not boot within 120 s"
"$SYNC" --iface "$IF" --wait "$WAIT" --period-us "$PRELOCK_US" --stall-ms 5000 --free-wait >"$OUT/$NAME-sync.log" 2>&1 &
syn=$!
"$NODE" --config "$OUT/$NAME.yaml" --iface "$IF" --telemetry "$OUT/$NAME-telemetry.csv" \
  --lockstep-sync-consumer >"$OUT/$NAME-deltactd.log" 2>&1 &
node=$!
say "drives $sim, SYNC clock $syn, node $node"

# Wait for the end of the controlled stop at the end of the trajectory. The guards against a
# hung run are the run's own progress, not a time: it fails when no SYNC came for STALL_S
# (60 s) of wall clock, or when twice the trajectory's cycles and 1000 more (the boot's
# free-running SYNCs) have passed without its end; the cycle itself never waits on the
# clock. Progress every 10 s:
# the cycles run (SYNCs) of the trajectory's, to the log and to the suite's runner
# (vcan_progress: tools/run.sh shows it while the guest runs).
STALL_S=${CLOSEDLOOP_STALL_S:-60}
CYCLES=$(($(wc -l <"$OUT/$NAME-trajectory.csv") - 1))
t0=$(date +%s) next=10 last_syncs=0 last_t=$(date +%s)
while ! grep -q "controlled stop complete" "$OUT/$NAME-deltactd.log" 2>/dev/null; do
  if ! kill -0 $node 2>/dev/null; then fail "deltactd ended early"; break; fi
  # A fault ends the run at once (the node would wait for a reset).
  if grep -q 'state [0-9] -> 6 ' "$OUT/$NAME-deltactd.log" 2>/dev/null; then fail "the node faulted"; break; fi
  el=$(( $(date +%s) - t0 ))
  if [ $el -ge $next ]; then
    n=$(vcan_syncs "$OUT/$NAME-bus.log")
    [ "$n" -ne "$last_syncs" ] && { last_syncs=$n; last_t=$(date +%s); }
    if [ $(( $(date +%s) - last_t )) -ge "$STALL_S" ]; then fail "no SYNC for $STALL_S s ($n so far): the run hangs"; break; fi
    if [ "$n" -gt $((2 * CYCLES + 1000)) ]; then fail "no end of the trajectory after $n SYNC cycles (it has $CYCLES)"; break; fi
    vcan_progress "closedloop $NAME: $el s, $n SYNC cycles (trajectory $CYCLES), $(wc -l <"$OUT/$NAME-telemetry.csv" 2>/dev/null || echo 0) telemetry rows"
    next=$((next + 10))
  fi
  sleep 0.5
done
kill -TERM $node 2>/dev/null
wait $node
nrc=$?
[ $nrc -eq 0 ] || fail "deltactd exited with $nrc"
kill -TERM $syn 2>/dev/null
wait $syn
# Three more SYNCs so the drives' TPDOs show the state they were left in (disabled).
for k in 1 2 3; do cansend "$IF" 080# && sleep 0.3; done
kill -TERM $sim 2>/dev/null
wait $sim
vcan_stop_candump

# State sequence from the node's log ("state A -> B").
states=$(sed -n 's/.*state \([0-9]\) -> \([0-9]\).*/\1 \2/p' "$OUT/$NAME-deltactd.log" |
  awk 'BEGIN { n = split("idle booting enabling running stopping stopped fault", nm, " ") }
       NR == 1 { s = nm[$1 + 1] } { s = s ">" nm[$2 + 1] } END { print s }')
[ "$states" = "idle>booting>enabling>running>stopping>stopped>idle" ] || fail "state sequence '$states'"
# CSP drives interpolating towards the latched target (linear, the default, or cubic): the
# node's q_d is one period further on; hold drives' half a period (counted as none)
QLEAD=0
case "$MODE" in csp_*) grep -q 'interpolation: hold' "$OUT/$NAME.yaml" || QLEAD=1 ;; esac
"$CL" analyze --name "$NAME" --mode "$MODE" --reduction "$RED" --belief "$BELIEF" --ramp "$RAMP" --q-lead "$QLEAD" \
  --trajectory "$OUT/$NAME-trajectory.csv" --telemetry "$OUT/$NAME-telemetry.csv" \
  --capture "$OUT/$NAME-bus.log" --states "$states" --result "$OUT/$NAME.txt" || fail "analysis or capture check"
cat "$OUT/$NAME-sync.log"
[ $rc -eq 0 ] || { echo "--- deltactd"; tail -n 25 "$OUT/$NAME-deltactd.log"; echo "--- delta-simdrive"; tail -n 15 "$OUT/$NAME-simdrive.log"; }
exit $rc
