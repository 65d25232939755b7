#!/bin/sh
# vcan_replay.sh REPLAY CHECKER DBC: delta-replay as its own process on a kernel bus,
# SYNCs from can-utils' cansend (and from its own SYNC source), checked from a candump -L
# capture decoded with the DBC layout (replay_check_capture): one pose set per SYNC,
# counters +1, values = the test trajectory at (k + lead) / rate to one LSB. Classic
# frames with derivatives, CAN FD with a lead of 2, the tool as SYNC producer, clean exit
# at the end of the stream and on SIGTERM.
set -u
RP=$1
CHECK=$2
DBC=$3
. "$DELTA_VCAN_TOOLS/lib.sh"
rc=0
fail() { echo "FAIL: $*"; rc=1; }

# case TAG IF SYNCS RATE LEAD T0 -- replay options
case_cansend() {
  tag=$1 ifc=$2 n=$3 rate=$4 lead=$5 t0=$6
  shift 6
  vcan_start_candump "$ifc" "$tag.log"
  before=$(vcan_receivers "$ifc")
  "$RP" --iface "$ifc" --rate "$rate" --lead "$lead" --t0 "$t0" "$@" 2>"$tag.err" &
  pid=$!
  vcan_wait_receivers "$ifc" $((before + 1)) || fail "$tag: delta-replay does not listen"
  i=0
  while [ $i -lt "$n" ]; do
    cansend "$ifc" 080#
    sleep 0.05
    i=$((i + 1))
  done
  wait $pid
  r=$?
  vcan_stop_candump
  cat "$tag.err"
  [ $r -eq 0 ] || fail "$tag: delta-replay exited with $r"
  grep -q "end of stream" "$tag.err" || fail "$tag: no end-of-stream summary"
  "$CHECK" "$tag.log" "$DBC" "$rate" "$lead" "$t0" "$n" || fail "$tag: capture check"
}

# 0.3 s at 100 Hz, lead 1: sets for 0.01 .. 0.30 s, 30 SYNCs
case_cansend classic "$VCAN0" 30 100 1 0 --test-trajectory --duration 0.3 --with-derivatives
# the checker is not blind: the same capture read with the wrong lead or rate fails
"$CHECK" classic.log "$DBC" 100 2 0 30 >/dev/null && fail "checker accepts a capture with the wrong lead"
"$CHECK" classic.log "$DBC" 101 1 0 30 >/dev/null && fail "checker accepts a capture with the wrong rate"
# CAN FD, lead 2, from t0 = 2.5 s: 0.5 s at 50 Hz -> 25 - 2 + 1 = 24 sets
case_cansend fd "$VCAN1" 24 50 2 2.5 --test-trajectory --duration 0.5 --with-derivatives --fd

# Its own SYNC source: 0.4 s at 50 Hz, positions only.
vcan_start_candump "$VCAN0" produce.log
"$RP" --iface "$VCAN0" --test-trajectory --duration 0.4 --rate 50 --t0 1 --produce-sync 2>produce.err
r=$?
vcan_stop_candump
cat produce.err
[ $r -eq 0 ] || fail "produce-sync: exit $r"
"$CHECK" produce.log "$DBC" 50 1 1 20 || fail "produce-sync: capture check"

# SIGTERM before the end: exit 0 with a summary. The signal once the answer to the one
# SYNC is on the bus (a slow machine answers late, not never: at most 60 s).
vcan_start_candump "$VCAN0" term.log
before=$(vcan_receivers "$VCAN0")
"$RP" --iface "$VCAN0" --test-trajectory --rate 100 2>term.err &
pid=$!
vcan_wait_receivers "$VCAN0" $((before + 1)) || fail "term: delta-replay does not listen"
cansend "$VCAN0" 080#
_e=$(($(cut -d. -f1 /proc/uptime) + 60))
until grep -q " 1F3#" term.log || [ "$(cut -d. -f1 /proc/uptime)" -ge $_e ]; do sleep 0.1; done
grep -q " 1F3#" term.log || fail "term: no pose set answering the SYNC within 60 s"
kill -TERM $pid
wait $pid
r=$?
cat term.err
vcan_stop_candump
[ $r -eq 0 ] || fail "SIGTERM: exit $r"
grep -q "stopped: 1 SYNCs, 1 pose sets" term.err || fail "SIGTERM: summary missing or wrong"
exit $rc
