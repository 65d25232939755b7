#!/usr/bin/env bash
# The soak: ONE controller node running continuously for MINUTES (default 30), natively,
# in lock-step with one set of four simulated drives and one MuJoCo robot on one loopback
# bus, following a pose stream that repeats (ramp from rest at home onto the test
# trajectory, a stretch of it, a quintic back to rest at home, a dwell; again and again).
# tools/soak/soak.cpp says what a repetition is and what is checked: RSS flat within a
# bound after the warm-up, fds constant, no overrun growth, the node Running throughout,
# the first and last repetitions' tracking figures identical, bit for bit.
#
#   bash tools/soak/soak.sh [MINUTES] [--sample S] [--out DIR] [--exe PATH] [--no-plot 1]
#
# Default: builds delta-soak in $DELTA_BUILD_DIR (default build), samples every 30 s
# (every 5 s below 5 minutes), writes DIR (default $DELTA_BUILD_DIR/soak) with
# samples.tsv, reps.tsv, soak.tsv (RELIABILITY.md's row, tools/reliability.sh) and
# soak.png (RSS and fds over time; /usr/bin/python3 with Debian's matplotlib).
# Exit status: delta-soak's (0 ok, 1 a check failed, 2 set-up), or 3 if the plot failed.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
MIN=30
if [ $# -gt 0 ] && [[ $1 != --* ]]; then MIN=$1; shift; fi
BUILD=${DELTA_BUILD_DIR:-$ROOT/build}
OUT=$BUILD/soak
EXE=
SAMPLE=
PLOT=1
while [ $# -gt 0 ]; do
  case $1 in
    --sample) SAMPLE=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --exe) EXE=$2; shift 2 ;;
    --no-plot) PLOT=0; shift 2 ;;
    *) echo "usage: $0 [MINUTES] [--sample S] [--out DIR] [--exe PATH] [--no-plot 1]" >&2; exit 2 ;;
  esac
done
if [ -z "$SAMPLE" ]; then
  SAMPLE=$(awk -v m="$MIN" 'BEGIN { print (m < 5 ? 5 : 30) }')
fi
if [ -z "$EXE" ]; then
  [ -f "$BUILD/build.ninja" ] || cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build "$BUILD" --target delta-soak -j "${DELTA_JOBS:-2}" >/dev/null
  EXE=$BUILD/tools/soak/delta-soak
fi
mkdir -p "$OUT"
SECONDS_=$(awk -v m="$MIN" 'BEGIN { printf "%.0f", 60 * m }')
echo "soak: $MIN min, sample every $SAMPLE s, results in $OUT"
# Date and commit of the run, beside the figures (tools/reliability.sh reports them):
# taken at the start (others may commit while it runs).
WHEN=$(printf '%s\t%s' "$(date -u +%Y-%m-%d)" "$(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo unknown)")
rc=0
"$EXE" --seconds "$SECONDS_" --sample "$SAMPLE" --out "$OUT" | tee "$OUT/soak.log" || rc=${PIPESTATUS[0]}
printf '%s\n' "$WHEN" >"$OUT/when.tsv"
if [ "$PLOT" = 1 ] && [ -s "$OUT/samples.tsv" ]; then
  /usr/bin/python3 - "$OUT/samples.tsv" "$OUT/soak.png" <<'PY' || { echo "soak: plot failed" >&2; [ "$rc" -ne 0 ] || rc=3; }
import sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1])][1:]
t = [float(r[0]) / 60.0 for r in rows]
rss = [float(r[3]) / 1024.0 for r in rows]
fds = [int(r[4]) for r in rows]
fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
a.plot(t, rss, ".-")
a.set_ylabel("RSS [MiB]")
a.set_title("delta-soak: one node, %d repetitions" % int(rows[-1][2]))
a.grid(True)
b.plot(t, fds, ".-", color="C1")
b.set_ylabel("open fds")
b.set_xlabel("wall time [min]")
b.grid(True)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=100)
PY
  [ -s "$OUT/soak.png" ] && echo "soak: plot $OUT/soak.png"
fi
exit "$rc"
