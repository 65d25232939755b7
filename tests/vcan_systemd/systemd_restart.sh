#!/bin/sh
# systemd_restart.sh: deltactd run by a real systemd manager from the shipped unit
# (systemd/deltactd@.service, with the drop-in 50-vcan-test.conf.in beside this script)
# against the simulated drives on a kernel CAN bus, with the bus captured throughout.
#
# The manager is root's systemd USER instance (systemd --user) in the vcan guest: the
# guest's PID 1 is busybox, and a user manager needs only /run/systemd/system (its
# "booted with systemd" check), a cgroup2 hierarchy and $XDG_RUNTIME_DIR. The unit is the
# shipped file, copied unchanged into the manager's unit path; the drop-in replaces only
# ExecStart= (the build tree's binary, the test bus, the lock-step SYNC option) and
# StandardOutput= (no journald in the guest), with the reasons there. All the hardening
# stays in force, User=deltact and its capabilities included: a user manager running as
# root can apply it, once the guest has what a systemd machine has (set up below, each
# item with the reason). One run, one instance deltactd@vcantest.service:
#   1. start: READY=1 (ActiveState=active) comes only after every drive shows operation
#      enabled on the bus (systemd's ActiveEnterTimestamp against the capture);
#   2. SIGKILL of the main PID mid-trajectory (once the capture shows 50 cycles of it, and
#      the capture afterwards shows the setpoints still moving just before the kill): the
#      drives quick-stop on their own (EMCY 0x8130, heartbeat consumer), systemd restarts
#      the node after RestartSec (NRestarts=1); the restarted node, its last run not having
#      ended cleanly (control.start_on_launch: after_clean_exit, the default; its state file
#      in the unit's StateDirectory=), is READY at once but idle and sends nothing to the
#      drives until "deltactl start"; then it boots them again (NMT, re-enable);
#   3. SIGSTOP of the main PID (a hung node): no WATCHDOG=1, WatchdogSec expires, systemd
#      kills it (SIGABRT) and restarts it (NRestarts=2), the drives having quick-stopped
#      on their own meanwhile; idle again until "deltactl start";
#   4. SIGTERM of the main PID once the third life's trajectory is under way (25 cycles
#      after the operator's start enabled the drives): controlled stop, the drives left
#      quiet (no EMCY 0x8130 after the exit), exit status 0, Result=success, not restarted
#      (Restart=on-failure);
#   5. the capture, cut into the three lives of the node (at the first NMT command after
#      each fault), checked by delta-capture: nothing non-finite or out of limits, the
#      quick stops and re-enables, and after the SIGTERM's stop nothing moves.
# Times are printed (the guest's, emulated: they say what happened, not how fast a real
# machine is); only orderings are asserted. Every step waits for what it needs on the bus
# or from the manager (a bound in SYNC cycles, or a stall of the bus), never for a fixed
# delay: a slow guest takes longer, a fast one no less cycles. The SYNC clock is paced to
# the 4 ms period (delta-sync --min-cycle-us): lock-step never outruns the wall clock the
# heartbeats and the watchdog are timed on.
#
# Where the checkout lies does not matter: the service's user (deltact) may not reach the
# build tree (a clone under a mode-0700 directory such as mktemp -d makes, or under /home,
# which ProtectHome= hides). What the service runs and reads is copied where a service
# reaches it: the binary to /usr/local/libexec/delta-ct-vcan/ (mode 0755 on the way), the
# trajectory beside the configuration in /etc/delta-ct/; before the start every path the
# service needs is checked for its user (each directory on the way searchable by others),
# and the test refuses with the path and its mode if one is not.
#
# Only in the vcan guest (DELTA_VCAN_MODE=guest): the test writes /etc/delta-ct, creates
# /run/systemd/system and mounts cgroup2, which is fine in the throw-away guest but not on
# a developer's machine; natively it says so and passes without running.
set -u
. "$DELTA_SOURCE_DIR/tests/vcan_faults/lib.sh"
NAME=systemd_restart
INST=vcantest
UNIT=deltactd@$INST.service
HERE=$FS/tests/vcan_systemd
SYNC_PID='' SIMD_PID=''
. "$FS/tests/vcan_systemd/manager.sh"

if [ "${DELTA_VCAN_MODE:-}" != guest ]; then
  echo "faults_systemd_restart: runs only in the vcan guest (it changes /etc, /run and the cgroup mounts); not run (mode ${DELTA_VCAN_MODE:-?})"
  exit 0
fi
if ! [ -x "$MGR_SYSTEMD" ] || ! command -v systemctl >/dev/null; then
  echo "FAIL: no systemd in the guest (tools/vcan/run-suite.sh puts it in for tests/vcan_systemd/)"
  exit 1
fi

# ---- the manager (tests/vcan_systemd/manager.sh) --------------------------------------
# Its runtime folder not under /run/user: ProtectHome=yes hides that from the service.
mgr_prepare /run/delta-vcan-systemd
systemd-sysusers "$FS/systemd/deltact.sysusers" || { echo "FAIL: systemd-sysusers $FS/systemd/deltact.sysusers"; exit 1; }
mkdir -p "$XDG_RUNTIME_DIR/systemd/user/deltactd@.service.d"

# operator_start N: the restarted node waits for the operator: idle, nothing sent to the
# drives since marker N (no NMT, no SDO); then deltactl start, and the drives enabled.
operator_start() {
  fault_wait_log node.log "waiting for deltactl start: the last run did not end cleanly" 20 ||
    fail "restart $1: the node did not wait for the operator's start"
  sleep 1
  sent=$(awk -v m="1FFFFFF0#0$1" '$3 ~ "^" m { armed = 1; next } armed && $3 ~ /^(000|60[1-4])#/ { n++ } END { print n + 0 }' bus.log)
  [ "$sent" -eq 0 ] || fail "restart $1: $sent NMT / SDO frames to the drives before the operator's start"
  st=$("$DELTACTL" --socket "$SOCK" status | head -n1)
  case "$st" in "state: idle"*) ;; *) fail "restart $1: deltactl status says '$st', expected idle" ;; esac
  r=$("$DELTACTL" --socket "$SOCK" start)
  case "$r" in "ok starting:"*) ;; *) fail "restart $1: deltactl start answered '$r'" ;; esac
  # enabled again: a bound in SYNC cycles (the boot's free-running ones included), not a time
  _n=$(($1 + 1))
  vcan_wait_cycles bus.log 1000 "[ \$(grep -c 'all drives in operation enabled: ready' node.log) -ge $_n ]" ||
    { fail "restart $1: the drives not enabled 1000 SYNC cycles after deltactl start"; return 1; }
  say "restart $1: idle, nothing sent to the drives, until deltactl start ('$r'); enabled again"
}
# marker NN: an extended-id frame on the node's bus at a fault's moment (no CANopen node
# uses 29-bit identifiers; the node's filters drop it), as tests/vcan_faults/scenario.sh.
marker() { cansend "$NIF" "1FFFFFF0#$1"; }
cleanup() {
  mgr_stop
  [ -n "${SYNC_PID:-}" ] && { kill -TERM "$SYNC_PID" 2>/dev/null; wait "$SYNC_PID"; }
  [ -n "${SIMD_PID:-}" ] && { kill -TERM "$SIMD_PID" 2>/dev/null; wait "$SIMD_PID"; }
  vcan_stop_candump
  rm -f "/etc/delta-ct/$INST.yaml" "/etc/delta-ct/$INST-trajectory.csv"
  rm -rf /usr/local/libexec/delta-ct-vcan
  # the unit's StateDirectory= (the node names its state file in its log)
  sf=$(sed -n 's/.*\[info\] state file \(.*\)\/deltactd.state: .*/\1/p' node.log 2>/dev/null | head -n1)
  [ -n "$sf" ] && rm -rf "$sf"
  mgr_cleanup
}
show_logs() {
  mlog
  echo "--- manager.log"; tail -n 40 manager.log
  fault_show
}
# give_up TEXT: a step without which the rest means nothing.
give_up() {
  fail "$1"
  show_unit
  cleanup
  show_logs
  fault_result "$NAME" "systemd: restart after SIGKILL and watchdog, SIGTERM" "not reached" "?" 1
  exit 1
}

# reachable_by_others PATH: every directory from / to PATH searchable (x) by a user who is
# neither owner nor in the group (the service's user deltact), PATH itself readable by
# them; else prints the first that is not, with its mode, and returns 1.
reachable_by_others() {
  _p=$1 _d=
  for _c in $(echo "${_p#/}" | tr '/' ' '); do
    _d=$_d/$_c
    [ "$_d" = "$_p" ] && break
    _m=$(stat -c %a "$_d") || { echo "$_d: missing"; return 1; }
    [ $((0$_m & 1)) -eq 1 ] || { echo "$_d (mode $_m) is not searchable by others"; return 1; }
  done
  _m=$(stat -c %a "$_p") || { echo "$_p: missing"; return 1; }
  [ $((0$_m & 4)) -eq 4 ] || { echo "$_p (mode $_m) is not readable by others"; return 1; }
  return 0
}

# What the service runs and reads, where its user reaches it whatever the checkout's path
# and modes: the binary under /usr/local/libexec, the trajectory beside the configuration.
SVC_DIR=/usr/local/libexec/delta-ct-vcan
mkdir -p /etc/delta-ct "$SVC_DIR"
chmod 755 /usr /usr/local /usr/local/libexec "$SVC_DIR" /etc /etc/delta-ct
cp "$NODE" "$SVC_DIR/deltactd" && chmod 755 "$SVC_DIR/deltactd" || { echo "FAIL: cannot copy $NODE to $SVC_DIR"; exit 1; }
SVC_TRAJ=/etc/delta-ct/$INST-trajectory.csv
cp "$FS/tests/vcan_faults/trajectory-6.csv" "$SVC_TRAJ" && chmod 644 "$SVC_TRAJ" || { echo "FAIL: cannot copy the trajectory to $SVC_TRAJ"; exit 1; }
NODE=$SVC_DIR/deltactd

# Work files, configuration, start angles, candump (tests/vcan_faults/lib.sh). The
# trajectory: tools/faults/make-trajectory.sh 6 (that of the fault scenarios, 6 s long,
# 1500 cycles): the kill comes 50 cycles after READY, the SIGTERM 25 after the third
# life's drives are enabled.
FAULT_TRAJ=$SVC_TRAJ
# The status socket in the unit's RuntimeDirectory= (a user manager's is under its
# $XDG_RUNTIME_DIR; a system manager's, /run/delta-ct/%i).
SOCK=$XDG_RUNTIME_DIR/delta-ct/$INST/status.sock
DELTACTL=$FB/src/app/deltactl/deltactl
fault_setup "$NAME" -e "s|^  socket: \"\" |  socket: \"$SOCK\" |"
cp "$CFG" "/etc/delta-ct/$INST.yaml"  # the unit's --config /etc/delta-ct/%i.yaml; $CFG (same text) stays for the checks
chmod 644 "/etc/delta-ct/$INST.yaml"
for f in "$NODE" "/etc/delta-ct/$INST.yaml" "$SVC_TRAJ"; do
  why=$(reachable_by_others "$f") || give_up "the service's user deltact cannot reach $f: $why"
done
: >node.log
cp "$FS/systemd/deltactd@.service" "$XDG_RUNTIME_DIR/systemd/user/"
sed -e "s|@NODE@|$NODE|" -e "s|@IFACE@|$NIF|" -e "s|@LOG@|$PWD/node.log|" "$HERE/50-vcan-test.conf.in" \
  >"$XDG_RUNTIME_DIR/systemd/user/deltactd@.service.d/50-vcan-test.conf"

mgr_start "$UNIT" || give_up "the systemd user manager did not come up with $UNIT"
say "user deltact: $(id deltact 2>&1); notify socket $(ls -l "$XDG_RUNTIME_DIR/systemd/notify" | cut -d' ' -f1)"
say "$UNIT: $(prop FragmentPath) + $(prop DropInPaths); Type=$(prop Type) WatchdogUSec=$(prop WatchdogUSec) Restart=$(prop Restart) RestartUSec=$(prop RestartUSec)"

# ---- the drives and the SYNC clock (as tests/vcan_faults/lib.sh's fault_start_node) ----
fault_start_drives
"$SYNCCLK" --iface "$NIF" --period-us 100000 --stall-ms 200 --min-cycle-us 4000 \
  --wait 0x181,0x182,0x183,0x184,0x281,0x282,0x283,0x284,0x201,0x202,0x203,0x204,0x301,0x302,0x303,0x304 \
  >sync.log 2>&1 &
SYNC_PID=$!
NODE_PID=

# ---- 1. start: READY=1 only once the drives are enabled ----------------------------
# default.target wants the unit: referenced, it stays loaded after its clean exit (an
# unreferenced inactive unit is collected at once, its Result and exit status with it).
sctl --runtime add-wants default.target "$UNIT" >/dev/null 2>&1 && sctl daemon-reload || give_up "systemctl add-wants failed"
T_START=$(cut -d' ' -f1 /proc/uptime)
sctl start --no-block "$UNIT" || give_up "systemctl start $UNIT failed"
sleep 0.5
ST0=$(prop ActiveState)/$(prop SubState)
say "start: $ST0 0.5 s after systemctl start"
wait_active 0 40 || give_up "$UNIT not active 40 s after the start"
grep -q "\[info\] state file .*/deltactd.state: none yet" node.log ||
  fail "the first start did not find its state file empty (an earlier run of this robot?): $(grep "state file" node.log)"
READY1=$(prop_us ActiveEnterTimestamp)
PID1=$(prop MainPID)
say "start: active (READY=1) $(fault_since "$T_START") s after systemctl start, main PID $PID1"
# The watchdog is fed every WatchdogSec/2 (1 s) of wall-clock time while the loop runs;
# without it systemd would kill the node after 2 s, so 4 s is a bound that cannot pass
# with the node healthy however slow the guest.
W1=$(prop WatchdogTimestampMonotonic)
W2=$W1
_end=$(($(fault_now) + 4))
while [ "$W2" = "$W1" ] && [ "$(fault_now)" -lt "$_end" ]; do
  sleep 0.2
  W2=$(prop WatchdogTimestampMonotonic)
done
[ -n "$W1" ] && [ "$W2" != "$W1" ] && [ "$W2" != 0 ] || fail "no WATCHDOG=1 seen in 4 s of running (watchdog timestamp $W1 -> $W2)"
say "running: WATCHDOG=1 fed (watchdog timestamp $W1 -> $W2 us)"

# ---- 2. SIGKILL mid-trajectory -> drives quick-stop, systemd restarts it ----------
# From the run's own progress: 50 SYNC cycles of the 1500-cycle trajectory in the capture
# after READY=1 (the node's first cycle in running came before READY).
vcan_wait_syncs bus.log 50 || give_up "the trajectory does not advance after READY=1 (no 50 SYNC cycles)"
grep -q "trajectory end" node.log && fail "the trajectory had already ended at the kill (not mid-trajectory)"
marker 01
T_KILL=$(cut -d' ' -f1 /proc/uptime)
kill -KILL "$PID1"
wait_active 1 40 || give_up "no restart to active (NRestarts=1) 40 s after SIGKILL"
PID2=$(prop MainPID)
READY2=$(prop_us ActiveEnterTimestamp)
say "SIGKILL: active again (NRestarts=$(prop NRestarts), main PID $PID2) $(fault_since "$T_KILL") s after the kill"
[ "$PID2" != "$PID1" ] || fail "the main PID did not change after the restart"
mlog
grep -q "Main process exited, code=killed, status=9/KILL" manager.log || fail "the manager did not see the SIGKILL"
grep -q "restart counter is at 1" manager.log || fail "no restart scheduled by systemd after the SIGKILL"
# mtime TEXT: the kernel time stamp (s since boot, as /proc/uptime) of the manager's first
# log line with TEXT.
mtime() { grep -m1 "$1" manager.log | sed 's/^\[ *\([0-9.]*\)\].*/\1/'; }
say "SIGKILL: systemd saw the exit $(awk -v a="$T_KILL" -v b="$(mtime "code=killed")" 'BEGIN { printf "%.2f", b - a }') s after the kill, scheduled the restart $(awk -v a="$(mtime "code=killed")" -v b="$(mtime "restart counter is at 1")" 'BEGIN { printf "%.2f", b - a }') s after that (RestartSec=2)"
for n in 1 2 3 4; do
  grep -q "node $n: quick stop active" simdrive.log || fail "drive $n did not quick-stop after the SIGKILL"
done
operator_start 1

# ---- 3. SIGSTOP (hung loop) -> watchdog -> kill and restart --------------------------
marker 02
T_STOP=$(cut -d' ' -f1 /proc/uptime)
kill -STOP "$PID2"
wait_active 2 40 || give_up "no watchdog restart to active (NRestarts=2) 40 s after SIGSTOP"
PID3=$(prop MainPID)
READY3=$(prop_us ActiveEnterTimestamp)
say "SIGSTOP: active again (NRestarts=$(prop NRestarts), main PID $PID3) $(fault_since "$T_STOP") s after the stop"
mlog
grep -q "Watchdog timeout" manager.log || fail "the manager did not report a watchdog time-out"
say "SIGSTOP: watchdog time-out $(awk -v a="$T_STOP" -v b="$(mtime "Watchdog timeout")" 'BEGIN { printf "%.2f", b - a }') s after the stop (WatchdogSec=2, counted from the last WATCHDOG=1)"
grep -q "Failed with result 'watchdog'" manager.log || fail "the failure is not the watchdog's"
grep -q "restart counter is at 2" manager.log || fail "no restart scheduled by systemd after the watchdog"
[ "$(grep -c "quick stop active" simdrive.log)" -ge 8 ] || fail "the drives did not quick-stop again while the node hung"
operator_start 2

# ---- 4. SIGTERM -> controlled stop, exit 0, not restarted ---------------------------
# Once the third life's trajectory is under way: 25 SYNC cycles after the operator's start
# enabled its drives.
vcan_wait_syncs bus.log 25 || give_up "the third life's trajectory does not advance (no 25 SYNC cycles)"
grep -q "trajectory end" node.log && fail "the trajectory had already ended at the SIGTERM"
marker 03
kill -TERM "$PID3"
wait_gone 20 || give_up "still $(prop ActiveState) 20 s after SIGTERM"
END_ST="$(prop ActiveState)/$(prop SubState) $(prop Result) code=$(prop ExecMainCode) status=$(prop ExecMainStatus)"
say "SIGTERM: $END_ST"
# Restart=on-failure must not restart a clean exit: inactive/dead (not auto-restart) at
# once, and still inactive after RestartSec (2 s).
sleep 2.5
AFTER="$(prop ActiveState) NRestarts=$(prop NRestarts)"
say "SIGTERM: 2.5 s later: $AFTER"
# ExecMainCode 1 = CLD_EXITED (an exit, not a signal).
[ "$END_ST" = "inactive/dead success code=1 status=0" ] || fail "after SIGTERM: $END_ST, expected inactive/dead success, exited with status 0"
[ "$AFTER" = "inactive NRestarts=2" ] || fail "restarted after a clean exit: $AFTER"
[ "$(grep -c "all drives in operation enabled: ready" node.log)" -eq 3 ] || fail "the node was not ready three times"
grep -q "stopping (SIGTERM): controlled stop" node.log || fail "no controlled stop after SIGTERM"
grep -q "drives left quiet: crank1 (node 1): disabled, heartbeat consumer off, pre-operational" node.log ||
  fail "the node did not leave the drives quiet at its exit"
show_unit
cleanup

# ---- 5. the capture, one part per life of the node ----------------------------------
# Cut before the first NMT command (000#) after each fault's marker: the restarted node's
# boot starts there.
awk 'BEGIN { part = 1 }
     $3 ~ /^1FFFFFF0#0[12]/ { armed = 1 }
     armed && $3 ~ /^000#/ { part++; armed = 0 }
     { print > ("life" part ".log") }' bus.log
[ -f life3.log ] || fail "the capture does not show three boots of the node"
# ready_after PART READY_EPOCH: READY=1 minus the first SYNC with all drives enabled (s).
ready_after() {
  t0=$(awk 'NR == 1 { print substr($1, 2, length($1) - 2); exit }' "$1")
  en=$(awk -F'\t' '$2 == "window_start_s" { print $3 }' "$1.capture")
  [ -n "$en" ] && [ -n "$2" ] || { echo "?"; return; }
  awk -v r="$2" -v t0="$t0" -v en="$en" 'BEGIN { printf "%.6f", (r - t0) - en }'
}
all4() { for n in 1 2 3 4; do printf ' %s %s:%s' "$1" "$n" "$2"; done; }
MV=$(fault_moving_before 01 bus.log)
say "SIGKILL: ${MV:-?} RPDO changes in the 5 cycles before it"
[ "${MV:-0}" -gt 0 ] || fail "the robot was not moving when the node was killed (not mid-trajectory)"
UNSAFE=0
# life 1: enabled, READY, killed: every drive's EMCY 0x8130 (heartbeat lost -> quick stop).
fault_capture life1.log --load-window 0 $(all4 --expect-emcy 0x8130) $(all4 --expect-state operation_enabled)
UNSAFE=$((UNSAFE + CAP_UNSAFE)); [ "$CAP_RC" -eq 0 ] || fail "life 1: delta-capture failed"
D1=$(ready_after life1.log "$READY1")
# ready_waiting PART READY_EPOCH: the first NMT command of the part (the operator's start)
# minus READY=1 (s): the restarted node was READY, waiting, before it sent anything.
ready_waiting() {
  t0=$(awk 'NR == 1 { print substr($1, 2, length($1) - 2); exit }' "$1")
  [ -n "$t0" ] && [ -n "$2" ] || { echo "?"; return; }
  awk -v r="$2" -v t0="$t0" 'BEGIN { printf "%.6f", t0 - r }'
}
# life 2: the operator's start: NMT, enabled again, hung: EMCY 0x8130 again.
fault_capture life2.log --load-window 0 --expect-nmt start $(all4 --expect-emcy 0x8130) $(all4 --expect-state operation_enabled)
UNSAFE=$((UNSAFE + CAP_UNSAFE)); [ "$CAP_RC" -eq 0 ] || fail "life 2: delta-capture failed"
D2=$(ready_waiting life2.log "$READY2")
FR2=$(awk -F'\t' '$2 == "fault_reset_count" { print $3 }' life2.log.capture)
# life 3: the operator's start: NMT, enabled again, SIGTERM: controlled stop, safe within 2
# cycles of the first quick-stop / disable controlword, nothing enabling or moving after
# it; the drives left pre-operational and none raising an EMCY (0x8130 once its consumer
# time had passed, had the node left it armed) in the 2.5 s after the exit.
fault_capture life3.log --load-window 0 --expect-nmt start $(all4 --expect-state operation_enabled) \
  --stopped-after quick-stop --expect-safe-within 2 --expect-no-emcy $(for n in 1 2 3 4; do printf ' --expect-nmt preop:%s' $n; done)
UNSAFE=$((UNSAFE + CAP_UNSAFE)); [ "$CAP_RC" -eq 0 ] || fail "life 3: delta-capture failed"
D3=$(ready_waiting life3.log "$READY3")
FR3=$(awk -F'\t' '$2 == "fault_reset_count" { print $3 }' life3.log.capture)
say "READY=1 after the first SYNC with all four drives enabled: +$D1 s (life 1); waiting for the operator, before the first NMT of lives 2 and 3: $D2 s, $D3 s"
say "fault resets in the capture at reboot: life 2 ${FR2:-?}, life 3 ${FR3:-?}"
for d in "$D1" "$D2" "$D3"; do
  case "$d" in
    "?") fail "no READY time or no enabled cycle / NMT to compare" ;;
    -*) fail "READY=1 ($d s) out of order: before the drives were enabled (life 1) or after the operator's start (lives 2, 3)" ;;
  esac
done
# The whole capture: no non-finite or out-of-limit setpoint anywhere.
fault_capture bus.log
[ "$CAP_RC" -eq 0 ] || fail "delta-capture on the whole capture failed"
say "capture: $(awk -F'\t' '$2 == "frames" { print $3 }' bus.log.capture) frames, $CAP_UNSAFE unsafe (whole), $UNSAFE unsafe (per life)"
UNSAFE=$((UNSAFE + CAP_UNSAFE))

[ "$FAULT_RC" -eq 0 ] || show_logs
ok=0; [ "$FAULT_RC" -eq 0 ] || ok=1
fault_result "$NAME" "systemd (user manager): SIGKILL -> restart, SIGSTOP -> watchdog restart, SIGTERM -> exit 0" \
  "READY=1 after enable, then after each restart idle until deltactl start; SIGTERM: drives left quiet, exit 0, not restarted" "$UNSAFE" "$ok"
exit $FAULT_RC
