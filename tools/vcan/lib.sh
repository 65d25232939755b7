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
# vcan_stop_candump         stop it (after a moment for the last frames)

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
  vcan_wait_receivers "$1" $((_c_before + 1))
}

vcan_stop_candump() {
  sleep 0.3
  kill "$VCAN_CANDUMP_PID" 2>/dev/null
  wait "$VCAN_CANDUMP_PID" 2>/dev/null
}
