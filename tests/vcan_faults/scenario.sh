#!/bin/sh
# scenario.sh NAME: one fault-injection scenario on a kernel CAN bus (lib.sh has the set-up:
# deltactd, delta-simdrive, optionally delta-canbridge and delta-replay, candump, then
# delta-capture on the captures). Each prints its RELIABILITY-FAULT line and exits 1 if
# an unsafe frame crossed the bus, the safe state was not reached within its bound, or the
# node did not do what the scenario expects of it (said per case below).
#
# Times: the node runs 4 ms cycles in lock-step (lib.sh); drives' heartbeats every 100 ms,
# the node's time-out on them 1 s; the drives watch the node's heartbeat with 1 s. "Safe" = every drive's
# statusword out of operation enabled, or a controlword without enable operation to it
# (delta-capture --expect-safe-within), counted in SYNC cycles from the event.
set -u
. "$DELTA_SOURCE_DIR/tests/vcan_faults/lib.sh"
NAME=$1

# The supervisor's boot time-out counts cycles (control.boot_timeout_ms / period): 50
# cycles here, 5 s of delta-sync's free-running 100 ms SYNCs before the bus is up.
BOOT_CYCLES="s|^  # boot_timeout_ms: 0 |  boot_timeout_ms: 200 |"

# The moment a fault is injected from the script: an extended-id marker frame on the node's
# bus (no CANopen node uses 29-bit identifiers; the node's filters drop it).
marker() { cansend "$NIF" 1FFFFFF0#$1; }
# marker_t LOG: seconds from the first frame of LOG to the first marker.
marker_t() {
  awk '{ t = substr($1, 2, length($1) - 2) } NR == 1 { t0 = t } $3 ~ /^1FFFFFF0#/ { printf "%.6f", t - t0; exit }' "$1"
}
# first_gap_t LOG: seconds from the first frame to the first SYNC after the marker whose
# cycle (up to the next SYNC) lacks the TPDO1 of one of the four drives (0x181..0x184):
# the first cycle a drive's feedback went missing.
first_gap_t() {
  awk '{ t = substr($1, 2, length($1) - 2) } NR == 1 { t0 = t } $3 ~ /^1FFFFFF0#/ { m = 1; next }
       !m { next }
       $3 ~ /^080#/ { if (st != "" && n < 4) { printf "%.6f", st - t0; exit } st = t; n = 0; delete seen; next }
       st != "" && $3 ~ /^18[1-4]#/ { id = substr($3, 1, 3); if (!(id in seen)) { seen[id] = 1; n++ } }' "$1"
}
# after_marker_t LOG REGEX: seconds from the first frame to the first frame matching REGEX
# after the marker.
after_marker_t() {
  awk -v re="$2" '{ t = substr($1, 2, length($1) - 2) } NR == 1 { t0 = t } $3 ~ /^1FFFFFF0#/ { m = 1 }
       m && $3 ~ re { printf "%.6f", t - t0; exit }' "$1"
}
# under_way N: wait until the trajectory is N SYNC cycles further on than now (the run's
# own progress, not a delay); a bus that stops ends the scenario.
under_way() {
  vcan_wait_syncs bus.log "$1" || { fail "the run does not advance ($1 SYNC cycles awaited)"; fault_stop_all; fault_show; exit 1; }
}
# signal_drives: once the trajectory is 50 cycles under way, a marker on the bus, then
# SIGUSR1 to delta-simdrive (--signal-*).
signal_drives() {
  under_way 50
  marker 01
  kill -USR1 "$SIMD_PID"
}
# check_moving: the robot was moving in the 5 cycles before marker 01 (the fault came
# mid-trajectory).
check_moving() {
  mv=$(fault_moving_before 01 bus.log)
  say "$NAME: ${mv:-?} RPDO changes in the 5 cycles before the fault"
  [ "${mv:-0}" -gt 0 ] || fail "the robot was not moving when the fault came (not mid-trajectory)"
}
# first_t LOG REGEX: seconds from the first frame to the first frame whose "ID#DATA" matches.
first_t() {
  awk -v re="$2" '{ t = substr($1, 2, length($1) - 2) } NR == 1 { t0 = t } $3 ~ re { printf "%.6f", t - t0; exit }' "$1"
}
# wait_end: until the node's trajectory ends (controlled stop complete), the node faults,
# or it exits; 1 after twice the trajectory's cycles and 500 SYNCs more (a bound in bus
# cycles, the boot's free-running SYNCs included) or a bus without SYNCs for 60 s.
ended() { grep -q "controlled stop complete\|-> 6 (0 idle" node.log 2>/dev/null || ! kill -0 "$NODE_PID" 2>/dev/null; }
wait_end() {
  vcan_wait_cycles bus.log $(($(wc -l <"$TRAJ") * 2 + 500)) ended
}
# ready: wait for the node's "ready" (every drive in operation enabled); a node that
# never gets there (it faults or exits: its own boot and enable time-outs decide, or 1000
# SYNC cycles pass) ends the scenario (nothing else it checks would mean anything).
ready() {
  vcan_wait_cycles bus.log 1000 'grep -q ": ready" node.log || ended'
  if ! grep -q ": ready" node.log; then
    fail "node not ready: $(grep -m1 "\[error\]" node.log)"
    fault_stop_all
    fault_show
    exit 1
  fi
  say "node ready $(fault_since "$NODE_T0") s after start"
}
tracked() { grep -q "controlled stop complete" node.log; }
# node_exit TIMEOUT_S: wait for the node to end by itself; NODE_RC = its exit status (-1:
# still running after the time-out, then stopped with SIGTERM).
node_exit() {
  _end=$(($(fault_now) + $1))
  while [ "$(fault_now)" -lt "$_end" ]; do
    _st=$(cut -d' ' -f3 "/proc/$NODE_PID/stat" 2>/dev/null)
    if [ -z "$_st" ] || [ "$_st" = Z ]; then break; fi
    sleep 0.1
  done
  _st=$(cut -d' ' -f3 "/proc/$NODE_PID/stat" 2>/dev/null)
  if [ -n "$_st" ] && [ "$_st" != Z ]; then
    fault_stop_node
    NODE_RC=-1
    return 1
  fi
  wait "$NODE_PID"
  NODE_RC=$?
}
# quiet_check NODES: the node left each of these drives quiet at its exit (its SDO
# 0x1016:1 = 0: the drive's consumer heartbeat of the node off, and NMT enter
# pre-operational in the capture), and none of them raised EMCY 0x8130 (heartbeat
# error) after it, the drives having run on past their consumer time (1 s here).
quiet_check() {
  for n in $1; do
    grep -q " 60$n#2316100100000000" bus.log || fail "node $n: no SDO write 0x1016:1 = 0 (consumer heartbeat off) in the capture"
    grep -q " 000#800$n" bus.log || fail "node $n: no NMT enter pre-operational in the capture"
    grep -q "node $n: EMCY 0x8130" simdrive.log && fail "node $n raised EMCY 0x8130 (heartbeat error) after the node's exit"
    grep -q "node $n: NMT pre-operational" simdrive.log || fail "node $n: not pre-operational by its own log"
  done
}
faulted() { grep -q -- "-> 6 (0 idle" node.log; }

# check_safe NAME FAULT BOUND EVENT [delta-capture options]: the node-side capture with
# --stopped-after EVENT --expect-safe-within BOUND; prints the RELIABILITY-FAULT line.
check_safe() {
  n=$1 f=$2 bound=$3 ev=$4
  shift 4
  fault_capture bus.log --stopped-after "$ev" --expect-safe-within "$bound" "$@"
  ok=0
  [ "$CAP_RC" -eq 0 ] || ok=1
  [ "$FAULT_RC" -eq 0 ] || ok=1
  fault_result "$n" "$f" "safe state after $CAP_SAFE cycles (bound $bound)" "$CAP_UNSAFE" "$ok"
}
# check_tracking NAME FAULT [delta-capture options]: the run went on; no unsafe frame.
check_tracking() {
  n=$1 f=$2
  shift 2
  fault_capture bus.log "$@"
  ok=0
  [ "$CAP_RC" -eq 0 ] || ok=1
  [ "$FAULT_RC" -eq 0 ] || ok=1
  fault_result "$n" "$f" "n/a: keeps tracking${TRACK_NOTE:-}" "$CAP_UNSAFE" "$ok"
}

# feedback_gaps LOG: per drive, the SYNC cycles after the marker whose TPDO1 (0x181..0x184)
# is missing in the node's capture, up to the last cycle that has all four (the node's
# shutdown ends the TPDOs): sets GAPS (cycles with some drive's feedback missing), GAP_RUN
# (the longest run of one drive's missing feedback, in cycles) and GAP_CYCLES (cycles
# looked at). The node holds a drive's last feedback for up to
# control.feedback_timeout_cycles (3) cycles and disables everything in the 4th.
feedback_gaps() {
  r=$(awk '$3 ~ /^1FFFFFF0#/ { m = 1; next } !m { next }
       $3 ~ /^080#/ { c++; next }
       c > 0 && $3 ~ /^18[1-4]#/ { seen[c, substr($3, 3, 1)] = 1 }
       END { last = 0
             for (k = 1; k <= c; k++) if (((k, 1) in seen) && ((k, 2) in seen) && ((k, 3) in seen) && ((k, 4) in seen)) last = k
             gaps = 0; worst = 0
             for (k = 1; k <= last; k++) {
               any = 0
               for (d = 1; d <= 4; d++) {
                 if ((k, d) in seen) run[d] = 0; else { run[d]++; any = 1; if (run[d] > worst) worst = run[d] } }
               gaps += any }
             printf "%d %d %d", gaps, worst, last }' "$1")
  GAPS=${r%% *} r=${r#* }
  GAP_RUN=${r%% *} GAP_CYCLES=${r#* }
}
# sync_count KEY: a count of delta-sync's exit lines (SYNC<TAB>KEY<TAB>N), 0 if none.
sync_count() { awk -F'\t' -v k="$1" '$1 == "SYNC" && $2 == k { n = $3 } END { print n + 0 }' sync.log; }

# sync_t LOG K: seconds from the first frame to the K-th SYNC after the first pose frame
# (counting the SYNC that the first pose set answers as 0): when set K of delta-replay's
# stream went out.
sync_t() {
  awk -v K="$2" '{ t = substr($1, 2, length($1) - 2) } NR == 1 { t0 = t }
       $3 ~ /^080#/ { ts = t; if (seen) { n++; if (n == K) { printf "%.6f", t - t0; exit } } }
       !seen && $3 ~ /^1F0#/ { seen = 1; n = 0; if (K == 0) { printf "%.6f", ts - t0; exit } }' "$1"
}
# after_syncs_t LOG N REGEX: seconds from the first frame to the first frame matching REGEX
# after N SYNCs (e.g. a drive's boot-up once the node runs).
after_syncs_t() {
  awk -v N="$2" -v re="$3" '{ t = substr($1, 2, length($1) - 2) } NR == 1 { t0 = t }
       $3 ~ /^080#/ { n++ } n >= N && $3 ~ re { printf "%.6f", t - t0; exit }' "$1"
}
# Run the node over the file trajectory on one bus with drive options; wait for the end.
drive_case() {
  fault_setup "$NAME"
  fault_start_drives "$@"
  fault_start_node
  ready
  case "$*" in *--signal-*) signal_drives ;; esac
  wait_end || fail "the node neither finished nor faulted"
}

# Bus faults: node on $VCAN0, drives on a bus of their own behind delta-canbridge.
bridge_case() {
  a2b=$1 b2a=$2
  DIF=vcanf1
  # 0.4 s, 100 cycles (BRIDGE_TRAJ: another file)
  FAULT_TRAJ=${BRIDGE_TRAJ:-$FS/tests/vcan_faults/trajectory-0.4.csv}
  fault_bus "$DIF" || { fail "cannot create $DIF"; return; }
  fault_setup "$NAME"
  fault_start_drives
  fault_start_bridge "$a2b" "$b2a"
  fault_start_node
  ready
  [ -z "${BRIDGE_ARM_CYCLES:-}" ] || under_way "$BRIDGE_ARM_CYCLES"
  marker 01
  kill -USR1 "$BRIDGE_PID"
  wait_end || fail "the node neither finished nor faulted"
  fault_stop_all
  cat bridge.out | grep -v "^BRIDGE"
  grep "^delta-sync: [0-9]" sync.log
  EV=$(marker_t bus.log)
}
# bridge_result NAME FAULT BOUND [EVENT]: tracked -> check_tracking; faulted ->
# check_safe, counted from EVENT (default quick-stop: the node's own first stop command;
# t=$EV: the moment the bridge was armed, i.e. the fault's start).
bridge_result() {
  n=$1 f=$2 bound=$3 bev=${4:-quick-stop}
  [ $# -ge 4 ] && shift 4 || shift 3
  if tracked; then
    say "$n: the node kept tracking to the end of the trajectory"
    check_tracking "$n" "$f" "$@"
  elif faulted; then
    say "$n: the node stopped (fault): $(grep -m1 "\[error\]" node.log | sed "s/.*\] \[error\] //")"
    check_safe "$n" "$f" "$bound" "$bev" "$@"
  else
    fail "neither tracked nor faulted"
    fault_result "$n" "$f" "neither" "?" 1
  fi
  # what reached the drives: nothing unsafe either
  fault_capture drives-bus.log
  [ "$CAP_UNSAFE" -eq 0 ] || fail "$CAP_UNSAFE unsafe frames on the drives' side"
}

# Pose stream faults: the node reads poses from the bus (delta-replay answers its SYNCs).
pose_case() {
  FAULT_SYNC_WAIT=,0x1F0:8,0x1F1:8,0x1F2:8,0x1F3:8  # the pose set answering each SYNC, too
  FAULT_TRAJ=$FS/tests/vcan_faults/trajectory-0.4.csv  # 0.4 s, 100 sets (the fault at set 50)
  fault_setup "$NAME" -e "s|^  source: file|  source: bus|"
  fault_start_drives
  fault_start_node
  ready
  "$REPLAY" --iface "$NIF" --csv "$TRAJ" --rate 250 "$@" >replay.log 2>&1 &
  RPID=$!
  wait_end || fail "the node neither finished nor stopped"
  sleep 0.3
  marker 02
  fault_stop_all
  kill "$RPID" 2>/dev/null
  wait "$RPID" 2>/dev/null
  cat replay.log
}
# rpdo_changes LOG T0 T1: RPDO byte changes (any drive) between T0 and T1 (s after the
# first frame): the node was moving the robot then.
rpdo_changes() {
  awk -v a="$2" -v b="$3" '{ t = substr($1, 2, length($1) - 2) } NR == 1 { t0 = t }
       { split($3, f, "#"); id = f[1] }
       id ~ /^[2345]0[1-4]$/ { if (t - t0 >= a && t - t0 < b && (id in last) && last[id] != f[2]) n++; last[id] = f[2] }
       END { print n + 0 }' "$1"
}
# pose_result NAME FAULT K BOUND EVENT MODE: the stream's fault at set K. The node must say
# so (EVENT, a text of its log), cross nothing unsafe (delta-capture), and have been
# moving the robot in the 5 cycles before; then MODE stop: it stops along the path and
# holds within BOUND cycles (delta-capture --expect-hold-within: no RPDO's payload changes
# later, up to the end marker 02 that comes before the node's shutdown); MODE either:
# that, or it rides through a single bad set and keeps tracking to the stream's end (RPDOs
# changing until at most 20 cycles before the last set). delta-capture's hold_cycles: the
# SYNC cycles from the fault's SYNC (the first) to the last change of any RPDO's payload,
# -1 if none changed after it.
pose_result() {
  n=$1 f=$2 k=$3 bound=$4 evtext=$5 mode=$6
  thr=$(($(wc -l <"$TRAJ") - 1 - k - 20))
  ev=$(sync_t bus.log "$k")
  ev0=$(sync_t bus.log $((k - 5)))
  [ -n "$ev" ] && [ -n "$ev0" ] || { fail "no SYNC $k after the first pose in the capture"; ev=0 ev0=0; }
  end=$(first_t bus.log '^1FFFFFF0#02')
  [ -n "$end" ] || { fail "no end marker in the capture"; end=0; }
  if [ "$mode" = stop ]; then fault_capture bus.log --hold-from "$ev" --hold-end "$end" --expect-hold-within "$bound"
  else fault_capture bus.log --hold-from "$ev" --hold-end "$end"; fi
  ok=0
  [ "$CAP_RC" -eq 0 ] || ok=1
  grep -q "$evtext" node.log || { ok=1; fail "the node did not report '$evtext'"; }
  mv=$(rpdo_changes bus.log "$ev0" "$ev")
  [ "$mv" -gt 0 ] || { ok=1; fail "the robot was not moving in the 5 cycles before set $k"; }
  h=$CAP_HOLD
  say "$n: fault at $ev s ($mv RPDO changes in the 5 cycles before); RPDOs frozen $h cycles after it"
  if [ "$h" -le "$bound" ]; then
    grep -q "controlled stop complete" node.log || { ok=1; fail "no controlled stop"; }
    out="controlled stop, holding after $h cycles (bound $bound)"
  elif [ "$mode" = either ] && [ "$h" -ge "$thr" ]; then
    out="rides through: keeps tracking ($h cycles to the stream's end)"
  else
    ok=1
    fail "neither holding within $bound cycles nor tracking on ($h)"
    out="neither ($h cycles)"
  fi
  [ "$FAULT_RC" -eq 0 ] || ok=1
  fault_result "$n" "$f" "$out" "$CAP_UNSAFE" "$ok"
}

case "$NAME" in
  drive_fault)
    # Crank 2 faults (EMCY 0x2310 over-current) mid-trajectory: the node quick-stops all.
    drive_case --signal-fault 2
    fault_stop_all
    check_moving
    faulted || fail "the node did not enter fault"
    # stopped (SIGTERM) while in fault: exit status 3, and the log says so
    [ "$NODE_RC" -eq 3 ] || fail "deltactd exited with $NODE_RC after SIGTERM in fault (expected 3)"
    grep -q "exit status 3: stopped in fault" node.log || fail "no 'exit status 3: stopped in fault' in the node's log"
    check_safe "$NAME" "drive 2 fault (EMCY 0x2310) mid-trajectory" 3 emcy:2 --expect-emcy 2:0x2310
    ;;
  following_error)
    drive_case --signal-fault 3:0x8611
    fault_stop_all
    check_moving
    faulted || fail "the node did not enter fault"
    check_safe "$NAME" "drive 3 following error (EMCY 0x8611)" 3 emcy:3 --expect-emcy 3:0x8611
    ;;
  drive_reboot)
    # Crank 1 power-cycles mid-run: boot-up message, pre-operational, objects reset.
    drive_case --signal-reboot 1
    fault_stop_all
    check_moving
    faulted || fail "the node did not enter fault"
    ev=$(after_marker_t bus.log '^701#00$')
    [ -n "$ev" ] || { fail "no boot-up of node 1 in the capture"; ev=0; }
    # a microsecond before the boot-up frame (printed to 6 decimals: not after it)
    ev=$(awk -v e="$ev" 'BEGIN { printf "%.6f", (e > 0.000001 ? e - 0.000001 : 0) }')
    check_safe "$NAME" "drive 1 reboots (boot-up mid-run)" 3 "t=$ev"
    ;;
  heartbeat_stop)
    # Drive 4's heartbeats stop reaching the node (the bridge drops 0x704 once armed, 25
    # cycles into the trajectory). The time-out (1 s) is on the wall clock: the 6 s
    # trajectory (1500 cycles, at least 6 s with the paced SYNC clock) lasts well past it,
    # and the scenario ends as soon as the node faulted.
    BRIDGE_TRAJ=$FS/tests/vcan_faults/trajectory-6.csv
    BRIDGE_ARM_CYCLES=25
    bridge_case "" drop=1,ids=0x704
    check_moving
    tracked && fail "the trajectory ended before the heartbeat time-out"
    faulted || fail "the node did not enter fault"
    check_safe "$NAME" "drive 4's heartbeat stops (node time-out 1 s)" 3 hb-loss:4 --expect-hb-loss 4
    ;;
  sdo_abort)
    # Crank 3 refuses the mode write: the boot stops, nothing is enabled. The boot
    # time-out is 1 s here (the supervisor's 3 s), so the refused boot ends the run soon.
    fault_setup "$NAME" -e "s|^  boot_timeout_ms: 10000|  boot_timeout_ms: 1000 |" -e "$BOOT_CYCLES"
    fault_start_drives --sdo-abort 3:0x6060:0x06090030
    fault_start_node
    wait_end || fail "the node neither enabled nor faulted"
    # A failed boot: no drive is started (the healthy ones stay pre-operational), the node
    # leaves them quiet and exits by itself with status 4; the drives run on past their
    # consumer time of its heartbeat.
    node_exit 30 || fail "the node still ran 30 s after its failed boot"
    [ "$NODE_RC" -eq 4 ] || fail "deltactd exited with $NODE_RC after the failed boot (expected 4)"
    sleep 1.5
    fault_stop_all
    faulted || fail "the node did not enter fault"
    grep -q "all drives in operation enabled: ready" node.log && fail "the node reported ready"
    grep -i "0x6060\|sdo" node.log | head -3
    grep -q -i "6060" node.log || fail "the node's log does not name object 0x6060"
    grep -q " 000#01" bus.log && fail "an NMT start went out although drive 3 failed its boot"
    quiet_check "1 2 3 4"
    fault_capture bus.log --expect-no-enable --expect-no-emcy --expect-sdo-abort 3:0x6060:0x06090030
    ok=0; [ "$CAP_RC" -eq 0 ] && [ "$FAULT_RC" -eq 0 ] || ok=1
    fault_result "$NAME" "drive 3 aborts the SDO write of 0x6060" "none started or enabled, left quiet, exit 4" "$CAP_UNSAFE" "$ok"
    ;;
  never_enabled)
    # Crank 2 has no mains: every switch on faults 0x3220; the node gives up enabling.
    fault_setup "$NAME"
    fault_start_drives --no-power 2
    fault_start_node
    wait_end || fail "the node neither enabled nor faulted"
    fault_stop_all
    [ "$NODE_RC" -eq 3 ] || fail "deltactd exited with $NODE_RC after SIGTERM in fault (expected 3)"
    grep -q "all drives in operation enabled: ready" node.log && fail "the node reported ready"
    faulted || fail "the node did not enter fault"
    check_safe "$NAME" "drive 2 never reaches operation enabled (EMCY 0x3220)" 3 emcy:2 --expect-emcy 2:0x3220
    ;;
  loss_1pct)
    BRIDGE_TRAJ=$FS/tests/vcan_faults/trajectory-short.csv  # 0.8 s: 200 cycles for the loss to hit
    # 1 % of all frames lost each way at random (seeded): SYNCs, RPDOs, TPDOs, heartbeats.
    # delta-sync closes a cycle with a lost frame at its bound and stays locked. The node's
    # rule (control.feedback_timeout_cycles: 3): a drive's lost feedback is bridged with its
    # last value for up to 3 cycles, the 4th without disables all; a lost heartbeat matters
    # only after 1 s. At 1 % neither comes: the node must keep tracking to the end, with no
    # unsafe frame, and the capture must show feedback actually lost on the way.
    bridge_case drop=1% drop=1%
    tracked || fail "1 % loss: the node did not keep tracking"
    feedback_gaps bus.log
    lost=$(sync_count lost)
    say "$NAME: $GAPS of $GAP_CYCLES cycles with a drive's feedback lost (longest run $GAP_RUN cycles), $lost cycles closed by delta-sync at its bound, $(sync_count stalls) stalls"
    [ "$GAPS" -gt 0 ] || fail "no feedback lost in the capture: the loss did not reach the node"
    [ "$GAP_CYCLES" -ge 100 ] || fail "only $GAP_CYCLES cycles with the drives' feedback after the loss began"
    TRACK_NOTE=" ($GAPS of $GAP_CYCLES cycles with a drive's feedback lost, longest run $GAP_RUN; the node disables after 3)"
    bridge_result "$NAME" "1 % of frames lost each way" 3
    ;;
  loss_10pct)
    # six cycles in ten lose a frame: each waits at most 100 ms (a cycle cut short on a slow
    # guest is one more lost feedback; the node may ride through or disable, both checked)
    FAULT_STALL_MS=100
    bridge_case drop=10% drop=10%
    bridge_result "$NAME" "10 % of frames lost each way" 3
    ;;
  loss_burst)
    # the drives' TPDOs (8 a cycle) lost 40 in a row every 400: 5 cycles without feedback
    # in every 50, whatever the pacing (the heartbeats, on their own clock, pass)
    bridge_case "" burst=40/400,ids=0x181-0x184+0x281-0x284
    faulted || fail "burst: the node did not stop on lost feedback"
    # from the first cycle without a drive's feedback in the capture (not from the arming,
    # whose latency on a slow guest spans cycles): 4 cycles without feedback (the time-out
    # is 3), the disable in the 4th, on the bus with the next SYNC
    EVG=$(first_gap_t bus.log)
    [ -n "$EVG" ] || fail "burst: no cycle without feedback in the capture"
    bridge_result "$NAME" "drives' TPDOs lost in bursts (5 cycles in every 50)" 5 "t=${EVG:-0}"
    ;;
  delay)
    bridge_case delay=1 delay=1
    bridge_result "$NAME" "every frame 1 ms late each way" 3
    ;;
  duplicate)
    bridge_case dup=10% dup=10%
    tracked || fail "duplicates: the node did not keep tracking"
    bridge_result "$NAME" "10 % of frames duplicated each way" 3
    ;;
  reorder)
    bridge_case reorder=10% reorder=10%
    bridge_result "$NAME" "10 % of neighbouring frames swapped each way" 3
    ;;
  babble)
    # A babbling node floods identifier 0x001 (above every CANopen object but NMT) during
    # the 0.8 s trajectory (200 cycles): from 25 cycles into it for 50 cycles (or 20000
    # frames, whichever ends first), the flood interleaved with the node's setpoints.
    FAULT_TRAJ=$FS/tests/vcan_faults/trajectory-short.csv
    fault_setup "$NAME"
    fault_start_drives
    fault_start_node
    ready
    under_way 25
    marker 01
    cangen "$NIF" -I 001 -L 8 -D r -g 0 -n 20000 >/dev/null 2>&1 &
    GPID=$!
    vcan_wait_cycles bus.log 50 '! kill -0 "$GPID" 2>/dev/null'
    kill "$GPID" 2>/dev/null
    wait_end || fail "the node neither finished nor faulted"
    fault_stop_all
    check_moving
    # the node's setpoints between the flood's first and last frame
    nb=$(grep -c ' 001#' bus.log)
    ni=$(awk '$3 ~ /^001#/ { if (!a) a = NR; z = NR } { l[NR] = $3 } END { for (k = a; k <= z; k++) if (l[k] ~ /^[23]0[1-4]#/) n++; print n + 0 }' bus.log)
    say "$nb babbling frames on the bus, $ni of the node's setpoints among them"
    [ "$nb" -gt 0 ] && [ "$ni" -gt 0 ] || fail "the flood did not hit the running node"
    if tracked; then check_tracking "$NAME" "babbling sender floods id 0x001"
    else check_safe "$NAME" "babbling sender floods id 0x001" 3 quick-stop; fi
    ;;
  sigkill)
    # The node dies mid-trajectory: the drives quick-stop on their own when its heartbeat
    # stops (consumer time 1 s). The SYNC clock keeps running (without the node's RPDOs its
    # cycles end at their bound; five such in a row are a stall: one SYNC per 100 ms), so
    # the drives' TPDOs show their states.
    fault_setup "$NAME"
    fault_start_drives
    fault_start_node
    ready
    under_way 50
    marker 01
    kill -KILL "$NODE_PID"
    wait "$NODE_PID" 2>/dev/null
    # until every drive quick-stopped (their consumer time, 1 s of wall clock; delta-sync
    # free-runs at 10 SYNCs a second once the node's RPDOs are gone), at most 300 cycles
    all_qs() { for n in 1 2 3 4; do grep -q "node $n: quick stop active" simdrive.log || return 1; done; }
    vcan_wait_cycles bus.log 300 all_qs
    fault_stop_all
    check_moving
    # The drives go pre-operational with the quick stop (0x1029:01 = 0), so no TPDO shows
    # their state afterwards: the proof is each drive's EMCY 0x8130 (heartbeat error, quick
    # stop) once the master's heartbeat (0x77F) is overdue past their consumer time
    # (delta-capture --stopped-after master-loss --safe-on-emcy 0x8130: such an EMCY before
    # it is a violation), and each drive's own log. After the kill SYNCs are no time base (no
    # RPDOs: delta-sync free-runs), so the time to the safe state is given in seconds of the
    # capture from the master's last heartbeat: the consumer time (1 s, wall clock) plus the
    # drives' reaction; reported, not asserted.
    for n in 1 2 3 4; do
      grep -q "node $n: quick stop active" simdrive.log || fail "drive $n did not quick-stop"
    done
    fault_capture bus.log --stopped-after master-loss --safe-on-emcy 0x8130 \
      --expect-emcy 1:0x8130 --expect-emcy 2:0x8130 --expect-emcy 3:0x8130 --expect-emcy 4:0x8130
    dt=$(awk -F'\t' '$1 == "CAPTURE" && $2 == "safe_state_s" { printf "%.3f", $3 + 1.0 }' bus.log.capture)
    say "EMCY 0x8130 from all four drives: ${dt:-never} s after the master's last heartbeat"
    ok=0; [ "$CAP_RC" -eq 0 ] && [ "$FAULT_RC" -eq 0 ] || ok=1
    fault_result "$NAME" "deltactd killed (SIGKILL) mid-trajectory" "drives quick-stop on their own ${dt:-never} s after the master's last heartbeat (consumer time 1 s)" "$CAP_UNSAFE" "$ok"
    ;;
  sigterm)
    fault_setup "$NAME"
    fault_start_drives
    fault_start_node
    ready
    under_way 50
    marker 01
    fault_stop_node
    [ "$NODE_RC" -eq 0 ] || fail "deltactd exited with $NODE_RC after SIGTERM"
    # The drives run on past their consumer time of the node's heartbeat (1 s): left
    # quiet, none of them reacts to the node's going (no EMCY 0x8130).
    sleep 1.5
    fault_stop_all
    check_moving
    sleep 0.2
    quiet_check "1 2 3 4"
    grep -q "drives left quiet: crank1 (node 1): disabled, heartbeat consumer off, pre-operational" node.log ||
      fail "no 'drives left quiet' line for every drive in the node's log"
    grep -q "controlled stop complete" node.log || fail "no controlled stop"
    # The stop from 0.1 m/s at 250 m/s^2 takes a cycle, then the disable controlwords.
    # The safe state is counted in the capture from the first quick-stop controlword
    # (check_safe); the node's side, from taking the signal to "stopped", comes from its
    # log. (A marker frame sent before the kill is no reference: on a slow guest the kill
    # itself spans many lock-step cycles.)
    grep -q "stopping (SIGTERM): controlled stop" node.log || fail "no 'stopping (SIGTERM): controlled stop' in the node's log"
    grep -q "state 4 -> 5" node.log || fail "the node never reached 'stopped' after SIGTERM"
    say "node: $(sed -n 's/^\[[^ ]* \([0-9:.]*\)\] \[deltactd\] \[info\] stopping (SIGTERM): controlled stop.*/signal taken at \1/p' node.log | head -1), $(sed -n 's/^\[[^ ]* \([0-9:.]*\)\] .*state 4 -> 5.*/stopped at \1/p' node.log | head -1)"
    check_safe "$NAME" "SIGTERM mid-trajectory (controlled stop, exit 0, drives left quiet)" 2 quick-stop --expect-no-emcy \
      --expect-nmt preop:1 --expect-nmt preop:2 --expect-nmt preop:3 --expect-nmt preop:4
    ;;
  pose_nan)
    pose_case --nan-at 50
    pose_result "$NAME" "NaN in a pose set" 50 6 "non-finite pose" either
    ;;
  pose_inf)
    pose_case --inf-at 50
    pose_result "$NAME" "+inf / -inf in a pose set" 50 6 "non-finite pose" either
    ;;
  pose_jump)
    pose_case --jump-at 50:1.0
    pose_result "$NAME" "1 m step in the pose stream" 50 6 "pose jump" stop
    ;;
  pose_backwards)
    pose_case --time-backwards-at 50
    pose_result "$NAME" "time (counter and pose) running backwards" 50 6 "went backwards" either
    ;;
  pose_skip)
    pose_case --skip-at 50
    pose_result "$NAME" "cycle counter skips one" 50 6 "skipped" either
    ;;
  pose_repeat)
    pose_case --repeat-at 50
    pose_result "$NAME" "cycle counter repeats" 50 6 "repeated" either
    ;;
  pose_stop)
    pose_case --stop-at 50
    pose_result "$NAME" "the pose stream stops" 50 6 "stale" stop
    grep -q "stale" node.log || fail "no stale pose stream reported"
    ;;
  config_busload)
    # 500 us on classic CAN at 1 Mbit/s with four drives: the budget does not fit.
    # No drives: the node must refuse the configuration before it sends anything.
    fault_setup "$NAME" -e "s|^  period_us: 4000 |  period_us: 500 |"
    "$NODE" --config "$CFG" --iface "$NIF" --lockstep-sync-consumer >node.log 2>&1 &
    NODE_PID=$!
    wait "$NODE_PID"
    NODE_RC=$?
    sleep 0.2
    vcan_stop_candump
    CFG=$PWD/capture.yaml  # the capture decodes with the feasible 4 ms configuration
    fault_config "$TRAJ" >"$CFG"
    grep -i "load" node.log | head -3
    [ "$NODE_RC" -ne 0 ] || fail "deltactd accepted an infeasible bus load"
    grep -q -i "bus load" node.log || fail "no bus-load message"
    fault_capture bus.log --expect-no-enable
    n=$(grep -c " [2345]0[1-4]#" bus.log)
    [ "$n" -eq 0 ] || fail "$n RPDOs on the bus"
    ok=0; [ "$CAP_RC" -eq 0 ] && [ "$FAULT_RC" -eq 0 ] || ok=1
    fault_result "$NAME" "configuration with an infeasible bus load (500 us, classic CAN)" "refused at start (exit $NODE_RC)" "$CAP_UNSAFE" "$ok"
    ;;
  missing_drive)
    # Drive 4 is not on the bus: the boot times out (1 s here), nothing is enabled.
    fault_setup "$NAME" -e "s|^  boot_timeout_ms: 10000|  boot_timeout_ms: 1000 |" -e "$BOOT_CYCLES"
    before=$(vcan_receivers "$DIF")
    "$SIMD" --iface "$DIF" --nodes 1,2,3 --period-us 4000 --rate 2000 --lockstep >simdrive.log 2>&1 &
    SIMD_PID=$!
    vcan_wait_receivers "$DIF" $((before + 1)) || fail "delta-simdrive does not listen"
    fault_start_node
    wait_end || fail "the node neither enabled nor faulted"
    # The failed boot: drives 1-3 configured but never started, left quiet, exit 4.
    node_exit 30 || fail "the node still ran 30 s after its failed boot"
    [ "$NODE_RC" -eq 4 ] || fail "deltactd exited with $NODE_RC after the failed boot (expected 4)"
    sleep 1.5
    fault_stop_all
    grep -i "node 4\|boot" node.log | head -3
    faulted || fail "the node did not enter fault"
    grep -q "all drives in operation enabled: ready" node.log && fail "the node reported ready"
    grep -q " 000#01" bus.log && fail "an NMT start went out although drive 4 is missing"
    quiet_check "1 2 3"
    fault_capture bus.log --expect-no-enable --expect-no-emcy
    ok=0; [ "$CAP_RC" -eq 0 ] && [ "$FAULT_RC" -eq 0 ] || ok=1
    fault_result "$NAME" "drive 4 missing from the bus" "none started or enabled (boot time-out), left quiet, exit 4" "$CAP_UNSAFE" "$ok"
    ;;
  unreachable|singular)
    # From home straight down (smoothstep, rest to rest, 2 s) past the reach (unreachable:
    # z = -1.35 m) or onto the fully stretched, singular pose (z = -1.23017 m: every crank
    # in line with its rod); workspace and joint limits opened so the model meets it.
    [ "$NAME" = unreachable ] && z1=-1.35 || z1=-1.23017
    awk -v z1="$z1" 'BEGIN { print "t,x,y,z,phi"; for (k = 0; k <= 500; k++) { u = k / 500; s = u * u * (3 - 2 * u)
      printf "%.6f,0,0,%.9f,0\n", k * 0.004, -0.7556 + (z1 + 0.7556) * s } }' >"$PWD/down.csv"
    FAULT_TRAJ=$PWD/down.csv
    fault_setup "$NAME" -e "s|^    box_min: \[-0.40, -0.40, -1.10\]|    box_min: [-0.40, -0.40, -1.50]|" \
      -e "s|^    q_max: \[1.40, 1.40, 1.40, 100.0\]|    q_max: [1.60, 1.60, 1.60, 100.0]|"
    fault_start_drives
    fault_start_node
    ready
    wait_end || fail "the node neither finished nor stopped"
    fault_stop_all
    grep -i "unreachable\|singular\|refus" node.log | head -3
    grep -q -i "unreachable\|singular" node.log || fail "no unreachable / singular target reported"
    fault_capture bus.log
    ok=0; [ "$CAP_RC" -eq 0 ] && [ "$FAULT_RC" -eq 0 ] || ok=1
    fault_result "$NAME" "trajectory to $([ "$NAME" = singular ] && echo "a singular" || echo "an unreachable") pose" "$(tracked && echo "controlled stop, holding" || echo "fault")" "$CAP_UNSAFE" "$ok"
    ;;
  *)
    echo "scenario.sh: unknown scenario $NAME"
    exit 2
    ;;
esac
[ "$FAULT_RC" -eq 0 ] || fault_show
exit "$FAULT_RC"
