#!/bin/sh
# harness_selftest.sh RUN_ONE: native check of tools/vcan/run-one.sh: exit status and
# output recorded, a test's time-out kills it and what it started, leftovers are killed.
set -u
R=$1
D=$(mktemp -d)
trap 'rm -rf "$D"' EXIT
fail=0
# Alive = exists and is not a zombie (an orphan's reaper may be slow to collect it).
alive() { st=$(awk '{print $3}' "/proc/$1/stat" 2>/dev/null); [ -n "$st" ] && [ "$st" != Z ]; }
check() { if [ "$1" != "$2" ]; then echo "FAIL: $3: got '$1', expected '$2'"; fail=1; fi; }

sh "$R" "$D" ok 10 sh -c 'echo hello; pwd'
check "$(cut -d' ' -f1 "$D/ok.rc")" 0 "status of a passing test"
check "$(head -n1 "$D/ok.log")" hello "log of a passing test"
check "$(sed -n 2p "$D/ok.log")" "$D/ok.work" "working directory"

sh "$R" "$D" bad 10 sh -c 'echo oops >&2; exit 3'
check "$(cut -d' ' -f1 "$D/bad.rc")" 3 "status of a failing test"
check "$(cat "$D/bad.log")" oops "stderr captured"

# Hangs, with a child in the background: both must be gone after the 1 s time-out.
sh "$R" "$D" hang 1 sh -c 'sleep 300 & echo $! >child.pid; sleep 300'
check "$(cut -d' ' -f1 "$D/hang.rc")" 124 "status of a timed-out test"
grep -q "TIMED OUT after 1 s" "$D/hang.log" || { echo "FAIL: no time-out message"; fail=1; }
child=$(cat "$D/hang.work/child.pid")
sleep 0.2
if alive "$child"; then echo "FAIL: child $child of the timed-out test survived"; kill "$child"; fail=1; fi

# A passing test that leaves a background process: it is killed afterwards.
sh "$R" "$D" leak 10 sh -c 'sleep 300 & echo $! >child.pid; exit 0'
check "$(cut -d' ' -f1 "$D/leak.rc")" 0 "status of a leaking test"
child=$(cat "$D/leak.work/child.pid")
sleep 0.2
if alive "$child"; then echo "FAIL: leftover $child survived"; kill "$child"; fail=1; fi
[ $fail -eq 0 ] && echo "run-one.sh: all checks passed"
exit $fail
