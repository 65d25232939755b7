# Fault-injection scenarios on a kernel CAN bus (POSIX sh, busybox ash in the guest):
#   . "$DELTA_SOURCE_DIR/tests/vcan_faults/lib.sh"
# One scenario = deltactd (SYNC consumer, 4 ms cycles) + delta-sync (lock-step SYNC clock:
# the next SYNC once the cycle's TPDOs and RPDOs are on the node's bus, or after a 100 ms
# stall) + delta-simdrive --lockstep (four CiA 402 drives, per-axis inertia plant started
# where the trajectory starts; one cycle of motion per SYNC) [+ delta-canbridge between
# the node's bus and the drives' bus] [+ delta-replay as the pose source] + candump -L on
# each bus. Lock-step because a loaded TCG guest cannot hold a real-time 4 ms cycle (the
# node's cycle there overruns by tens of ms); the configuration is tests/vcan_faults/
# faults.yaml (1 s heartbeat time-outs both ways); then delta-capture checks each capture against the node's YAML (every
# setpoint finite and within the limits; after the stop event nothing enables and every
# drive reaches a safe state within the bound). Each fault prints one line
#   RELIABILITY-FAULT<TAB>name<TAB>fault<TAB>safe state<TAB>unsafe frames (n)<TAB>ok|FAILED
# that tools/reliability.sh turns into the table.
#
# The trajectory: tests/vcan_faults/trajectory.csv (tools/faults/make-trajectory.sh), 1.6 s
# around the home pose (0, 0, -0.7556) m, from rest to rest, peak speed about 0.1 m/s:
# gentle, so that what a test sees is the fault. Shorter ones (make-trajectory.sh 0.8 / 0.4)
# for the scenarios whose fault comes at once: trajectory-short.csv (0.8 s, 200 cycles: the
# random losses, the babbling sender) and trajectory-0.4.csv (0.4 s, 100 cycles: the other
# bus faults, the pose stream faults at set 50); a longer one, trajectory-6.csv (6 s, 1500
# cycles), where the fault is timed on the wall clock (the heartbeat time-out) and the
# scenario ends when it came.
#
# No verdict depends on how fast the machine runs: a fault is injected once the capture
# shows the run's own progress (SYNC cycles since the node was ready), and every wait ends
# on what it waits for or at a bound in SYNC cycles (vcan_wait_cycles), never at a delay.
# The SYNC clock is paced to the period (--min-cycle-us): lock-step never runs faster than
# the wall clock the heartbeats and their time-outs are timed on.
set -u
. "$DELTA_VCAN_TOOLS/lib.sh"
FB=${DELTA_BUILD_DIR:?} FS=${DELTA_SOURCE_DIR:?}
NODE=$FB/src/app/deltactd/deltactd
SIMD=$FB/src/app/delta-simdrive/delta-simdrive
REPLAY=$FB/src/app/delta-replay/delta-replay
MODEL=$FB/src/app/delta-model/delta-model
SYNCCLK=$FB/src/app/delta-sync/delta-sync
BRIDGE=$FB/tools/faults/delta-canbridge
CAPTURE=$FB/tools/capture/delta-capture
NIF=$VCAN0          # the node's bus
DIF=$VCAN0          # the drives' bus (another one behind a bridge)
FAULT_RC=0
PERIOD_S=0.004

fail() { echo "FAIL: $*"; FAULT_RC=1; }
FAULT_T0=$(cut -d' ' -f1 /proc/uptime)
# say TEXT: a progress line, with the seconds since the scenario began.
say() { echo "faults: [$(awk -v a="$FAULT_T0" -v b="$(cut -d' ' -f1 /proc/uptime)" 'BEGIN { printf "%.1f", b - a }') s] $*"; }

# fault_result NAME FAULT SAFE UNSAFE OK(0|1)
fault_result() {
  r=ok
  [ "$5" -eq 0 ] || { r=FAILED; FAULT_RC=1; }
  printf 'RELIABILITY-FAULT\t%s\t%s\t%s\t%s\t%s\n' "$1" "$2" "$3" "$4" "$r"
}

# fault_config TRAJ [SED_EXPR...] > YAML: tests/vcan_faults/faults.yaml with the pose
# input from the trajectory file, then the scenario's own sed expressions.
fault_config() {
  traj=$1
  shift
  sed -e "s|^  file: TRAJECTORY |  file: \"$traj\" |" "$@" "$FS/tests/vcan_faults/faults.yaml"
}

# fault_q0 YAML TRAJ: the joint angles at the trajectory's first sample (delta-model IK),
# for delta-simdrive --initial-q.
fault_q0() {
  head -n 6 "$2" >q0-in.csv  # the header and five samples (delta-model estimates derivatives) (later ones may be unreachable)
  "$MODEL" --config "$1" --in q0-in.csv --out q0.csv >/dev/null 2>&1 || { echo "0,0,0,0"; return 1; }
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i }
           NR == 2 { printf "%.17g,%.17g,%.17g,%.17g", $c["q1"], $c["q2"], $c["q3"], $c["q4"] }' q0.csv
}

# fault_bus IFNAME: a fresh classic vcan interface (the drives' side of a bridge).
fault_bus() {
  ip link del dev "$1" 2>/dev/null
  ip link add dev "$1" type vcan && ip link set "$1" mtu 16 && ip link set "$1" up
}

# fault_wait_log FILE TEXT TIMEOUT_S: wait until FILE contains TEXT.
fault_wait_log() {
  _end=$(($(fault_now) + $3))
  while ! grep -q "$2" "$1" 2>/dev/null; do
    [ "$(fault_now)" -lt "$_end" ] || return 1
    sleep 0.1
  done
}

# fault_now: whole seconds of /proc/uptime (monotonic).
fault_now() { cut -d. -f1 /proc/uptime; }

# fault_start_drives ARGS...: delta-simdrive on $DIF with the node's drives (YAML in
# $CFG) and the trajectory's start angles; waits for the four boot-up frames.
fault_start_drives() {
  before=$(vcan_receivers "$DIF")
  "$SIMD" --iface "$DIF" --node-config "$CFG" --initial-q "$Q0" --rate 2000 --lockstep "$@" >simdrive.log 2>&1 &
  SIMD_PID=$!
  vcan_wait_receivers "$DIF" $((before + 1)) || fail "delta-simdrive does not listen"
  say "drives started"
}

# fault_start_bridge A2B B2A: delta-canbridge between $NIF and $DIF, frames passing
# unchanged until SIGUSR1 (fault_arm_bridge): the drives boot through a clean line, the
# faults hit a running system.
fault_start_bridge() {
  bn=$(vcan_receivers "$NIF") bd=$(vcan_receivers "$DIF")
  "$BRIDGE" --a "$NIF" --b "$DIF" --a2b "$1" --b2a "$2" --seed "${FAULT_SEED:-1}" --arm-on-signal >bridge.out 2>bridge.err &
  BRIDGE_PID=$!
  vcan_wait_receivers "$NIF" $((bn + 1)) && vcan_wait_receivers "$DIF" $((bd + 1)) || fail "bridge does not listen"
}

# fault_start_node [ARGS...]: deltactd on $NIF with $CFG (node.log), and the lock-step
# SYNC clock (sync.log): the next SYNC once the drives' TPDOs and the node's RPDOs of the
# cycle (and $FAULT_SYNC_WAIT: ",ID:LEN,...") are on the bus, each with its length (6 bytes:
# the CSP mappings of faults.yaml). A locked cycle with a frame missing (lost on the line,
# or its sender gone) is closed at a bound: 4 x the longest of the last 64 complete
# cycles, at least FAULT_LOST_MIN_MS (20), at most FAULT_STALL_MS (200); FAULT_STALL_CYCLES
# (5) such cycles in a row are a stall. Before the first complete cycle (boot, enabling)
# and after a stall delta-sync runs freely, one SYNC per FAULT_FREE_US (100 ms): far
# slower than the 4 ms period, since a free-running 4 ms SYNC outruns the node and the
# drives in a TCG guest (tens of ms per cycle there) and the node then, rightly, sees
# four cycles without feedback and disables everything while enabling.
fault_start_node() {
  NODE_T0=$(cut -d' ' -f1 /proc/uptime)
  "$SYNCCLK" --iface "$NIF" --period-us "${FAULT_FREE_US:-100000}" --stall-ms "${FAULT_STALL_MS:-200}" \
    --lost-min-ms "${FAULT_LOST_MIN_MS:-20}" --lost-factor 4 --stall-cycles "${FAULT_STALL_CYCLES:-5}" \
    --min-cycle-us "${FAULT_MIN_CYCLE_US:-4000}" \
    --wait 0x181:6,0x182:6,0x183:6,0x184:6,0x281:6,0x282:6,0x283:6,0x284:6,0x201:6,0x202:6,0x203:6,0x204:6,0x301:6,0x302:6,0x303:6,0x304:6${FAULT_SYNC_WAIT:-} \
    >sync.log 2>&1 &
  SYNC_PID=$!
  "$NODE" --config "$CFG" --iface "$NIF" --lockstep-sync-consumer "$@" >node.log 2>&1 &
  NODE_PID=$!
}

# fault_moving_before MARKER LOG: RPDO payload changes (any drive) in the 5 SYNC cycles
# before the marker frame 1FFFFFF0#MARKER: the robot was moving when the fault came.
fault_moving_before() {
  awk -v m="1FFFFFF0#$1" '$3 ~ /^080#/ { c++ } { split($3, f, "#") }
       f[1] ~ /^[2345]0[1-4]$/ { if ((f[1] in last) && last[f[1]] != f[2]) ch[c]++; last[f[1]] = f[2] }
       $3 == m { n = 0; for (k = c - 4; k <= c; k++) n += ch[k]; print n + 0; exit }' "$2"
}

# fault_since T0: seconds since the /proc/uptime value T0.
fault_since() { awk -v a="$1" -v b="$(cut -d' ' -f1 /proc/uptime)" 'BEGIN { printf "%.2f", b - a }'; }

# fault_stop_node: SIGTERM, wait; NODE_RC = its exit status.
fault_stop_node() {
  kill -TERM "$NODE_PID" 2>/dev/null
  wait "$NODE_PID"
  NODE_RC=$?
}

# fault_stop_all: node (if still running), bridge, drives, captures.
fault_stop_all() {
  if kill -0 "$NODE_PID" 2>/dev/null; then fault_stop_node; fi
  sleep 0.1
  [ -n "${SYNC_PID:-}" ] && { kill -TERM "$SYNC_PID" 2>/dev/null; wait "$SYNC_PID"; }
  [ -n "${BRIDGE_PID:-}" ] && { kill -TERM "$BRIDGE_PID" 2>/dev/null; wait "$BRIDGE_PID"; }
  kill -TERM "$SIMD_PID" 2>/dev/null
  wait "$SIMD_PID"
  vcan_stop_candump
  [ -n "${DUMP2_PID:-}" ] && { kill "$DUMP2_PID" 2>/dev/null; wait "$DUMP2_PID" 2>/dev/null; vcan_sort_capture drives-bus.log; }
}

# fault_setup NAME [SED_EXPR...]: work files for one scenario in ./NAME/, trajectory,
# configuration, start angles, capture(s) started. Sets CFG, TRAJ, Q0.
fault_setup() {
  FNAME=$1
  shift
  mkdir -p "$FNAME"
  cd "$FNAME" || exit 1
  TRAJ=${FAULT_TRAJ:-$FS/tests/vcan_faults/trajectory.csv}
  CFG=$PWD/node.yaml
  fault_config "$TRAJ" "$@" >"$CFG"
  Q0=$(fault_q0 "$CFG" "$TRAJ") || fail "no start angles from delta-model"
  say "$FNAME: start angles $Q0"
  BRIDGE_PID= DUMP2_PID= SYNC_PID=
  vcan_start_candump "$NIF" bus.log || fail "candump does not start"
  if [ "$DIF" != "$NIF" ]; then
    _b=$(vcan_receivers "$DIF")
    candump -L "$DIF" >drives-bus.log 2>/dev/null &
    DUMP2_PID=$!
    vcan_wait_receivers "$DIF" $((_b + 1)) || fail "candump on $DIF does not start"
  fi
}

# fault_capture LOG ARGS...: delta-capture; CAPTURE lines into capture.txt (appended per
# call into LOG.capture); sets CAP_UNSAFE, CAP_SAFE (cycles or -1), CAP_VIOL, CAP_RC,
# CAP_HOLD (hold_cycles, -1 without --hold-from).
fault_capture() {
  _log=$1
  shift
  "$CAPTURE" "$_log" --config "$CFG" "$@" >"$_log.capture" 2>&1
  CAP_RC=$?
  CAP_UNSAFE=$(awk -F'\t' '$1 == "CAPTURE" && $2 == "unsafe_frames" { print $3 }' "$_log.capture")
  CAP_SAFE=$(awk -F'\t' '$1 == "CAPTURE" && $2 == "safe_state_cycles" { print $3 }' "$_log.capture")
  CAP_VIOL=$(awk -F'\t' '$1 == "CAPTURE" && $2 == "violations" { print $3 }' "$_log.capture")
  CAP_HOLD=$(awk -F'\t' '$1 == "CAPTURE" && $2 == "hold_cycles" { print $3 }' "$_log.capture")
  CAP_UNSAFE=${CAP_UNSAFE:--1} CAP_SAFE=${CAP_SAFE:--1} CAP_VIOL=${CAP_VIOL:--1} CAP_HOLD=${CAP_HOLD:--1}
  if [ "$CAP_RC" -ne 0 ]; then
    echo "--- delta-capture $_log $* (exit status $CAP_RC)"
    grep -v "^CAPTURE" "$_log.capture" | tail -n 30
    grep "^CAPTURE.*\(violations\|unsafe\|event\|safe_state\)" "$_log.capture"
  fi
}

# fault_show: the end of the logs (on failure).
fault_show() {
  echo "--- node.log"; tail -n 30 node.log
  echo "--- simdrive.log"; tail -n 20 simdrive.log
  [ -f bridge.out ] && { echo "--- bridge"; cat bridge.err bridge.out; }
  [ -f sync.log ] && { echo "--- delta-sync"; cat sync.log; }
}

# fault_node_state_seq: the node's state sequence from its log, e.g. idle>booting>...
fault_states() {
  sed -n 's/.*state \([0-9]\) -> \([0-9]\).*/\1 \2/p' node.log |
    awk 'BEGIN { n = split("idle booting enabling running stopping stopped fault", nm, " ") }
         NR == 1 { s = nm[$1 + 1] } { s = s ">" nm[$2 + 1] } END { print s }'
}
