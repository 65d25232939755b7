#!/bin/sh
# scenario.sh NAME: one CANopen scenario on a kernel bus, as separate processes:
#   delta-simdrive --node-config --lockstep   four simulated CiA 402 drives (inertia plant,
#                                  q = 0 at start), one cycle of motion per SYNC
#   delta-sync                     the lock-step SYNC clock: SYNC k+1 once the cycle's TPDOs
#                                  and RPDOs are on the bus (free-running at the period
#                                  before the first complete cycle)
#   deltactd --lockstep-sync-consumer
#                                  the node: boot, enable, follow swing.csv (a 1 Hz swing
#                                  from rest at the pose of q = 0), one cycle per SYNC
#   candump -L                     the capture, checked by delta-capture against the
#                                  node's configuration; plus cangen / cansend / deltactl
#                                  as the scenario needs
# Lock-step because a loaded emulated guest cannot hold a real-time cycle (the node's
# cycles overrun by tens of ms, the drives miss SYNCs): every cycle then carries the same
# frames however slow the machine is (there a locked cycle takes 30-40 ms, at times several
# hundred). Heartbeats stay on the wall clock, and the node produces its own from its cycle:
# their time-outs are 2 s where they are not the subject, 250 ms (the node's watch of node 3
# in heartbeat) and 1 s (the drives' watch of the node in kill) where they are.
# No verdict depends on the machine's speed: the waits end on what they wait for (a log
# line, N more SYNCs in the capture), failing only when the bus stalls or at a generous
# bound; the SYNC clock is paced to the period (--min-cycle-us), so lock-step never runs
# faster than the wall clock the heartbeats are timed on.
# Each asserts on the processes' logs and exit codes and on the capture. Names:
#   csp             boot to operation enabled in CSP (classic CAN, 250 Hz), stream 80
#                   cycles, controlled stop; the node's bus-load figure against the
#                   capture's over the streaming window (delta-capture --load-window); the
#                   boot's SDO traffic from the capture (as in every streaming scenario):
#                   0x1000 and the strings 0x1008 (segmented uploads) read, 0x6007 = 3,
#                   0x605A = 2, 0x6072 from limits.torque, 0x1006 = the period written,
#                   crank1's 0x2010 axis name (segmented download); the log names each drive
#                   and says it was checked against config/eds/delta-sim-drive.eds (every
#                   scenario's drives name it in drives[].eds) and the identity it expects
#   cst             the same in CST at 500 Hz
#   csp-fd500       the same in CSP on CAN FD (1/5 Mbit/s) at 500 Hz
#   csp-torque8     the same in CSP at 500 Hz on classic CAN with drives[].pdo csp_torque8
#                   (one 8-byte RPDO and TPDO per drive); the node's worst case <= 70 %
#   csp-velocity8   the same in csp_velocity with csp_velocity8 (the controlword in an
#                   event-driven RPDO2): none of them while streaming, and every one at
#                   least its inhibit time (two SYNC cycles) after the previous one
#   fd1000          CSP with csp_torque8 at 1 kHz on CAN FD (1/5 Mbit/s)
#   fault           node 2 faults with EMCY 0x2310 mid-stream: reported with its text, all
#                   quick-stop, deltactl reset sends the fault reset (rising edge of bit 7)
#   heartbeat       node 3 stops its heartbeat mid-stream (the test writes 0 to its producer
#                   heartbeat time 0x1017 by SDO): the node detects it (its time-out 250 ms,
#                   measured from the capture), all drives quick-stop within 3 SYNC cycles
#   kill            SIGKILL the node (and its SYNC clock) mid-stream: the drives quick-stop
#                   by their own heartbeat consumer (1 s; EMCY 0x8130 within 250 ms of the
#                   time-out, from the capture) because the node wrote their 0x6007 = 3 at
#                   boot: they start with 0 (no reaction); pre-operational, they send no PDO,
#                   so the test reads each statusword 0x6041 by SDO and checks the responses
#   garbage         a foreign sender (cangen: random 29-bit frames, unknown 11-bit ids,
#                   short frames on the RPDO / TPDO ids, remote frames) changes nothing:
#                   no fault, the same setpoint stream as the clean csp run
#   reject-mode     node 2 does not support CSP: clear error, nothing enabled
#   sdo-abort       node 3 aborts the 0x6060 write with 0x06090030: error names both
#   sdo-timeout     node 4 answers no SDO (only a fake heartbeat): time-out on 0x1018
# Environment from the vcan harness (cmake/DeltaVcan.cmake). POSIX sh.
set -u
NAME=$1
B=${DELTA_BUILD_DIR:?} S=${DELTA_SOURCE_DIR:?}
NODE=$B/src/app/deltactd/deltactd
SIMD=$B/src/app/delta-simdrive/delta-simdrive
CTL=$B/src/app/deltactl/deltactl
SYNCCLK=$B/src/app/delta-sync/delta-sync
CAP=$B/tools/capture/delta-capture
BASE=$S/tests/vcan_can/can.yaml
IF=$VCAN0
. "$DELTA_VCAN_TOOLS/lib.sh"
rc=0
fail() { echo "FAIL $NAME: $*"; rc=1; }
say() { echo "$NAME: $*"; }

# ---- inputs: the pose file and the configuration
# (busybox awk has no sin/cos: a quintic smooth step back and forth every 0.5 s, at rest
# at both ends: 10 mm in x, 0.2 rad in phi)
dt=0.004
case "$NAME" in cst | csp-fd500 | csp-torque8 | csp-velocity8) dt=0.002 ;; fd1000) dt=0.001 ;; esac
awk -v dt=$dt 'BEGIN { print "t,x,y,z,phi"
             for (i = 0; i * dt <= 10; i++) { t = i * dt; h = int(t / 0.5); u = t / 0.5 - h
               s = u * u * u * (10 - 15 * u + 6 * u * u); if (h % 2 == 1) s = 1 - s
               printf "%.6f,%.9f,0,-0.732733,%.9f\n", t, 0.01 * s, 0.2 * s } }' >swing.csv
mode=csp_torque fd=false period=4000 dbr=0 pdo=""
case "$NAME" in
  cst) mode=cst_pd period=2000 ;;
  csp-fd500) period=2000 fd=true dbr=5000000 IF=$VCAN1 ;;
  csp-torque8) period=2000 pdo=csp_torque8 ;;
  csp-velocity8) mode=csp_velocity period=2000 pdo=csp_velocity8 ;;
  fd1000) period=1000 fd=true dbr=5000000 IF=$VCAN1 pdo=csp_torque8 ;;
esac
# heartbeat time-outs: 2 s both ways unless they are the scenario's subject
hbt=2000 cons=2000
case "$NAME" in kill) cons=1000 ;; esac
sed -e "s|^  mode: .*|  mode: $mode           # per scenario|" \
    -e "s|^  fd: false .*|  fd: $fd|" -e "s|^  data_bitrate: .*|  data_bitrate: $dbr|" \
    -e "s|^  period_us: .*|  period_us: $period|" -e "s|^  file: .*|  file: $PWD/swing.csv|" \
    -e "s|heartbeat_timeout_ms: 250|heartbeat_timeout_ms: $hbt|" -e "s|consumer_heartbeat_ms: 250|consumer_heartbeat_ms: $cons|" \
    -e "s|eds: \.\./\.\./config/eds/|eds: $S/config/eds/|" \
    "$BASE" >run.yaml
# the SDO time-out: 1 s (a loaded guest stalls the drives' answers during the boot for a
# few hundred ms), the configured 200 ms where it is the subject
[ "$NAME" = sdo-timeout ] || sed -i -e "s|^  sdo_timeout_ms: 200|  sdo_timeout_ms: 1000|" run.yaml
# heartbeat: the node watches node 3 with the configured 250 ms
[ "$NAME" = heartbeat ] && sed -i -e "/node_id: 3,/s|heartbeat_timeout_ms: $hbt|heartbeat_timeout_ms: 250|" run.yaml
[ "$NAME" = fault ] && printf 'status:\n  socket: %s/status.sock\n' "$PWD" >>run.yaml
# a PDO preset for every drive
[ -n "$pdo" ] && sed -i -e "s|node_id: \([1-4]\),|node_id: \1, pdo: $pdo,|" run.yaml
if [ "$NAME" = sdo-timeout ]; then
  SIMARGS="--nodes 1,2,3 --gear 10 --period-us $period"
else
  SIMARGS="--node-config run.yaml"
fi
# the identifiers of one cycle for the SYNC clock: TPDO1/2, RPDO1, RPDO2 (not in CST)
WAIT=0x181,0x182,0x183,0x184,0x281,0x282,0x283,0x284,0x201,0x202,0x203,0x204
[ "$mode" = cst_pd ] || WAIT=$WAIT,0x301,0x302,0x303,0x304
# the 8-byte presets: TPDO1 and RPDO1 (csp_velocity8's RPDO2 comes only when the controlword changes)
[ -n "$pdo" ] && WAIT=0x181,0x182,0x183,0x184,0x201,0x202,0x203,0x204
# garbage: the clock counts identifiers, not lengths, so a foreign short frame on an id it
# waits for would end a cycle early; the foreign frames go to RPDO1 and TPDO2 ids, and the
# clock waits for the TPDO1s and the node's last frames, the RPDO2s
[ "$NAME" = garbage ] && WAIT=0x181,0x182,0x183,0x184,0x301,0x302,0x303,0x304
SYNCFD=""
[ "$fd" = true ] && SYNCFD=--fd

# ---- processes
vcan_start_candump "$IF" bus.log || exit 1
before=$(vcan_receivers "$IF")
extra=""
case "$NAME" in
  fault) extra="--signal-fault 2:0x2310" ;;
  reject-mode) extra="--reject-mode 2:csp" ;;
  kill) extra="--abort-connection 0" ;;  # no reaction of their own: the node's 0x6007 write decides
  sdo-abort) extra="--sdo-abort 3:0x6060:0x06090030" ;;
esac
# shellcheck disable=SC2086
"$SIMD" --iface "$IF" $SIMARGS --lockstep --rate 2000 $extra 2>sim.log &
sim=$!
vcan_wait_receivers "$IF" $((before + 1)) || fail "delta-simdrive does not listen"
hb=""
if [ "$NAME" = sdo-timeout ]; then  # node 4: a heartbeat, no SDO server
  # (one cansend costs a good part of a second of the emulated guest's CPU: few of them)
  # (the node must see a boot-up after it started: repeated)
  (while :; do cansend "$IF" 704#00; sleep 0.2; cansend "$IF" 704#05; sleep 0.2; done) &
  hb=$!
fi
# shellcheck disable=SC2086
"$SYNCCLK" --iface "$IF" --period-us "$period" --stall-ms 2000 --min-cycle-us "$period" --wait "$WAIT" $SYNCFD >sync.log 2>&1 &
syn=$!
"$NODE" --config run.yaml --iface "$IF" --lockstep-sync-consumer >node.log 2>&1 &
node=$!

# Waits: for a log line (the boot's, where the node's own time-outs decide) until it comes
# or the node exited, with a last-resort bound of 60 s of wall clock (whole seconds of
# /proc/uptime); for running cycles, N more SYNCs in the capture (vcan_wait_syncs: fails
# only on a bus without SYNCs for 60 s).
now() { cut -d. -f1 /proc/uptime; }
T0=$(cut -d' ' -f1 /proc/uptime)
since() { awk -v a="$T0" -v b="$(cut -d' ' -f1 /proc/uptime)" 'BEGIN { printf "%.1f", b - a }'; }
wait_log() {  # wait_log FILE PATTERN [SECONDS]
  _end=$(($(now) + ${3:-60}))
  while ! grep -q "$2" "$1" 2>/dev/null; do
    [ "$(now)" -lt $_end ] || return 1
    kill -0 $node 2>/dev/null || { grep -q "$2" "$1" 2>/dev/null; return; }
    sleep 0.1
  done
  return 0
}
wait_syncs() { vcan_wait_syncs bus.log "$1"; }  # wait_syncs N: N more SYNCs on the bus
# wait_running PATTERN FILE: until FILE has PATTERN, at most 500 SYNC cycles
wait_running() { vcan_wait_cycles bus.log 500 "grep -q '$1' $2"; }
ready() {
  if wait_log node.log "all drives in operation enabled: ready"; then say "ready $(since) s after the start"
  else fail "the node was not ready: $(grep -m1 "\[error\]" node.log)"; fi
}

case "$NAME" in
  csp | cst | csp-fd500 | csp-torque8 | csp-velocity8 | fd1000)
    ready
    wait_syncs 80 || fail "the bus stalled before 80 SYNCs after ready"
    ;;
  fault)
    ready
    wait_syncs 30
    kill -USR1 $sim
    wait_running "fault: drives" node.log || fail "the node never reported the fault"
    wait_syncs 10
    "$CTL" --socket "$PWD/status.sock" reset >ctl.log 2>&1 || fail "deltactl reset failed: $(cat ctl.log)"
    wait_syncs 20
    ;;
  heartbeat)
    ready
    wait_syncs 30
    cansend "$IF" 603#2B17100000000000  # node 3: producer heartbeat time 0x1017 = 0 ms (off)
    wait_running "heartbeat lost" node.log || fail "the node did not report the heartbeat loss of node 3"
    wait_syncs 10
    ;;
  kill)
    ready
    wait_syncs 30
    kill -KILL $node $syn
    say "node and its SYNC clock killed"
    # the drives' consumer time (1 s of wall clock; no SYNC on the bus any more: a bound of
    # 30 s), then each drive's statusword by SDO (expedited upload)
    _e=$(($(now) + 30))
    until grep -q "node 4: EMCY 0x8130" sim.log || [ "$(now)" -ge $_e ]; do sleep 0.1; done
    grep -q "node 4: EMCY 0x8130" sim.log || fail "node 4 sent no EMCY 0x8130 after the kill"
    for n in 1 2 3 4; do cansend "$IF" 60$n#4041600000000000; done
    # the last answer on the bus (the capture file lags; at most 30 s)
    _e=$(($(now) + 30))
    until grep -q " 584#4B416000" bus.log || [ "$(now)" -ge $_e ]; do sleep 0.2; done
    ;;
  garbage)
    ready
    wait_syncs 20
    cangen "$IF" -e -g 1 -n 150 &
    g1=$!
    cangen "$IF" -I 6F0 -L r -g 1 -n 50 &
    g2=$!
    for k in 1 2 3 4; do
      cansend "$IF" 20$k#0F00; cansend "$IF" 28$k#01; cansend "$IF" 28$k#37; cansend "$IF" 20$k#R
    done
    wait_syncs 60 || fail "the bus stalled before 60 SYNCs since the foreign frames began"
    wait $g1 $g2
    ;;
  reject-mode) wait_log node.log "node 2.*mode" || fail "no error naming node 2 and the mode" ;;
  sdo-abort) wait_log node.log "node 3: SDO .*0x6060.*0x06090030" || fail "no error naming 0x6060 and abort code 0x06090030" ;;
  sdo-timeout) wait_log node.log "node 4: SDO .*0x1018" || fail "no SDO time-out error naming node 4 and 0x1018" ;;
esac
nrc=0
if [ "$NAME" != kill ]; then
  kill -TERM $node 2>/dev/null
  wait $node
  nrc=$?
  kill -TERM $syn 2>/dev/null
  wait $syn
fi
[ -n "$hb" ] && kill $hb 2>/dev/null
kill -TERM $sim 2>/dev/null
wait $sim
src=$?
vcan_stop_candump
say "deltactd exit $nrc, delta-simdrive exit $src, $(grep -c . bus.log) frames captured; SYNC clock: $(tail -n 1 sync.log)"

# ---- the capture
capture() {
  "$CAP" bus.log --config run.yaml "$@" >capture.txt 2>&1
  crc=$?
  cat capture.txt
  [ $crc -eq 0 ] || fail "delta-capture: exit $crc"
}
value() { awk -F'\t' -v k="$1" '$1 == "CAPTURE" && $2 == k { print $3 }' "${2:-capture.txt}"; }
# ms A B: (B - A) in ms, with three decimals
ms() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f", 1000 * (b - a) }'; }
[ "$src" -eq 0 ] || fail "delta-simdrive exited with $src"
case "$NAME" in
  csp | cst | csp-fd500 | csp-torque8 | csp-velocity8 | fd1000 | garbage)
    m=csp
    [ "$NAME" = cst ] && m=cst
    [ "$nrc" -eq 0 ] || fail "deltactd exited with $nrc"
    grep -q "controlled stop complete" node.log || fail "no controlled stop at the end"
    grep -q "fault:\|state [0-9] -> 6" node.log && fail "the node reported a fault"
    if [ "$NAME" = garbage ]; then
      capture --expect-mode all:$m --expect-state all:operation_enabled --min-enabled-cycles 60 \
        --expect-no-emcy --allow-emcy 0x8210 --allow-emcy 0x8130
      [ "$(value unknown_frames)" -ge 200 ] || fail "the foreign frames are not in the capture"
      [ "$(value malformed)" -ge 12 ] || fail "the short frames on the PDO ids are not in the capture"
      # The setpoint stream against the clean CSP run of this suite (run before this one,
      # in ../can_csp.work): the RPDO payloads of the mapped length from trajectory sample 1
      # on, byte for byte (lock-step: the same cycles whatever the load). Sample 1 is drive 1's
      # first target after the trajectory's start at 0 counts: found back from its first
      # target 50 counts or more off, through the targets growing away from 0 (the hold before
      # the trajectory, at what the drives sagged while enabling, depends on the order in
      # which they booted, and so on the guest's speed).
      stream() {
        awk -v i="$IF" '$2 == i { split($3, a, "#"); if (a[1] ~ /^[23]0[1-4]$/ && length(a[2]) == 12) print $3 }' "$1" |
          awk 'function le32(h,  v, k) { v = 0
                 for (k = 7; k >= 1; k -= 2) v = v * 256 + 16 * (index(X, substr(h, k, 1)) - 1) + index(X, substr(h, k + 1, 1)) - 1
                 return v >= 2147483648 ? v - 4294967296 : v }
               function mag(v) { return v < 0 ? -v : v }
               BEGIN { X = "0123456789ABCDEF" }
               { line[NR] = $0 }
               /^201#0F00/ { n1++; at[n1] = NR; q[n1] = le32(substr($0, 9, 8)); if (!far && mag(q[n1]) >= 50) far = n1 }
               END {
                 if (!far) exit
                 k = far
                 while (k > 1 && q[k - 1] != 0 && mag(q[k - 1]) < mag(q[k])) k--
                 if (k == 1 || q[k - 1] != 0) exit
                 for (j = at[k]; j <= NR; j++) print line[j]
               }' | head -n 480
      }
      if [ -f ../can_csp.work/bus.log ]; then
        stream ../can_csp.work/bus.log >clean.stream
        stream bus.log >garbage.stream
        n=$(grep -c . garbage.stream) nc=$(grep -c . clean.stream)
        [ "$n" -ge 480 ] || fail "only $n setpoint frames to compare"
        [ "$nc" -ge 480 ] || fail "only $nc setpoint frames in the clean run's capture"
        cmp -s clean.stream garbage.stream || fail "the setpoint stream differs from the clean run's: $(cmp clean.stream garbage.stream)"
        say "setpoint stream: $n RPDOs identical to the clean run's"
      else
        say "no clean run to compare the setpoint stream with (../can_csp.work/bus.log)"
      fi
    else
      # 0x6072 = limits.torque / gear / rated (3200 mN m read from 0x6076) in per mille, rounded down
      capture --expect-mode all:$m --expect-nmt start --expect-state all:operation_enabled \
        --min-enabled-cycles 60 --expect-no-emcy --allow-emcy 0x8130 --strict --load-window 10 \
        --expect-sdo-read all:0x1000:0 --expect-sdo-read all:0x1008:0 --expect-sdo-read all:0x100A:0 \
        --expect-sdo-write all:0x6007:0:3 --expect-sdo-write all:0x605A:0:2 --expect-sdo-write all:0x1006:0:$period \
        --expect-sdo-write 1:0x6072:0:4687 --expect-sdo-write 4:0x6072:0:156 \
        --expect-sdo-write "1:0x2010:0:s=crank1 left arm"
      for n in 1 2 3 4; do
        grep -q "node $n (.*): device type 0x00020192 (profile 402).* device name 'delta-ct simulated CiA 402 servo drive'" node.log ||
          fail "the node's log does not name node $n's device type and name"
        grep -q "(node $n): boot checked against $S/config/eds/delta-sim-drive.eds (.* objects), identity expected 0x00000DE1 / 0x00005D01" node.log ||
          fail "the node's log does not say node $n was checked against the simulated drives' EDS"
      done
      # the node's figure: "bus load X % of the cycle (Y us)"
      computed=$(sed -n 's/.*bus load \([0-9.]*\) % of the cycle (\([0-9.]*\) us).*/\1 \2/p' node.log | head -n 1)
      cap_us=$(value window_cycle_busy_us)
      cap_pct=$(value window_cycle_load_pct)
      fpc=$(value window_frames_per_cycle)
      say "bus load computed by the node: ${computed% *} % (${computed#* } us per cycle); captured over $(value window_cycles) cycles: $cap_pct %, $cap_us us, $fpc frames per cycle (SYNC $(value window_sync_per_cycle), PDO $(value window_pdo_per_cycle), heartbeat $(value window_heartbeat_per_cycle), other $(value window_other_per_cycle))"
      echo "BUSLOAD $NAME computed_pct=${computed% *} computed_us=${computed#* } captured_us=$cap_us captured_pct=$cap_pct frames_per_cycle=$fpc"
      [ -n "$computed" ] || fail "no bus load line in the node's log"
      [ -n "$cap_us" ] || fail "no streaming window in the capture"
      # the same frames with the same bits: bus time per cycle within 2 % (heartbeats per
      # configured period over the window's wall time)
      awk -v c="${computed#* }" -v m="${cap_us:-0}" 'BEGIN { d = (m - c) / c; if (d < 0) d = -d; exit !(d <= 0.02) }' ||
        fail "captured bus time per cycle $cap_us us vs computed ${computed#* } us"
      # the budget the node refuses on: every PDO at its highest rate
      worst=$(sed -n 's/.*worst case \([0-9.]*\) % .*/\1/p' node.log | head -n 1)
      say "worst case computed by the node: $worst %; event-driven RPDOs in the capture: $(value event_rpdos), at least $(value event_rpdo_min_cycles) of the master's cycles apart ($(value event_rpdo_min_syncs) SYNCs, $(value event_rpdo_min_ms) ms)"
      echo "BUSLOAD_WORST $NAME worst_pct=$worst event_rpdos=$(value event_rpdos) event_min_cycles=$(value event_rpdo_min_cycles)"
      case "$NAME" in
        csp-torque8 | csp-velocity8)
          awk -v w="${worst:-100}" 'BEGIN { exit !(w <= 70.0) }' || fail "worst-case bus load $worst % above 70 %"
          ;;
      esac
      if [ "$NAME" = csp-velocity8 ]; then
        # the controlword frames of the enable sequence and the stop, none while streaming
        [ "$(value event_rpdos)" -ge 12 ] || fail "only $(value event_rpdos) event-driven controlword frames (4 drives x shutdown, switch on, enable)"
        [ "$(value event_rpdo_min_cycles)" -ge 2 ] || fail "event-driven RPDOs $(value event_rpdo_min_cycles) of the master's cycles apart (inhibit 2)"
        [ "$(value window_event_pdo_per_cycle)" = 0 ] || fail "event-driven RPDOs in the streaming window ($(value window_event_pdo_per_cycle) per cycle)"
      fi
    fi
    ;;
  fault)
    grep -q "EMCY 0x2310" node.log || fail "the node's log does not name EMCY 0x2310"
    grep -q "node 2: EMCY 0x2310 [a-z]" node.log || fail "the node's log has no text for EMCY 0x2310"
    capture --expect-emcy 2:0x2310 --expect-state 2:fault --stopped-after emcy:2 --expect-safe-within 3 \
      --expect-fault-reset 2 --expect-no-emcy --allow-emcy 0x2310 --allow-emcy 0x8130 --min-enabled-cycles 25
    say "safe state $(value safe_state_cycles) SYNC cycles after the EMCY"
    ;;
  heartbeat)
    grep -q "heartbeat lost" node.log || fail "the node did not report the heartbeat loss of node 3"
    capture --expect-hb-loss 3 --stopped-after hb-loss:3 --expect-safe-within 3 --min-enabled-cycles 25 \
      --expect-no-emcy --allow-emcy 0x8130
    # detection: the node's first quick stop / disable is not before the time-out ran out
    t_loss=$(value hb_loss_first_s) t_qs=$(value quick_stop_or_disable_first_s)
    say "node 3's heartbeat time-out (last heartbeat + 250 ms) at $t_loss s, the node's first quick stop at $t_qs s ($(ms "$t_loss" "$t_qs") ms later, $(value safe_state_cycles) SYNC cycles to the safe state)"
    awk -v a="$t_loss" -v b="$t_qs" 'BEGIN { exit !(a != "" && b != "" && b >= a) }' ||
      fail "the quick stop at $t_qs s is before the time-out ran out ($t_loss s)"
    ;;
  kill)
    # Pre-operational after EMCY 0x8130, the drives send no PDO: their statuswords by SDO.
    capture --expect-state all:operation_enabled --expect-emcy 1:0x8130 --expect-emcy 2:0x8130 \
      --expect-emcy 3:0x8130 --expect-emcy 4:0x8130 --stopped-after master-loss \
      --expect-sdo-state all:quick_stop_active,switch_on_disabled --min-enabled-cycles 25 \
      --expect-sdo-write all:0x6007:0:3
    for n in 1 2 3 4; do
      grep -q "node $n: quick stop active" sim.log || fail "node $n did not quick-stop on its own"
    done
    # the drives' reaction time from the capture: the first EMCY after the master's last
    # heartbeat + 1 s; not before it, and within 250 ms more (a loaded emulated guest
    # schedules the drives' 1 ms timer late)
    t_ml=$(value master_loss_first_s) t_em=$(value emcy_first_s)
    say "master's heartbeat time-out (last heartbeat + 1 s) at $t_ml s, the first EMCY 0x8130 at $t_em s ($(ms "$t_ml" "$t_em") ms later)"
    awk -v a="$t_ml" -v b="$t_em" 'BEGIN { exit !(a != "" && b != "" && b >= a - 0.001 && b <= a + 0.25) }' ||
      fail "the drives' EMCY at $t_em s is not within [0, 250] ms of the time-out ($t_ml s)"
    ;;
  reject-mode)
    capture --expect-no-enable
    ;;
  sdo-abort)
    capture --expect-sdo-abort 3:0x6060:0x06090030 --expect-no-enable
    ;;
  sdo-timeout)
    capture --expect-sdo-timeout 4:0x1018 --expect-no-enable
    ;;
esac
if [ $rc -ne 0 ]; then
  echo "--- deltactd"; tail -n 30 node.log; echo "--- delta-simdrive"; tail -n 20 sim.log; echo "--- delta-sync"; cat sync.log
fi
exit $rc
