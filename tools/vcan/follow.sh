# follow.sh: sourced by run-suite.sh (bash). The suite's progress, printed as it comes.
#
# follow FILE &  prints the progress lines of FILE as it grows (the guest's result port, or
#                the native run's progress file) on stderr: the test under way, its progress
#                lines, each result.
# stop_follow PID  ends a follower started with `follow FILE &` (PID = $!) and all of its
#                pipeline, and waits for it.
#
# The follower is a pipeline, `tail -F FILE | while read`, in a subshell. Its tail never
# ends by itself and holds the caller's stderr open: left running, it keeps whoever reads
# that stream (CTest, a pipe to tee) waiting for an end that never comes. So the pipeline
# is killed children first (a parent killed first leaves them to init, out of reach of
# pkill -P), and tail also watches this shell (--pid): it ends within a second of the shell
# whatever happens to the stop.

follow() {
  local cur='' t0 line
  t0=$(date +%s)
  tail --pid=$$ -n +1 -F "$1" 2>/dev/null | while IFS= read -r line; do
    line=${line%$'\r'}
    case "$line" in
      "@@DELTA-START "*) cur=${line#@@DELTA-START }; t0=$(date +%s); echo "vcan: $cur: running" >&2 ;;
      "@@DELTA-PROGRESS "*) echo "vcan: $cur [$(( $(date +%s) - t0 )) s]: ${line#@@DELTA-PROGRESS }" >&2 ;;
      "@@DELTA-END "*)
        set -- ${line#@@DELTA-END }
        if [ "${2:-}" = 0 ]; then echo "vcan: $1: passed after ${3:-?} s" >&2
        else echo "vcan: $1: FAILED (status ${2:-?}) after ${3:-?} s" >&2; fi
        cur= ;;
    esac
  done
}

stop_follow() {
  local pid=$1 k
  # the pipeline's processes first, then the subshell; again until none is left
  for k in 1 2 3 4 5; do
    pkill -P "$pid" 2>/dev/null || break
    sleep 0.1
  done
  kill "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  return 0
}
