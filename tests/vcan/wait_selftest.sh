#!/bin/sh
# wait_selftest.sh LIB: native check of tools/vcan/lib.sh's waits bounded in SYNC cycles
# (vcan_wait_cycles, vcan_wait_syncs) on a capture file written here, no CAN needed.
set -u
. "$1"
D=$(mktemp -d)
trap 'rm -rf "$D"' EXIT
F=$D/bus.log
fail=0
sync_line() { echo "(1.000000) vcan0 080#" >>"$F"; }
syncs() { i=0; while [ $i -lt "$1" ]; do sync_line; i=$((i + 1)); done; }

# SYNCs that come while the condition is looked at (here: right after it looked) make it
# true for the next look; they must not count against it. COND: 2 more SYNCs than at the
# start, and 2 SYNCs arrive after each look.
: >"$F"
cond() { [ "$(vcan_syncs "$F")" -ge 2 ]; _r=$?; syncs 2; return $_r; }
if vcan_wait_cycles "$F" 2 cond 5 2>"$D/err"; then :; else
  echo "FAIL: vcan_wait_cycles gave up on a condition the SYNCs during its look made true: $(cat "$D/err")"; fail=1
fi

# The same for vcan_wait_syncs, with the SYNCs arriving in a burst during the wait: it
# ends with success once N more are there, however many more came meanwhile.
: >"$F"
syncs 3
( sleep 0.3; syncs 40 ) &
if vcan_wait_syncs "$F" 10 5 2>"$D/err"; then :; else
  echo "FAIL: vcan_wait_syncs 10 failed though 40 SYNCs came: $(cat "$D/err")"; fail=1
fi
wait

# A condition that never holds ends after N cycles (the bound), not before.
: >"$F"
never() { sync_line; return 1; }
if vcan_wait_cycles "$F" 5 never 5 2>"$D/err"; then
  echo "FAIL: vcan_wait_cycles succeeded on a condition that never held"; fail=1
fi
n=$(vcan_syncs "$F")
[ "$n" -ge 5 ] || { echo "FAIL: vcan_wait_cycles gave up after $n SYNC cycles, its bound is 5"; fail=1; }
grep -q "not after 5 SYNC cycles" "$D/err" || { echo "FAIL: no bound message: $(cat "$D/err")"; fail=1; }

# A bus without SYNCs ends the wait after the stall time.
: >"$F"
if vcan_wait_syncs "$F" 1 1 2>"$D/err"; then
  echo "FAIL: vcan_wait_syncs succeeded on a bus without SYNCs"; fail=1
fi
grep -q "no SYNC for 1 s" "$D/err" || { echo "FAIL: no stall message: $(cat "$D/err")"; fail=1; }

[ $fail -eq 0 ] && echo "vcan waits: all checks passed"
exit $fail
