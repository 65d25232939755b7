#!/bin/sh
# scenario.sh NAME: one CANopen scenario on a kernel bus, as separate processes:
#   delta-simdrive --node-config   four simulated CiA 402 drives (inertia plant, q = 0 at start)
#   deltactd                       the node: boot, enable, follow swing.csv (a 1 Hz swing
#                                  from rest at the pose of q = 0), SYNC producer
#   candump -L                     the capture, checked by delta-capture against the
#                                  node's configuration; plus cangen / cansend / deltactl
#                                  as the scenario needs
# Each asserts on the processes' logs and exit codes and on the capture. Names:
#   csp cst         boot to operation enabled in CSP / CST, stream ~1.5 s, controlled stop
#   fault           node 2 faults with EMCY 0x2310: reported with its text, all quick-stop,
#                   deltactl reset sends the fault reset (rising edge of controlword bit 7)
#   heartbeat       node 3 stops its heartbeat: the node detects it (time-out 250 ms from
#                   the capture), all drives quick-stop
#   kill            SIGKILL the node mid-stream: the drives quick-stop by their own
#                   heartbeat consumer (250 ms); SYNCs from cansend show their statuswords
#   garbage         a foreign sender (cangen: random 29-bit frames, unknown 11-bit ids,
#                   short frames on the RPDO / TPDO ids, remote frames) changes nothing:
#                   no fault, the same setpoint stream as the clean run
#   reject-mode     node 2 does not support CSP: clear error, nothing enabled
#   sdo-abort       node 3 aborts the 0x6060 write with 0x06090030: error names both
#   sdo-timeout     node 4 answers no SDO (only a fake heartbeat): time-out on 0x1018
#   busload-csp250 busload-cst500 busload-fd500
#                   the node's bus load figure against the capture's (streaming window)
# Environment from the vcan harness (cmake/DeltaVcan.cmake). POSIX sh.
set -u
NAME=$1
B=${DELTA_BUILD_DIR:?} S=${DELTA_SOURCE_DIR:?}
NODE=$B/src/app/deltactd/deltactd
SIMD=$B/src/app/delta-simdrive/delta-simdrive
CTL=$B/src/app/deltactl/deltactl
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
case "$NAME" in busload-cst500 | busload-fd500) dt=0.002 ;; esac
awk -v dt=$dt 'BEGIN { print "t,x,y,z,phi"
             for (i = 0; i * dt <= 10; i++) { t = i * dt; h = int(t / 0.5); u = t / 0.5 - h
               s = u * u * u * (10 - 15 * u + 6 * u * u); if (h % 2 == 1) s = 1 - s
               printf "%.6f,%.9f,0,-0.732733,%.9f\n", t, 0.01 * s, 0.2 * s } }' >swing.csv
mode=csp_torque fd=false period=4000 dbr=0
case "$NAME" in
  cst | busload-cst500) mode=cst_pd ;;
esac
case "$NAME" in
  busload-cst500) period=2000 ;;
  busload-fd500) period=2000 fd=true dbr=5000000 IF=$VCAN1 ;;
esac
sed -e "s|^  mode: .*|  mode: $mode           # per scenario|" \
    -e "s|^  fd: false .*|  fd: $fd|" -e "s|^  data_bitrate: .*|  data_bitrate: $dbr|" \
    -e "s|^  period_us: .*|  period_us: $period|" -e "s|^  file: .*|  file: $PWD/swing.csv|" "$BASE" >run.yaml
[ "$NAME" = fault ] && printf 'status:\n  socket: %s/status.sock\n' "$PWD" >>run.yaml
if [ "$NAME" = sdo-timeout ]; then
  SIMARGS="--nodes 1,2,3 --gear 10 --period-us $period"
else
  SIMARGS="--node-config run.yaml"
fi

# ---- processes
vcan_start_candump "$IF" bus.log || exit 1
before=$(vcan_receivers "$IF")
extra=""
case "$NAME" in
  fault) extra="--fault-at 2:2.5:0x2310" ;;
  heartbeat) extra="--stop-heartbeat 3:3.5" ;;
  reject-mode) extra="--reject-mode 2:csp" ;;
  sdo-abort) extra="--sdo-abort 3:0x6060:0x06090030" ;;
esac
# shellcheck disable=SC2086
"$SIMD" --iface "$IF" $SIMARGS --rate 2000 $extra 2>sim.log &
sim=$!
vcan_wait_receivers "$IF" $((before + 1)) || fail "delta-simdrive does not listen"
hb=""
if [ "$NAME" = sdo-timeout ]; then  # node 4: a heartbeat, no SDO server
  (while :; do cansend "$IF" 704#00; cansend "$IF" 704#05; sleep 0.05; done) &
  hb=$!
fi
dur=4
case "$NAME" in
  heartbeat) dur=6 ;;
  reject-mode | sdo-abort | sdo-timeout) dur=2.5 ;;
  kill | fault) dur=0 ;;
esac
"$NODE" --config run.yaml --iface "$IF" --duration "$dur" >node.log 2>&1 &
node=$!

wait_log() {  # wait_log FILE PATTERN SECONDS
  _i=0
  while ! grep -q "$2" "$1" 2>/dev/null; do
    sleep 0.1
    _i=$((_i + 1))
    [ $_i -ge $(($3 * 10)) ] && return 1
  done
  return 0
}

case "$NAME" in
  fault)
    wait_log node.log "fault: drives" 15 || fail "the node never reported the fault"
    sleep 0.2
    "$CTL" --socket "$PWD/status.sock" reset >ctl.log 2>&1 || fail "deltactl reset failed: $(cat ctl.log)"
    sleep 0.5
    kill -TERM $node
    ;;
  kill)
    wait_log node.log "ready" 15 || fail "never ready"
    sleep 0.5
    kill -KILL $node
    say "node killed"
    i=0
    while [ $i -lt 10 ]; do cansend "$IF" 080#; sleep 0.05; i=$((i + 1)); done
    ;;
  garbage)
    wait_log node.log "ready" 15 || fail "never ready"
    cangen "$IF" -e -g 1 -n 400 &
    g1=$!
    cangen "$IF" -I 6F0 -L r -g 3 -n 100 &
    g2=$!
    for k in 1 2 3 4; do
      cansend "$IF" 20$k#0F00; cansend "$IF" 30$k#01; cansend "$IF" 18$k#37; cansend "$IF" 20$k#R
      sleep 0.05
    done
    wait $g1 $g2
    ;;
esac
wait $node
nrc=$?
[ -n "$hb" ] && kill $hb 2>/dev/null
# three more SYNCs: the statuswords the drives were left in
for k in 1 2 3; do cansend "$IF" 080#; sleep 0.05; done
kill -TERM $sim 2>/dev/null
wait $sim
src=$?
vcan_stop_candump
say "deltactd exit $nrc, delta-simdrive exit $src, $(grep -c . bus.log) frames captured"

# ---- the capture
capture() {
  "$CAP" bus.log --config run.yaml "$@" >capture.txt 2>&1
  crc=$?
  cat capture.txt
  [ $crc -eq 0 ] || fail "delta-capture: exit $crc"
}
value() { awk -F'\t' -v k="$1" '$1 == "CAPTURE" && $2 == k { print $3 }' "${2:-capture.txt}"; }
[ "$src" -eq 0 ] || fail "delta-simdrive exited with $src"
case "$NAME" in
  csp | cst | garbage)
    m=csp
    [ "$NAME" = cst ] && m=cst
    [ "$nrc" -eq 0 ] || fail "deltactd exited with $nrc"
    grep -q "all drives in operation enabled: ready" node.log || fail "node never ready"
    grep -q "controlled stop complete" node.log || fail "no controlled stop at the end"
    grep -q "fault:\|state [0-9] -> 6" node.log && fail "the node reported a fault"
    if [ "$NAME" = garbage ]; then
      capture --expect-mode all:$m --expect-state all:operation_enabled --min-enabled-cycles 50 \
        --expect-no-emcy --allow-emcy 0x8210 --allow-emcy 0x8130
      [ "$(value unknown_frames)" -ge 400 ] || fail "the foreign frames are not in the capture"
      [ "$(value malformed)" -ge 12 ] || fail "the short frames on the PDO ids are not in the capture"
      # The setpoint stream against the clean CSP run of this suite (run before this one,
      # in ../can_csp.work): the RPDO payloads of the mapped length from the first target
      # position off zero (trajectory sample 1) on, byte for byte.
      stream() {
        awk -v i="$IF" '$2 == i { split($3, a, "#"); if (a[1] ~ /^[23]0[1-4]$/ && length(a[2]) == 12) print $3 }' "$1" |
          awk 'f || (/^201#0F00/ && substr($0, 9, 8) != "00000000") { f = 1 } f' | head -n 400
      }
      if [ -f ../can_csp.work/bus.log ]; then
        stream ../can_csp.work/bus.log >clean.stream
        stream bus.log >garbage.stream
        n=$(grep -c . garbage.stream)
        [ "$n" -ge 400 ] || fail "only $n setpoint frames to compare"
        cmp -s clean.stream garbage.stream || fail "the setpoint stream differs from the clean run's: $(cmp clean.stream garbage.stream)"
        say "setpoint stream: $n RPDOs identical to the clean run's"
      else
        say "no clean run to compare the setpoint stream with (../can_csp.work/bus.log)"
      fi
    else
      capture --expect-mode all:$m --expect-nmt start --expect-state all:operation_enabled \
        --min-enabled-cycles 50 --expect-no-emcy --allow-emcy 0x8130 --strict
    fi
    ;;
  fault)
    grep -q "EMCY 0x2310" node.log || fail "the node's log does not name EMCY 0x2310"
    grep -q "node 2: EMCY 0x2310 [a-z]" node.log || fail "the node's log has no text for EMCY 0x2310"
    capture --expect-emcy 2:0x2310 --expect-state 2:fault --stopped-after emcy:2 --expect-safe-within 3 \
      --expect-fault-reset 2 --expect-no-emcy --allow-emcy 0x2310 --allow-emcy 0x8130
    ;;
  heartbeat)
    grep -q "heartbeat lost" node.log || fail "the node did not report the heartbeat loss of node 3"
    capture --expect-hb-loss 3 --stopped-after hb-loss:3 --expect-safe-within 3
    ;;
  kill)
    # The drives go pre-operational with EMCY 0x8130 (no PDOs after it): the quick stop is
    # in the drives' own log, the EMCYs in the capture.
    capture --expect-state all:operation_enabled --expect-emcy 1:0x8130 --expect-emcy 2:0x8130 \
      --expect-emcy 3:0x8130 --expect-emcy 4:0x8130
    for n in 1 2 3 4; do
      grep -q "node $n: quick stop active" sim.log || fail "node $n did not quick-stop on its own"
    done
    ;;
  reject-mode)
    grep -qi "node 2.*mode" node.log || fail "no error naming node 2 and the mode"
    capture --expect-no-enable
    ;;
  sdo-abort)
    grep -q "node 3: SDO .*0x6060.*0x06090030" node.log || fail "no error naming 0x6060 and abort code 0x06090030"
    capture --expect-sdo-abort 3:0x6060:0x06090030 --expect-no-enable
    ;;
  sdo-timeout)
    grep -q "node 4: SDO .*0x1018" node.log || fail "no SDO time-out error naming node 4 and 0x1018"
    capture --expect-sdo-timeout 4:0x1018 --expect-no-enable
    ;;
  busload-*)
    [ "$nrc" -eq 0 ] || fail "deltactd exited with $nrc"
    # the node's figure: "bus load X % of the cycle (Y us)"
    computed=$(sed -n 's/.*bus load \([0-9.]*\) % of the cycle (\([0-9.]*\) us).*/\1 \2/p' node.log | head -n 1)
    # streaming window: from 0.2 s after the first enable-operation RPDO to the last one
    t_a=$(awk '/ 20[1-4]#(#[0-9A-F])?0F00/ { sub(/^\(/, "", $1); sub(/\)$/, "", $1); printf "%.6f\n", $1 + 0.2; exit }' bus.log)
    t_z=$(awk '/ 20[1-4]#(#[0-9A-F])?0F00/ { sub(/^\(/, "", $1); sub(/\)$/, "", $1); t = $1 } END { printf "%.6f\n", t }' bus.log)
    awk -v a="$t_a" -v z="$t_z" '{ t = substr($1, 2, length($1) - 2) + 0 } t >= a && t <= z' bus.log >window.log
    "$CAP" window.log --config run.yaml --quiet >capture.txt 2>&1
    cat capture.txt
    cap_pct=$(value cycle_load_pct)
    cap_us=$(value cycle_busy_us)
    fpc=$(value frames_per_cycle)
    say "computed by the node: $computed (load %, us per cycle); captured: $cap_pct % over the window, $cap_us us per SYNC interval, $fpc frames per cycle"
    echo "BUSLOAD $NAME computed_pct=${computed% *} computed_us=${computed#* } captured_us=$cap_us captured_pct=$cap_pct frames_per_cycle=$fpc"
    [ -n "$computed" ] || fail "no bus load line in the node's log"
    # the same frames with the same bits: bus time per cycle within 2 % (heartbeats counted
    # per configured period, their phase in a short window; boot SDOs outside it)
    awk -v c="${computed#* }" -v m="$cap_us" 'BEGIN { d = (m - c) / c; if (d < 0) d = -d; exit !(d <= 0.02) }' ||
      fail "captured bus time per cycle $cap_us us vs computed ${computed#* } us"
    ;;
esac
if [ $rc -ne 0 ]; then
  echo "--- deltactd"; tail -n 30 node.log; echo "--- delta-simdrive"; tail -n 20 sim.log
fi
exit $rc
