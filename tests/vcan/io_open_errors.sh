#!/bin/sh
# io_open_errors.sh CANTEST: open() refusals name the interface and the cause (missing,
# not CAN, no FD MTU, down); a classic socket refuses FD frames.
set -u
T=$1
D=dvd$$
ip link add dev $D type vcan || { echo "FAIL: cannot create $D"; exit 1; }
trap 'ip link del dev $D 2>/dev/null' EXIT
$T errors --if "$VCAN0" --fd-if "$VCAN1" --down-if $D
