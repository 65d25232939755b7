#!/usr/bin/env bash
# follow_selftest.sh FOLLOW_SH: the suite's progress follower (tools/vcan/follow.sh) prints
# what the guest reports and leaves nothing running once stopped, nor once its shell is gone:
# a tail left behind holds CTest's output pipe, and CTest then waits for it until the suite's
# time-out.
set -u
FOLLOW=$1
dir=$(mktemp -d)
trap 'pkill -f "$dir/" 2>/dev/null; rm -rf "$dir"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
left() { pgrep -f -- "-F $1\$" >/dev/null; }  # a tail still following file $1

# 1. stopped by stop_follow, 25 times: the lines come out, nothing is left running
for i in $(seq 1 25); do
  f=$dir/serial-$i.txt
  : >"$f"
  bash -c '. "$1"; follow "$2" & p=$!
    printf "@@DELTA-START t%s\r\n@@DELTA-PROGRESS half way\n@@DELTA-END t%s 0 1.5\n" "$3" "$3" >>"$2"
    sleep 0.3
    stop_follow "$p"
    # the follower is gone when stop_follow returns
    if pgrep -f -- "-F $2\$" >/dev/null; then echo LEFT; fi' _ "$FOLLOW" "$f" "$i" >"$dir/out-$i" 2>&1
  grep -q "^vcan: t$i: running$" "$dir/out-$i" || fail "run $i: no 'running' line: $(cat "$dir/out-$i")"
  grep -q "^vcan: t$i \[[0-9]* s\]: half way$" "$dir/out-$i" || fail "run $i: no progress line"
  grep -q "^vcan: t$i: passed after 1.5 s$" "$dir/out-$i" || fail "run $i: no result line"
  grep -q LEFT "$dir/out-$i" && fail "run $i: the follower's tail still runs after stop_follow"
  sleep 0.1
  left "$f" && fail "run $i: a tail still follows the file after its shell ended"
done

# 2. never stopped (its shell killed): tail ends by itself within a few seconds
f=$dir/orphan.txt
: >"$f"
{ bash -c '. "$1"; follow "$2" & sleep 0.3; kill -9 $$' _ "$FOLLOW" "$f" >/dev/null 2>&1; } 2>/dev/null
left "$f" || fail "the orphan test did not start a follower"
for _ in $(seq 1 50); do left "$f" || break; sleep 0.1; done
left "$f" && fail "a follower whose shell was killed still runs after 5 s"

[ $fails -eq 0 ] && echo "follow: 25 stops and an orphan, nothing left running"
exit $((fails > 0))
