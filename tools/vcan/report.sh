#!/bin/sh
# report.sh OUT NAME: the CTest face of one vcan test run by run-suite.sh. Prints the
# test's log and exits with its status; a test without a result fails with the reason.
out=$1 name=$2
rc_file="$out/tests/$name.rc"
if [ ! -f "$rc_file" ]; then
  echo "vcan test '$name' has no result: the suite run did not reach it."
  [ -f "$out/summary.txt" ] && { echo "--- $out/summary.txt"; cat "$out/summary.txt"; }
  if [ -f "$out/console.log" ]; then
    grep -A6 -E "Kernel panic|Oops|BUG:" "$out/console.log" | head -n 20
    echo "--- last lines of $out/console.log"; tail -n 15 "$out/console.log"
  fi
  exit 1
fi
read -r rc secs <"$rc_file"
cat "$out/tests/$name.log"
echo "--- vcan test '$name': exit status $rc after ${secs} s ($(grep '^mode' "$out/summary.txt" 2>/dev/null | head -n1))"
exit "$rc"
