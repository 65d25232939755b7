#!/usr/bin/python3
"""Least-squares fit of the crank tracking error of a closed-loop run against the desired
crank speed and acceleration: e = q_d[n] - q[n + lag] ~ c_v qd_d + c_a qdd_d + c_0
(qdd_d by central differences of qd_d). A timing offset shows as c_v [s], a setpoint
interpolation or loop lag proportional to acceleration as c_a [s^2].

    /usr/bin/python3 tools/closedloop/fit_error.py TELEMETRY.csv [--lag 2] [--period 0.004]
"""
import argparse

import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("telemetry")
ap.add_argument("--lag", type=int, default=2)
ap.add_argument("--period", type=float, default=0.004)
a = ap.parse_args()
d = np.genfromtxt(a.telemetry, delimiter=",", names=True)
r = d[d["state"] == 3]
n = len(r) - a.lag
for i in "123":
    e = r["q_d" + i][:n] - r["q" + i][a.lag : n + a.lag]
    v = r["qd_d" + i][:n]
    acc = np.gradient(v, a.period)
    A = np.vstack([v, acc, np.ones(n)]).T
    c, *_ = np.linalg.lstsq(A, e, rcond=None)
    res = e - A @ c
    ff, tau = r["tau_ff" + i][:n], r["tau" + i][a.lag : n + a.lag]
    print(f"crank {i}: RMS error {np.sqrt(np.mean(e**2)):.3e} rad, c_v {c[0]:.3e} s, c_a {c[1]:.3e} s^2, "
          f"c_0 {c[2]:.2e} rad, residual {np.sqrt(np.mean(res**2)):.3e} rad; "
          f"correlation feedforward / measured torque {np.corrcoef(ff, tau)[0, 1]:.2f}")
