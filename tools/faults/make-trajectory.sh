#!/bin/sh
# make-trajectory.sh [DURATION_S] > traj.csv: the fault scenarios' trajectory
# (tests/vcan_faults/trajectory.csv): t,x,y,z,phi at 250 Hz around the home pose
# (0, 0, -0.7556) m, every coordinate a sin^2 (zero speed at both ends, peak speed about
# 0.1 m/s): gentle, so that what a scenario sees is its fault. Needs an awk with math
# functions (the guest's busybox awk has none: the file is committed).
awk -v D="${1:-1.6}" 'BEGIN {
  pi = 3.14159265358979323846; n = int(D / 0.004 + 0.5)
  print "t,x,y,z,phi"
  for (k = 0; k <= n; k++) {
    t = k * 0.004; s = sin(pi * t / D); s2 = sin(2 * pi * t / D)
    printf "%.6f,%.9f,%.9f,%.9f,%.9f\n", t, 0.04 * s * s, 0.02 * s2 * s2, -0.7556 + 0.03 * s * s, 0.5 * s * s
  }
}'
