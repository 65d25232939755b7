#!/bin/sh
# io_flood.sh CANTEST: a transmit queue that cannot drain (tbf qdisc, small limit, slow
# rate, small socket send buffer) fills: send() returns QueueFull, counted in tx_dropped,
# never blocks; every frame accepted reaches a receiver.
set -u
T=$1
Q=dvq$$
TC=/usr/sbin/tc
[ -x $TC ] || TC=/sbin/tc
ip link add dev $Q type vcan || { echo "FAIL: cannot create $Q"; exit 1; }
trap 'ip link del dev $Q 2>/dev/null' EXIT
ip link set $Q up
# 16 frames (16 bytes each) of queue, drained at 20 kbit/s (about 150 frames/s).
$TC qdisc add dev $Q root tbf rate 20kbit burst 64 limit 256 || { echo "FAIL: tc qdisc add failed"; exit 1; }
$TC qdisc show dev $Q
$T count --if $Q --ready count.ready --idle-ms 3000 >count.out 2>&1 &
c=$!
i=0
while [ ! -f count.ready ]; do sleep 0.1; i=$((i + 1)); [ $i -lt 200 ] || { echo "FAIL: receiver did not start"; exit 1; }; done
$T flood --if $Q --count 3000 --sndbuf 4096 --expect-full >flood.out 2>&1
rc=$?
cat flood.out
wait $c || rc=1
cat count.out
$TC -s qdisc show dev $Q
ok=$(sed -n 's/^flood_ok //p' flood.out)
got=$(sed -n 's/^count //p' count.out)
[ -n "$ok" ] && [ "$ok" -gt 0 ] || { echo "FAIL: no frame was accepted"; rc=1; }
[ "$ok" = "$got" ] || { echo "FAIL: $ok frames accepted but $got received"; rc=1; }
exit $rc
