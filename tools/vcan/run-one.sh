#!/bin/sh
# run-one.sh RESULTS_DIR NAME TIMEOUT_S COMMAND [ARGS...]
# Runs one vcan test in its own session and working directory (RESULTS_DIR/NAME.work),
# output to RESULTS_DIR/NAME.log, exit status to RESULTS_DIR/NAME.rc. A test running
# longer than TIMEOUT_S seconds is killed with everything it started (status 124).
# Every process left behind by the test is killed afterwards. POSIX sh: runs under the
# host's /bin/sh and busybox ash in the guest. COMMAND ending in .sh runs with sh.
# DELTA_VCAN_TIMEOUT_SCALE (a whole number, default 1) multiplies TIMEOUT_S.
res=$1 name=$2 to=$(($3 * ${DELTA_VCAN_TIMEOUT_SCALE:-1}))
shift 3
work="$res/$name.work"
log="$res/$name.log"
rm -rf "$work" "$res/$name.rc" "$res/$name.timedout"
mkdir -p "$work"
case "$1" in
  *.sh) set -- sh "$@" ;;
esac
t0=$(cut -d' ' -f1 /proc/uptime)
# The test runs as the leader of a new session; it writes its pid (= its process group id)
# first, since shells may put a wrapper process between $! and the test.
pgfile="$res/$name.pgid"
rm -f "$pgfile"
(cd "$work" && exec setsid sh -c 'echo $$ >"$0"; exec "$@"' "$pgfile" "$@") >"$log" 2>&1 </dev/null &
pid=$!
(
  # Killed when the test ends first: take the sleep along, leave nothing behind.
  trap 'kill "$s" 2>/dev/null; exit 0' TERM
  sleep "$to" &
  s=$!
  wait "$s"
  if kill -0 "$pid" 2>/dev/null; then
    : >"$res/$name.timedout"
    [ -s "$pgfile" ] && kill -KILL -"$(cat "$pgfile")" 2>/dev/null
    kill -KILL "$pid" 2>/dev/null
  fi
) >/dev/null 2>&1 </dev/null &
dog=$!
wait "$pid"
rc=$?
kill "$dog" 2>/dev/null
wait "$dog" 2>/dev/null
# Leftovers of the test (background candump, receivers...) share its process group.
[ -s "$pgfile" ] && kill -KILL -"$(cat "$pgfile")" 2>/dev/null
rm -f "$pgfile"
t1=$(cut -d' ' -f1 /proc/uptime)
if [ -f "$res/$name.timedout" ]; then
  rc=124
  echo "vcan test '$name' TIMED OUT after ${to} s and was killed" >>"$log"
fi
secs=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }')
echo "$rc $secs" >"$res/$name.rc"
