#!/bin/busybox sh
# /init of the vcan test guest (busybox initramfs). Loads the CAN modules, brings up
# vcan0 (classic) and vcan1 (CAN FD, MTU 72), runs every test of /delta/manifest.sh
# with run-one.sh, and writes each result to the second serial port (ttyS1):
#   @@DELTA-BOOTED <uptime s>
#   @@DELTA-START <name>      before the test runs
#   @@DELTA-BEGIN <name>      then the test log, base64
#   @@DELTA-END <name> <rc> <seconds>
#   @@DELTA-DONE <uptime s>
# then powers off. Anything going wrong ends the guest (the host sees missing results).
/bin/busybox mkdir -p /proc /sys /dev /tmp /bin /sbin /usr/bin /usr/sbin
/bin/busybox mount -t proc proc /proc
/bin/busybox mount -t sysfs sys /sys
/bin/busybox mount -t devtmpfs dev /dev
/bin/busybox --install -s
export PATH=/usr/local/bin:/usr/bin:/usr/sbin:/bin:/sbin
export HOME=/tmp TMPDIR=/tmp
# The initramfs root is already writable RAM. Do not mount over /tmp: the source and
# build trees are packed at their host paths, which may lie under /tmp.
OUT=/dev/ttyS1
stty -F $OUT raw -echo 115200 2>/dev/null
say() { echo "$*" >$OUT; }

for m in $(cat /delta/modules/modules.list); do
  insmod /delta/modules/$m || say "@@DELTA-ERROR insmod $m failed"
done
ip link set lo up
# vcan defaults to the CAN FD MTU: make vcan0 a classic bus explicitly.
ip link add dev vcan0 type vcan && ip link set vcan0 mtu 16 && ip link set vcan0 up ||
  say "@@DELTA-ERROR vcan0 setup failed"
ip link add dev vcan1 type vcan && ip link set vcan1 mtu 72 && ip link set vcan1 up ||
  say "@@DELTA-ERROR vcan1 setup failed"
export VCAN0=vcan0 VCAN1=vcan1 DELTA_VCAN_MODE=guest
. /delta/env.sh
# The tests' progress lines (vcan_progress) go to the result port as they come.
export DELTA_VCAN_PROGRESS=$OUT
# DELTA_VCAN_HOG: busy loops competing with the tests for the guest's CPUs (a slow guest).
i=0
while [ "$i" -lt "${DELTA_VCAN_HOG:-0}" ]; do
  (while :; do :; done) &
  i=$((i + 1))
done
say "@@DELTA-BOOTED $(cut -d' ' -f1 /proc/uptime)"

RES=/tmp/vcan-results
mkdir -p $RES
vcan_test() {
  n=$1
  say "@@DELTA-START $n"
  /delta/run-one.sh $RES "$@"
  say "@@DELTA-BEGIN $n"
  base64 <$RES/$n.log >$OUT
  say "@@DELTA-END $n $(cat $RES/$n.rc)"
}
. /delta/manifest.sh
say "@@DELTA-DONE $(cut -d' ' -f1 /proc/uptime)"
sync
poweroff -f
