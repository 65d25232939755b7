#!/bin/sh
# vcan_simdrive_delta.sh SIMDRIVE NODE_YAML: delta-simdrive with the coupled delta plant
# in lock-step, its drives taken from the daemon's configuration (--node-config), on a
# kernel bus driven with cansend: TPDO1 mapped to the position actual by SDO, NMT start,
# 12 SYNCs (internal rate 2 kHz: 8 substeps per cycle, for the emulated guest). Two runs
# give the same TPDOs byte for byte (lock-step determinism across processes); a
# different true payload gives different ones (the plant is really behind them); the
# exit summary shows 12 cycles of the file's 4 ms period simulated.
set -u
SD=$1
YAML=$2
IF=$VCAN0
. "$DELTA_VCAN_TOOLS/lib.sh"
rc=0
fail() { echo "FAIL: $*"; rc=1; }

run() {
  tag=$1
  shift
  vcan_start_candump "$IF" "$tag.log"
  before=$(vcan_receivers "$IF")
  "$SD" --iface "$IF" --plant delta --lockstep --node-config "$YAML" --initial-pose 0.05,0,-0.8 --rate 2000 \
    "$@" 2>"$tag.err" &
  pid=$!
  vcan_wait_receivers "$IF" $((before + 1)) || fail "$tag: delta-simdrive does not listen"
  # the four boot-ups (MuJoCo's start-up in an emulated guest takes seconds: at most 60)
  i=0
  while [ "$(grep -c " $IF 70[1-4]#00" "$tag.log")" -lt 4 ] && [ $i -lt 600 ]; do sleep 0.1; i=$((i + 1)); done
  for n in 1 2 3 4; do
    cansend "$IF" 60$n#230018018${n}010080   # 0x1800:1 TPDO1 invalid
    sleep 0.02
    cansend "$IF" 60$n#2F001A0000000000      # 0x1A00:0 = 0
    sleep 0.02
    cansend "$IF" 60$n#23001A0120006460      # 0x1A00:1 = 0x6064 position actual, 32 bit
    sleep 0.02
    cansend "$IF" 60$n#2F001A0001000000      # 0x1A00:0 = 1
    sleep 0.02
    cansend "$IF" 60$n#230018018${n}010000   # 0x1800:1 TPDO1 valid
    sleep 0.02
  done
  cansend "$IF" 000#0100
  sleep 0.2
  i=0
  while [ $i -lt 12 ]; do
    cansend "$IF" 080#
    sleep 0.05
    i=$((i + 1))
  done
  # an emulated guest runs MuJoCo slowly: wait until every SYNC has been answered
  i=0
  while [ "$(grep -c " $IF 18[1-4]#" "$tag.log")" -lt 48 ] && [ $i -lt 600 ]; do sleep 0.1; i=$((i + 1)); done
  kill -TERM $pid
  wait $pid
  r=$?
  vcan_stop_candump
  cat "$tag.err"
  [ $r -eq 0 ] || fail "$tag: delta-simdrive exited with $r"
  grep " $IF 18[1-4]#" "$tag.log" | awk '{ print $3 }' >"$tag.tpdo"
}

run a --payload 0.5
run b --payload 0.5
run c --payload 0.0
n=$(wc -l <a.tpdo)
echo "TPDO1 frames per run: $n"
[ "$n" -eq 48 ] || fail "expected 48 TPDO1 frames (4 drives x 12 SYNCs), got $n"
grep -q "12 lock-step cycles" a.err || fail "no 12 lock-step cycles in the summary"
grep -q "delta plant: 0.048000 s simulated" a.err || fail "12 SYNCs of the file's 4 ms period are not 0.048 s"
grep -q "true payload 0.5 kg" a.err || fail "payload not taken"
cmp -s a.tpdo b.tpdo || fail "two lock-step runs differ"
cmp -s a.tpdo c.tpdo && fail "the payload does not change the TPDOs"
# the cranks move between the first and the last SYNC (the robot, unpowered, falls)
first=$(grep "^181#" a.tpdo | head -1)
last=$(grep "^181#" a.tpdo | tail -1)
[ "$first" != "$last" ] || fail "crank 1 did not move ($first)"
echo "crank 1 TPDO1: first $first, last $last"
exit $rc
