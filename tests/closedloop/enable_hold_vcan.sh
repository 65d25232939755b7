#!/bin/sh
# enable_hold_vcan.sh: drives that enable at their own pace, on a kernel CAN bus. The node
# (deltactd, csp_torque) against delta-simdrive --plant delta (the rigid MuJoCo robot under
# gravity, 0.5 kg payload) with a holding brake on each axis, released at its own drive's
# enable (--axis-brakes), in lock-step (tools/closedloop/vcan-run.sh, 0.4 s of the ramped
# test trajectory from rest):
#   normal   every drive enables at once
#   slow     drive 3 takes 200 ms (50 cycles) from the enable command to operation enabled,
#            and brake 1 releases 40 ms after its drive's enable
# In both the robot must start and run the trajectory (the state sequence to stopped, no
# "start rejected"), and the cranks must not drift while enabling nor step onto the first
# pose: from the node's telemetry (the drives' position feedback), the largest
# |q - q(first enabling row)| of a crank up to the first cycle of the trajectory and the largest
# |q_d - q| there [mrad], each within 0.05 mrad (the drives hold the positions latched at
# their enable with the gravity torque offset; without, the cycle after each enable sags).
set -u
S=$DELTA_SOURCE_DIR B=$DELTA_BUILD_DIR
OUT=$PWD/runs
mkdir -p "$OUT"
. "$DELTA_VCAN_TOOLS/lib.sh"
rc=0
fail() { echo "FAIL: $*"; rc=1; }
# 10 encoder counts (4.8 urad each at the crank); the drifts this fixes were 0.3-0.8 mrad and
# more, a crank sagging while another enabled 5 mrad.
BOUND=0.05

# drift TELEMETRY: "DRIFT STEP ENABLING_ROWS" [mrad, mrad, rows]: over the rows from the
# first in Enabling (state 2) with the drives' feedback (before it the node's q are 0; the
# brakes hold the robot where it rests) to the first in
# Running (state 3) the largest |q_i - q_i(first enabling row)| of the cranks;
# at the row after it (its target is the trajectory's first pose) the largest |q_d_i - q_i|.
drift() {
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
    function a(x) { return x < 0 ? -x : x }
    !st0 && $c["state"] == 2 && $c["q1"] != 0 && $c["q2"] != 0 && $c["q3"] != 0 { st0 = 1; for (j = 1; j <= 3; j++) q0[j] = $c["q" j] }
    st0 && !done { for (j = 1; j <= 3; j++) { d = a($c["q" j] - q0[j]); if (d > dr) dr = d }
            if ($c["state"] == 2) en++
            if ($c["state"] == 3) { if (seen) { for (j = 1; j <= 3; j++) { s = a($c["q_d" j] - $c["q" j]); if (s > st) st = s }; done = 1 } seen = 1 } }
    END { printf "%.4f %.4f %d", 1e3 * dr, 1e3 * st, en }' "$1"
}

run() {
  name=$1
  shift
  vcan_progress "enable hold: $name ($*)"
  CLOSEDLOOP_SIMDRIVE_ARGS="$*" sh "$S/tools/closedloop/vcan-run.sh" "$VCAN0" "$name" csp_torque 0 0.5 "$OUT" 0.4 2000 0.2 ||
    fail "$name: the run failed (vcan-run.sh)"
  grep -q "start rejected" "$OUT/$name-deltactd.log" && fail "$name: start rejected: $(grep -m1 "start rejected" "$OUT/$name-deltactd.log")"
  set -- $(drift "$OUT/$name-telemetry.csv")
  echo "ENABLE-HOLD $name drift_mrad=$1 step_mrad=$2 enabling_cycles=$3"
  awk -v d="$1" -v s="$2" -v b="$BOUND" 'BEGIN { exit !(d != "" && d < b && s < b) }' ||
    fail "$name: drift $1 mrad or step $2 mrad while enabling (bound $BOUND)"
  ENABLING=$3
}

run normal --axis-brakes
[ "$ENABLING" -lt 50 ] || fail "normal: $ENABLING cycles enabling"
run slow --axis-brakes --enable-delay 3:200 --brake-release 1:40
[ "$ENABLING" -ge 50 ] || fail "slow: only $ENABLING cycles enabling (drive 3: 200 ms = 50 cycles)"
grep -q "node 3: operation enabled 200 ms after the enable command" "$OUT/slow-simdrive.log" || fail "slow: drive 3 was not set up to enable slowly"
exit $rc
