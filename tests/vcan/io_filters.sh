#!/bin/sh
# io_filters.sh CANTEST: kernel receive filters really drop other identifiers (rx_filtered
# stays 0, the frames never reach the process), the same filters applied only in code give
# the same frames and count the refused ones, and candump shows every frame was on the bus.
set -u
T=$1 IF=$VCAN0
. "$DELTA_VCAN_TOOLS/lib.sh"
vcan_start_candump "$IF" bus.log || exit 1
F="--filter 180/780 --filter 703/7FF --filter 7FE/7FF"
EXPECT=181,1FF,703,185
$T recv --if "$IF" $F --ready kernel.ready --end 7FE --expect $EXPECT --expect-filtered 0 >kernel.out 2>&1 &
k=$!
$T recv --if "$IF" $F --no-kernel-filter --ready code.ready --end 7FE --expect $EXPECT --expect-filtered 4 >code.out 2>&1 &
c=$!
i=0
while [ ! -f kernel.ready ] || [ ! -f code.ready ]; do
  sleep 0.1; i=$((i + 1))
  [ $i -lt 200 ] || { echo "FAIL: receivers did not start"; exit 1; }
done
sleep 0.3
for f in 181#01 281#02 1FF#03 703#05 704#06 080# 00000181#07 185#08 7FE#; do cansend "$IF" "$f"; done
rc=0
wait $k || rc=1
wait $c || rc=1
vcan_stop_candump
echo "--- kernel filters"; cat kernel.out
echo "--- filters in code only"; cat code.out
echo "--- candump"; cat bus.log
for id in 181 281 1FF 703 704 080 00000181 185 7FE; do
  grep -q " $IF $id#" bus.log || { echo "FAIL: $id not in the candump log"; rc=1; }
done
exit $rc
