#!/bin/sh
# io_exchange.sh CANTEST classic|fd: two processes exchange frames over the transport
# (ping checks every echo, its payload, flags and kernel timestamp; prints round trips);
# candump's log must show every frame of both directions on the bus.
set -u
T=$1 kind=$2 N=400
if [ "$kind" = fd ]; then IF=$VCAN1 FD=--fd; else IF=$VCAN0 FD=; fi
. "$DELTA_VCAN_TOOLS/lib.sh"
vcan_start_candump "$IF" bus.log || exit 1
$T echo --if "$IF" $FD --count $N &
echo_pid=$!
$T ping --if "$IF" $FD --count $N
rc=$?
wait $echo_pid || rc=1
vcan_stop_candump
# Frames of the sequence: ids 0x100 + 2k (ping) and +1 (echo); start-up probes 0x010/0x011.
sent=$(grep -c " $IF 1[0-7][02468ACE]#" bus.log)
echoed=$(grep -c " $IF 1[0-7][13579BDF]#" bus.log)
echo "candump: $sent ping frames, $echoed echo frames on $IF"
[ "$sent" -eq $N ] || { echo "FAIL: candump saw $sent ping frames, expected $N"; rc=1; }
[ "$echoed" -eq $N ] || { echo "FAIL: candump saw $echoed echo frames, expected $N"; rc=1; }
if [ "$kind" = fd ]; then
  # candump writes FD frames as ID##<flags nibble><data>, BRS = bit 0 of the nibble
  # (CANFD_FDF, 4, may be set too); ping sends BRS on odd frames.
  fdn=$(grep -c " $IF 1[0-7][02468ACE]##" bus.log)
  brs=$(grep -c " $IF 1[0-7][02468ACE]##[13579BDF]" bus.log)
  echo "candump: $fdn FD ping frames, $brs with bit-rate switch"
  [ "$fdn" -eq $N ] || { echo "FAIL: $fdn of $N ping frames were FD on the bus"; rc=1; }
  [ "$brs" -eq $((N / 2)) ] || { echo "FAIL: $brs BRS frames, expected $((N / 2))"; rc=1; }
fi
exit $rc
