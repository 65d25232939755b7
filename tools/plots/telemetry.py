#!/usr/bin/python3
"""Plots of the node's per-cycle telemetry (node/telemetry.hpp columns), one set per run.

    /usr/bin/python3 tools/plots/telemetry.py --out out/ [--lag 2] [--ramp 1] [--period 0.004] NAME=TELEMETRY.csv ...

For each run NAME it writes (PNG):
    NAME-path.png     the platform path in 3D, desired against measured (FK of the cranks)
    NAME-error.png    Cartesian path error |p_d - FK(q)| over time, and per crank
    NAME-torque.png   crank torques: model feedforward, commanded, measured (0x6077)
    NAME-cycles.png   cycle statistics: wake-up latency histogram and cycle time steps
and, over all runs, closedloop-errors.png (path error of every run on one log axis).

Alignment: the desired pose of cycle n is the target of the next SYNC, whose feedback the
node reads one cycle later, so row n's desired pose meets row n + lag's measured pose
(lag 2, as delta-closedloop evaluates it). Only rows in state Running are used; the ramp
from rest (the first --ramp seconds of the motion) is shaded.

Time axis: the trajectory's time, (cycle - the first Running cycle) x --period (the control
period, default 0.004 s), not the column t_s: t_s is the node's clock (the wall clock under
deltactd), and a lock-step run on a slow machine (the emulated vcan guest: tens of ms per
cycle) spreads a 0.8 s trajectory over many seconds of it. The cycle statistics plot keeps
t_s: how long each cycle took on that clock is what it shows.
Uses Debian's python3-numpy and python3-matplotlib (/usr/bin/python3).
"""
import argparse
import os
import sys

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

RUNNING = 3


def load(path):
    d = np.genfromtxt(path, delimiter=",", names=True)
    if d.size == 0:
        raise SystemExit(f"{path}: no rows")
    return d


def aligned(d, lag, period):
    run = np.flatnonzero(d["state"] == RUNNING)
    run = run[run + lag < len(d)]
    des = np.stack([d["x_d"][run], d["y_d"][run], d["z_d"][run]], axis=1)
    act = np.stack([d["x"][run + lag], d["y"][run + lag], d["z"][run + lag]], axis=1)
    # trajectory time: control cycles since the first Running row, times the period
    t = (d["cycle"][run] - d["cycle"][run[0]]) * period
    return run, t, des, act


def plot_run(name, d, out, lag, ramp, period):
    run, t, des, act = aligned(d, lag, period)
    err = np.linalg.norm(des - act, axis=1)
    files = []

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(des[:, 0], des[:, 1], des[:, 2], lw=0.8, label="desired")
    ax.plot(act[:, 0], act[:, 1], act[:, 2], lw=0.8, ls="--", label="measured (FK of q)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{name}: platform path")
    ax.legend()
    files.append(os.path.join(out, f"{name}-path.png"))
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)

    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    axs[0].plot(t, 1e3 * err, lw=0.8)
    axs[0].set_ylabel("path error [mm]")
    rms = np.sqrt(np.mean(err[t >= ramp] ** 2)) if np.any(t >= ramp) else float("nan")
    axs[0].set_title(f"{name}: |p_d - FK(q)|, RMS after the ramp {1e3 * rms:.4f} mm")
    for i in range(3):
        k = str(i + 1)
        e = d["q_d" + k][run] - d["q" + k][run + lag]
        axs[1].plot(t, 1e3 * e, lw=0.8, label=f"crank {k}")
    axs[1].set_ylabel("q_d - q [mrad]")
    axs[1].set_xlabel("trajectory time since start of motion [s] (cycle x period)")
    axs[1].legend(loc="upper right")
    for a in axs:
        a.axvspan(0, ramp, color="0.9")
        a.grid(True, lw=0.3)
    files.append(os.path.join(out, f"{name}-error.png"))
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)

    fig, axs = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for i in range(3):
        k = str(i + 1)
        axs[i].plot(t, d["tau_ff" + k][run], lw=0.8, label="model feedforward")
        axs[i].plot(t, d["tau_cmd" + k][run], lw=0.8, ls="--", label="commanded (CST) / offset (CSP)")
        axs[i].plot(t, d["tau" + k][run + lag], lw=0.8, label="measured 0x6077")
        axs[i].set_ylabel(f"crank {k} [N m]")
        axs[i].axvspan(0, ramp, color="0.9")
        axs[i].grid(True, lw=0.3)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[0].set_title(f"{name}: crank torques")
    axs[-1].set_xlabel("trajectory time since start of motion [s] (cycle x period)")
    files.append(os.path.join(out, f"{name}-torque.png"))
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)

    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    lat = d["latency_us"]
    axs[0].hist(lat, bins=60, log=True)
    axs[0].set_xlabel("wake-up latency [us] (0: SYNC-driven or simulated clock)")
    axs[0].set_ylabel("cycles")
    dt = np.diff(d["t_s"]) * 1e3 / np.maximum(np.diff(d["cycle"]), 1)
    axs[1].plot(d["cycle"][1:], dt, lw=0.6)
    axs[1].axhline(1e3 * period, color="0.5", lw=0.6, ls="--", label=f"period {1e3 * period:g} ms")
    axs[1].set_xlabel("cycle")
    axs[1].set_ylabel("t_s per cycle [ms] (the node's clock)")
    axs[1].legend(loc="upper right", fontsize=8)
    span = d["t_s"][-1] - d["t_s"][0]
    traj = (d["cycle"][-1] - d["cycle"][0]) * period
    fig.suptitle(f"{name}: cycle statistics ({len(d)} cycles: {traj:.3f} s of trajectory in {span:.3f} s of t_s)")
    files.append(os.path.join(out, f"{name}-cycles.png"))
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    return t, err, files


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--lag", type=int, default=2)
    ap.add_argument("--ramp", type=float, default=1.0)
    ap.add_argument("--period", type=float, default=0.004, help="control period [s]: trajectory time = cycle x period")
    ap.add_argument("runs", nargs="+", help="NAME=TELEMETRY.csv")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    all_err = []
    for spec in a.runs:
        if "=" not in spec:
            sys.exit(f"telemetry.py: expected NAME=FILE, got {spec}")
        name, path = spec.split("=", 1)
        t, err, files = plot_run(name, load(path), a.out, a.lag, a.ramp, a.period)
        all_err.append((name, t, err))
        for f in files:
            print(f)
    fig, ax = plt.subplots(figsize=(10, 5))
    for name, t, err in all_err:
        ax.semilogy(t, 1e3 * np.maximum(err, 1e-6), lw=0.7, label=name)
    ax.axvspan(0, a.ramp, color="0.9")
    ax.set_xlabel("trajectory time since start of motion [s] (cycle x period)")
    ax.set_ylabel("path error [mm]")
    ax.set_title("Cartesian path error per run")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8, ncol=2)
    f = os.path.join(a.out, "closedloop-errors.png")
    fig.savefig(f, dpi=120)
    plt.close(fig)
    print(f)


if __name__ == "__main__":
    main()
