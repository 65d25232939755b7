#!/bin/sh
# bench-config.sh HZ [--classic] [--pdo PRESET] [--base FILE] > closedloop-HZ.yaml
# The closed-loop bench configuration (config/closedloop/closedloop.yaml, or FILE) at a
# SYNC rate of HZ: period_us = 1e6 / HZ and a bus it fits on.
#   250 Hz and below, or --classic: the file's classic 1 Mbit/s bus
#   above 250 Hz:     CAN FD with an 8 Mbit/s data phase and a bus-load ceiling of 0.9 (at
#                     1 kHz four CSP drives with offsets load it to about 80 %)
#   --pdo PRESET:     every drive's PDO layout (drives[].pdo, e.g. csp_torque8), else the
#                     file's (the default layout)
# Everything else, the drive gains and their interpolation in particular, is the file's.
set -eu
rate=$1
shift
base=$(dirname "$0")/../../config/closedloop/closedloop.yaml classic=0 pdo=
while [ $# -gt 0 ]; do
  case "$1" in
    --classic) classic=1; shift ;;
    --pdo) pdo=$2; shift 2 ;;
    --base) base=$2; shift 2 ;;
    *) echo "bench-config.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
period=$(awk -v r="$rate" 'BEGIN { p = 1e6 / r; if (p != int(p)) exit 1; printf "%d", p }') ||
  { echo "bench-config.sh: 1e6 / $rate is not a whole number of microseconds" >&2; exit 2; }
fd=
# period_us and fd replaced; data_bitrate and bus_load_ceiling added after fd
[ "$rate" -le 250 ] || [ "$classic" = 1 ] || fd='s|^  fd: .*|  fd: true\n  data_bitrate: 8000000\n  bus_load_ceiling: 0.9|'
preset=
[ -z "$pdo" ] || preset="s|^\(  - {name: [a-z0-9]*, node_id: [0-9]*,\)|\1 pdo: $pdo,|"
sed -e "s|^  period_us: .*|  period_us: $period|" ${fd:+-e "$fd"} ${preset:+-e "$preset"} "$base"
