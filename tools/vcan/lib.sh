# Helpers for vcan test scripts (POSIX sh): . "$DELTA_VCAN_TOOLS/lib.sh"
#
# vcan_receivers IF         number of CAN receivers (sockets' filters) registered on IF,
#                           from /proc/net/can/rcvlist_*
# vcan_wait_receivers IF N [TIMEOUT_S]
#                           wait until at least N receivers are registered on IF (e.g.
#                           until a candump started in the background really listens);
#                           returns 1 after TIMEOUT_S (default 20) seconds
# vcan_start_candump IF FILE
#                           start `candump -L IF >FILE` in the background, wait until it
#                           listens; its pid is in $VCAN_CANDUMP_PID
# vcan_stop_candump         stop it (after a moment for the last frames) and put FILE in
#                           the order of the frames' kernel time stamps (vcan_sort_capture)
# vcan_sort_capture FILE    sorts a candump -L capture by its time stamps, stably: candump
#                           writes frames in the order its socket received them, and on a
#                           machine with two CPUs two frames sent at nearly the same time
#                           from different CPUs can come swapped
# vcan_syncs FILE           SYNC frames (0x080) in the candump -L capture FILE so far
# vcan_wait_cycles FILE N COND [STALL_S]
#                           wait until the shell command COND succeeds (checked every
#                           0.2 s); returns 1 once N more SYNCs than at the call are in
#                           the capture FILE (a bound in bus cycles: the same on a fast and
#                           on a slow machine) or when no SYNC came for STALL_S seconds
#                           (default 60: the bus stopped)
# vcan_wait_syncs FILE N [STALL_S]
#                           wait until N more SYNCs are in the capture FILE; returns 1 only
#                           when no SYNC came for STALL_S seconds (default 60)
# vcan_progress TEXT        a progress line: into the test's log, and to whoever runs the
#                           suite (tools/vcan/run-suite.sh prints it as it comes, from the
#                           guest too: DELTA_VCAN_PROGRESS names where it goes)

vcan_receivers() {
  cat /proc/net/can/rcvlist_* 2>/dev/null | awk -v d="$1" '$1 == d { n++ } END { print n + 0 }'
}

vcan_wait_receivers() {
  _w_if=$1 _w_n=$2 _w_to=${3:-20} _w_i=0
  while [ "$(vcan_receivers "$_w_if")" -lt "$_w_n" ]; do
    sleep 0.05
    _w_i=$((_w_i + 1))
    if [ $_w_i -ge $((_w_to * 20)) ]; then
      echo "vcan_wait_receivers: fewer than $_w_n receivers on $_w_if after ${_w_to} s" >&2
      return 1
    fi
  done
}

vcan_start_candump() {
  _c_before=$(vcan_receivers "$1")
  candump -L "$1" >"$2" 2>"$2.err" &
  VCAN_CANDUMP_PID=$!
  VCAN_CANDUMP_FILE=$2
  vcan_wait_receivers "$1" $((_c_before + 1))
}

vcan_stop_candump() {
  sleep 0.3
  kill "$VCAN_CANDUMP_PID" 2>/dev/null
  wait "$VCAN_CANDUMP_PID" 2>/dev/null
  vcan_sort_capture "$VCAN_CANDUMP_FILE"
}

vcan_sort_capture() {
  [ -f "$1" ] || return 0
  sort -s -k1,1 "$1" -o "$1.sorted" && mv "$1.sorted" "$1"
}

vcan_syncs() {
  cat "$1" 2>/dev/null | awk '/ 080#/ { n++ } END { print n + 0 }'
}

vcan_wait_cycles() {
  _wc_f=$1 _wc_n=$2 _wc_c=$3 _wc_stall=${4:-60}
  _wc_start=$(vcan_syncs "$_wc_f")
  _wc_last=$_wc_start
  _wc_t=$(cut -d. -f1 /proc/uptime)
  while :; do
    # The SYNCs counted before COND is checked: a bound reached means COND was still false
    # after N cycles (SYNCs that come while COND runs count for the next round, never
    # against a COND that they made true).
    _wc_now=$(vcan_syncs "$_wc_f")
    eval "$_wc_c" && return 0
    if [ "$_wc_now" -ne "$_wc_last" ]; then
      _wc_last=$_wc_now
      _wc_t=$(cut -d. -f1 /proc/uptime)
    fi
    if [ $((_wc_now - _wc_start)) -ge "$_wc_n" ]; then
      echo "vcan_wait_cycles: not after $_wc_n SYNC cycles: $_wc_c" >&2
      return 1
    fi
    if [ $(($(cut -d. -f1 /proc/uptime) - _wc_t)) -ge "$_wc_stall" ]; then
      echo "vcan_wait_cycles: no SYNC for $_wc_stall s on the bus ($_wc_now in $_wc_f), waiting for: $_wc_c" >&2
      return 1
    fi
    sleep 0.2
  done
  return 0
}

vcan_wait_syncs() {
  _ws_want=$(($(vcan_syncs "$1") + $2))
  vcan_wait_cycles "$1" $(($2 + 1)) "[ \$(vcan_syncs '$1') -ge $_ws_want ]" "${3:-60}"
}

vcan_progress() {
  echo "$*"
  if [ -n "${DELTA_VCAN_PROGRESS:-}" ]; then
    echo "@@DELTA-PROGRESS $*" >>"$DELTA_VCAN_PROGRESS" 2>/dev/null
  fi
  return 0
}
