#!/bin/sh
# io_flood.sh CANTEST: a transmit queue that cannot drain (tbf qdisc with a 16-frame limit
# and a slow rate) fills and send() returns QueueFull, counted in tx_dropped, never
# blocking. Twice: with a small socket send buffer (the socket is full first: EAGAIN) and
# with the default one (the qdisc refuses: ENOBUFS). Every accepted frame is received.
set -u
T=$1
Q=dvq$$
TC=/usr/sbin/tc
[ -x $TC ] || TC=/sbin/tc
ip link add dev $Q type vcan || { echo "FAIL: cannot create $Q"; exit 1; }
trap 'ip link del dev $Q 2>/dev/null' EXIT
ip link set $Q mtu 16
ip link set $Q up
# 16 frames (16 bytes each) of queue, drained at 20 kbit/s (about 150 frames/s).
$TC qdisc add dev $Q root tbf rate 20kbit burst 64 limit 256 || { echo "FAIL: tc qdisc add failed"; exit 1; }
$TC qdisc show dev $Q
rc=0
flood() {  # flood NAME ERRNO [flood options]
  n=$1 e=$2
  shift 2
  rm -f count.ready
  $T count --if $Q --ready count.ready --idle-ms 3000 >count-$n.out 2>&1 &
  c=$!
  i=0
  while [ ! -f count.ready ]; do sleep 0.1; i=$((i + 1)); [ $i -lt 200 ] || { echo "FAIL: receiver did not start"; exit 1; }; done
  $T flood --if $Q --count 3000 --expect-full --expect-errno $e "$@" >flood-$n.out 2>&1 || rc=1
  wait $c || rc=1
  echo "--- $n"; cat flood-$n.out count-$n.out
  ok=$(sed -n 's/^flood_ok //p' flood-$n.out)
  got=$(sed -n 's/^count \([0-9]*\)$/\1/p' count-$n.out)
  [ -n "$ok" ] && [ "$ok" -gt 0 ] || { echo "FAIL: $n: no frame was accepted"; rc=1; }
  [ "$ok" = "$got" ] || { echo "FAIL: $n: $ok frames accepted but $got received"; rc=1; }
}
flood small-sndbuf 11 --sndbuf 4096   # EAGAIN
flood qdisc-limit 105                 # ENOBUFS
$TC -s qdisc show dev $Q
exit $rc
