#!/bin/sh
# vcan_simdrive.sh SIMDRIVE: delta-simdrive as its own process on a real kernel bus,
# driven with can-utils' cansend and checked only through candump's log (independent of
# the project's codecs): boot-up of four nodes, SDO answers and aborts (injected abort,
# mode not supported), NMT start, TPDO on SYNC, heartbeat producer and an injected
# heartbeat stop, an injected fault with its EMCY, clean exit on SIGTERM.
set -u
SD=$1
IF=$VCAN0
. "$DELTA_VCAN_TOOLS/lib.sh"
rc=0
fail() { echo "FAIL: $*"; rc=1; }
now() { cut -d. -f1 /proc/uptime; }
# wait_for COND: until the shell command COND succeeds; a bound of 60 s of wall clock (the
# drives run on it: the fault at 1.5 s of their time, heartbeats every 100 ms).
wait_for() {
  _e=$(($(now) + 60))
  until eval "$1"; do [ "$(now)" -lt $_e ] || return 1; sleep 0.1; done
}

vcan_start_candump "$IF" bus.log || fail "candump does not start"
"$SD" --iface "$IF" --nodes 1,2,3,4 --heartbeat-ms 100 --reject-mode 1:cst \
  --sdo-abort 2:0x6502:0x06060000 --fault-at 3:1.5:0x2310 --stop-heartbeat 4:0.8 2>sim.log &
sim=$!
# wait for the injected fault (a guest may be slow to start processes), then talk
wait_for "grep -q ' $IF 083#' bus.log" || fail "no EMCY from node 3 within 60 s"
cansend "$IF" 601#4000100000000000   # upload 0x1000:00 from node 1
sleep 0.05
cansend "$IF" 602#4002650000000000   # upload 0x6502:00 from node 2 (injected abort)
sleep 0.05
cansend "$IF" 601#2F6060000A000000   # download 0x6060 = 10 (CST) to node 1: not supported
sleep 0.05
cansend "$IF" 602#2F6060000A000000   # the same to node 2: supported
sleep 0.05
cansend "$IF" 000#0100               # NMT start all
sleep 0.1
cansend "$IF" 080#                   # SYNC: TPDO1 (statusword) from every node
# until the answers to all of it and 15 of node 1's heartbeats are in the capture
wait_for "grep -q ' $IF 582#6060600000000000' bus.log && grep -q ' $IF 184#' bus.log && [ \$(grep -c ' $IF 701#' bus.log) -ge 15 ]" ||
  fail "the answers or 15 heartbeats of node 1 are not in the capture within 60 s"
kill -TERM $sim
wait $sim
src=$?
vcan_stop_candump
cat sim.log

[ $src -eq 0 ] || fail "delta-simdrive exited with $src after SIGTERM"
grep -q "stopping:" sim.log || fail "no clean shutdown message"
for n in 1 2 3 4; do
  grep -q " $IF 70$n#00" bus.log || fail "no boot-up frame from node $n"
done
for n in 1 2 4; do
  grep -q " $IF 18$n#4002" bus.log || fail "no TPDO1 'switch on disabled' (0x0240) from node $n on SYNC"
done
grep -q " $IF 183#0802" bus.log || fail "no TPDO1 'fault' (0x0208) from node 3 on SYNC"
grep -q " $IF 581#4300100092010200" bus.log || fail "0x1000 upload: expected 43 00 10 00 92 01 02 00"
grep -q " $IF 582#8002650000000606" bus.log || fail "injected abort 0x06060000 on 0x6502 missing"
grep -q " $IF 581#8060600030000906" bus.log || fail "mode 10 on node 1: abort 0x06090030 missing"
grep -q " $IF 582#6060600000000000" bus.log || fail "mode 10 on node 2: download response missing"
grep -q " $IF 083#1023030000000000" bus.log || fail "EMCY 0x2310 (register 0x03) from node 3 missing"
grep -q " $IF 701#05" bus.log || fail "node 1 heartbeat 'operational' missing after NMT start"
hb1=$(grep -c " $IF 701#" bus.log)
hb4=$(grep -c " $IF 704#" bus.log)
# node 1's heartbeat period from the capture's time stamps: the median spacing of all its
# heartbeats after the boot-up (pre-operational and operational: the producer runs in both;
# a late wake-up of a loaded machine moves single frames, not the median of some 25 - the
# operational ones alone are the last three or four, too few for a median)
grep " $IF 701#" bus.log | grep -v " $IF 701#00" |
  awk '{ t = substr($1, 2, length($1) - 2); if (n++) printf "%.1f\n", 1000 * (t - p); p = t }' >hb1-spacing.txt
med=$(sort -n hb1-spacing.txt | awk '{ v[NR] = $1 } END { if (NR) printf "%.1f", v[int((NR + 1) / 2)] }')
echo "candump: node 1 sent $hb1 heartbeat/boot-up frames (median spacing ${med:-?} ms), node 4 $hb4 (stopped at 0.8 s)"
[ "$hb1" -ge 15 ] || fail "node 1: only $hb1 heartbeats"
awk -v m="${med:-0}" 'BEGIN { exit !(m >= 90 && m <= 110) }' ||
  fail "node 1's heartbeats every ${med:-?} ms, not 100 (spacings [ms]: $(tr '\n' ' ' <hb1-spacing.txt))"
[ "$hb4" -le 9 ] || fail "node 4: $hb4 heartbeats, it should have stopped at 0.8 s"
grep -q " $IF 704#05" bus.log && fail "node 4 sent a heartbeat after it should have stopped"
if [ $rc -ne 0 ]; then
  echo "--- SDO, NMT, SYNC, EMCY and PDO frames on the bus:"
  grep -E " $IF (000|080|08[1-4]|18[1-4]|58[1-4]|60[1-4])#" bus.log
fi
exit $rc
