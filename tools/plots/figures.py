#!/usr/bin/python3
"""The report's validation figures (Figs. 8-13) from the CSVs of delta-validate.

Usage: /usr/bin/python3 tools/plots/figures.py DIR
Reads DIR/trajectory.csv, DIR/torques_0g.csv, DIR/torques_<P>g.csv, DIR/error_*.csv
(P: the loaded case, 500 by default) and writes DIR/fig08_trajectory.png ...
DIR/fig13_misparam_error.png. Uses Debian's numpy and matplotlib (Agg backend).
"""
import glob
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 130


def load(path):
    return np.genfromtxt(path, delimiter=",", names=True)


def save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print(path)


def loaded_case(out_dir):
    """Grams of the loaded case: the torques_<g>g.csv other than 0 g."""
    grams = []
    for p in glob.glob(os.path.join(out_dir, "torques_*g.csv")):
        g = int(os.path.basename(p)[len("torques_"):-len("g.csv")])
        if g != 0:
            grams.append(g)
    if not grams:
        sys.exit("figures.py: no loaded case (torques_<g>g.csv with g > 0) in " + out_dir)
    return min(grams)


def misparam_grams(out_dir):
    """Payload the misparameterised model assumed (summary.csv row with level -1) [g]."""
    sm = load(os.path.join(out_dir, "summary.csv"))
    rows = sm[sm["level"] == -1]
    return float(rows["payload_model"][0]) * 1000.0


def fig8(out_dir):
    tr = load(os.path.join(out_dir, "trajectory.csv"))
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(tr["x"], tr["y"], tr["z"], lw=0.5, color="tab:blue")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("Fig. 8: test trajectory, eqs. (50)-(52), 10 s")
    save(fig, out_dir, "fig08_trajectory.png")


def fig9(out_dir):
    er = load(os.path.join(out_dir, "error_0g.csv"))
    t = er["t"]
    fig, ax = plt.subplots(figsize=(9, 4.8))
    floor = 1e-17  # E = 0 cannot be drawn on a log axis
    ax.semilogy(t, np.maximum(er["E_point_L0"], floor), lw=0.6,
                label="full model vs point-mass MuJoCo (same equivalent masses)")
    ax.semilogy(t, np.maximum(er["E_rigid_L0"], floor), lw=0.6,
                label="full model vs rigid-body MuJoCo (distributed masses)")
    if "E_rigid_L0r" in er.dtype.names:
        ax.semilogy(t, np.maximum(er["E_rigid_L0r"], floor), lw=0.6,
                    label="full model, model.shaft: rigid, vs rigid-body MuJoCo")
    ax.axhline(1e-3, color="k", ls="--", lw=1, label="report's bound vs SimMechanics (1 \u2030)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("E(t) = \u03a3|\u03c4\u1d62 \u2212 \u03c4\u1d62,\u2099| / max|\u03c4\u2099|")
    ax.set_title("Fig. 9: relative deviation E on the test trajectory, no payload")
    ax.set_ylim(1e-14, 1)
    ax.grid(True, which="major", alpha=0.4)
    ax.legend(loc="center right", fontsize=8)
    save(fig, out_dir, "fig09_error.png")


def tau_fig(out_dir, grams, title, name, series):
    tq = load(os.path.join(out_dir, "torques_%dg.csv" % grams))
    t = tq["t"]
    fig, (ax, az) = plt.subplots(2, 1, figsize=(10, 6.4), gridspec_kw={"height_ratios": [3, 2]})
    # the first series is the reference: drawn wide underneath the others
    for n, (col, label, style) in enumerate(series):
        ax.plot(t, tq[col], style, lw=2.0 if n == 0 else 0.7, alpha=0.5 if n == 0 else 1.0, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("\u03c4\u2081 [N m]")
    ax.set_title(title)
    ax.grid(True, alpha=0.4)
    ax.legend(loc="upper left", fontsize=8)
    # zoom on the last second, where the x chirp is fastest
    zoom = t >= 9.0
    for n, (col, label, style) in enumerate(series):
        az.plot(t[zoom], tq[col][zoom], style, lw=3.0 if n == 0 else 1.0, alpha=0.5 if n == 0 else 1.0,
                label=label)
    az.set_xlabel("t [s] (last second, enlarged)")
    az.set_ylabel("\u03c4\u2081 [N m]")
    az.grid(True, alpha=0.4)
    save(fig, out_dir, name)


def fig13(out_dir, grams, mis):
    er = load(os.path.join(out_dir, "error_%dg.csv" % grams))
    t = er["t"]
    fig, ax = plt.subplots(figsize=(9, 4.8))
    ax.semilogy(t, er["E_point_mis"], lw=0.6,
                label="full model, %.0f g assumed, vs point-mass MuJoCo with %d g" % (mis, grams))
    ax.semilogy(t, er["E_rigid_mis"], lw=0.6,
                label="full model, %.0f g assumed, vs rigid-body MuJoCo with %d g" % (mis, grams))
    ax.semilogy(t, er["E_rigid_L0"], lw=0.6, alpha=0.7,
                label="full model, %d g (right payload), vs rigid-body MuJoCo" % grams)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("E(t)")
    ax.set_title("Fig. 13: relative deviation E, payload %d g, model assumes %.0f g (%+.0f %%)"
                 % (grams, mis, 100.0 * (mis - grams) / grams))
    ax.set_ylim(1e-4, 1)
    ax.grid(True, which="major", alpha=0.4)
    ax.legend(loc="lower right", fontsize=8)
    save(fig, out_dir, "fig13_misparam_error.png")


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: figures.py DIR (the --out directory of delta-validate)")
    out_dir = sys.argv[1]
    g = loaded_case(out_dir)
    mis = misparam_grams(out_dir)
    fig8(out_dir)
    fig9(out_dir)
    level2 = [("mj_rigid_tau1", "rigid-body MuJoCo (truth)", "k-"),
              ("model_L0_tau1", "full model (level 0)", "-"),
              ("model_L2_tau1", "reduced model (level 2, without m_BC1)", "--"),
              ("model_L0r_tau1", "full model, model.shaft: rigid", ":")]
    tau_fig(out_dir, 0, "Fig. 10: drive 1 torque, reduction level 2 vs full model, no payload",
            "fig10_level2_no_payload.png", level2)
    tau_fig(out_dir, g, "Fig. 11: drive 1 torque, reduction level 2 vs full model, %d g payload" % g,
            "fig11_level2_payload.png", level2)
    tau_fig(out_dir, g, "Fig. 12: drive 1 torque, payload %d g, model assumes %.0f g (%+.0f %%)"
            % (g, mis, 100.0 * (mis - g) / g), "fig12_misparam_tau.png",
            [("mj_point_L0_tau1", "point-mass MuJoCo, %d g (truth of the model's masses)" % g, "k-"),
             ("model_L0_tau1", "full model, %d g" % g, "-"),
             ("model_L0_mis_tau1", "full model, %.0f g (misparameterised)" % mis, "--")])
    fig13(out_dir, g, mis)


if __name__ == "__main__":
    main()
