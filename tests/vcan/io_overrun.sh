#!/bin/sh
# io_overrun.sh CANTEST: a receiver with a small socket buffer that does not read for a
# while loses frames in the kernel; the loss is reported (SO_RXQ_OVFL -> rx_overflow) and
# received + lost equals what was sent. The kernel reports the drop count with the next
# frame it queues, so a few frames follow once the receiver reads again.
set -u
T=$1 IF=$VCAN0 N=1000 LATE=3
$T count --if "$IF" --ready count.ready --reading count.reading --rcvbuf 2048 --sleep-ms 2000 --end 3FE \
  --expect-total $((N + LATE)) >count.out 2>&1 &
c=$!
i=0
while [ ! -f count.ready ]; do sleep 0.1; i=$((i + 1)); [ $i -lt 200 ] || { echo "FAIL: receiver did not start"; exit 1; }; done
$T flood --if "$IF" --count $N >flood.out 2>&1
rc=$?
cat flood.out
ok=$(sed -n 's/^flood_ok //p' flood.out)
[ "$ok" = $N ] || { echo "FAIL: only $ok of $N frames sent on a free bus"; rc=1; }
i=0
while [ ! -f count.reading ]; do sleep 0.1; i=$((i + 1)); [ $i -lt 300 ] || { echo "FAIL: receiver did not resume"; exit 1; }; done
sleep 0.5
cansend "$IF" 3FF#01
cansend "$IF" 3FF#02
cansend "$IF" 3FE#03
wait $c || rc=1
cat count.out
exit $rc
