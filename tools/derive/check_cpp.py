#!/usr/bin/python3
"""Checks the C++ model against the SymPy derivation (derive_model.py) at random states.

    /usr/bin/python3 tools/derive/check_cpp.py --eval BUILD/tests/model/model_eval [--states N]

Draws N random states (reduction level 0..3, payload, platform position, velocity and
acceleration), has the C++ helper `model_eval` print its q, qd, qdd, tau, M, h and energy
with %.17g, and evaluates the symbolic results at the same states:

  * q:       only its branch and constraint residual (|f_i| and the sign of df_i/dq_i)
  * qd, qdd: implicit differentiation of (1)
  * tau:     the derived Lambda_j and the multiplier scheme (46)-(49)
  * M, h:    tau = M qdd + h with the platform acceleration eliminated through d^2 f_i/dt^2 = 0
  * E:       K + P from (33)-(44)

Every quantity must agree to 1e-10 relative (to the largest entry of its vector). Also
requires the derived Lambda_j to equal the corrected Annex B equations symbolically.
Exits 0 on success, 1 on any mismatch.
"""
import argparse
import math
import subprocess
import sys

import numpy as np
import sympy as sp

import derive_model as dmod

# Default parameters (the library's default_params(), the report's Annex D with the
# errata's geometry); derived masses from eqs. (27)-(30).
GEOM = dict(r_a=0.200, r_b=0.045, l_a=0.350, l_b=0.8899, theta_deg=(0.0, 120.0, 240.0),
            l_TP=0.030, l_TO=0.0)
INERTIA = dict(m_P=0.13107, m_BC=0.071477, Theta_BC=0.0065928, m_T=0.42140, Theta_T=0.020445,
               m_AB=0.9109892, l_AB=0.1069968, Theta_motor=0.0)
GRAVITY = 9.81
TOL = 1e-10


def masses(level, payload, p):
    lb = GEOM["l_b"]
    m_BC2 = 4.0 * INERTIA["Theta_BC"] / lb**2                       # (27)
    m_BC1 = 2.0 * INERTIA["m_BC"] - 2.0 * m_BC2                      # (28), corrected
    L2 = p[0]**2 + p[1]**2 + (p[2] + GEOM["l_TP"] - GEOM["l_TO"])**2
    m_T2 = 2.0 * INERTIA["Theta_T"] / L2                             # (29)
    m_T1 = INERTIA["m_T"] - 2.0 * m_T2                               # (30)
    if level in (1, 3):
        m_T1 = m_T2 = 0.0
    if level in (2, 3):
        m_BC1 = 0.0
    return {dmod.m_P: INERTIA["m_P"] + payload, dmod.m_BC1: m_BC1, dmod.m_BC2: m_BC2,
            dmod.m_T1: m_T1, dmod.m_T2: m_T2,
            dmod.Theta_AB: INERTIA["m_AB"] * INERTIA["l_AB"]**2 + INERTIA["Theta_motor"],
            dmod.m_AB: INERTIA["m_AB"], dmod.l_AB: INERTIA["l_AB"]}


def fixed_parameters():
    th = [math.radians(a) for a in GEOM["theta_deg"]]
    sub = {dmod.r: GEOM["r_a"] - GEOM["r_b"], dmod.l_a: GEOM["l_a"], dmod.l_b: GEOM["l_b"],
           dmod.l_TP: GEOM["l_TP"], dmod.l_TO: GEOM["l_TO"], dmod.g: GRAVITY}
    for i in range(3):
        sub[dmod.CT[i]] = math.cos(th[i])
        sub[dmod.ST[i]] = math.sin(th[i])
    return sub


MASS_SYMS = [dmod.m_P, dmod.m_BC1, dmod.m_BC2, dmod.m_T1, dmod.m_T2, dmod.Theta_AB, dmod.m_AB, dmod.l_AB]
ARGS = dmod.XI + dmod.XID + dmod.XIDD + MASS_SYMS


def compile_model():
    """Lambdified numeric functions of (xi, xi_dot, xi_ddot, masses)."""
    sub = fixed_parameters()
    lam = [e.subs(sub) for e in dmod.lagrange_terms()]
    qd, qdd = dmod.joint_rates()
    grads = dmod.constraint_gradients()
    f = [dmod.constraint(i).subs(sub) for i in range(3)]
    # second time derivative of f_i: linear in (pdd, qdd_i); its free term w_i
    f2 = [sp.expand(dmod.ddt(dmod.ddt(dmod.constraint(i)))).subs(sub) for i in range(3)]
    K, P = dmod.energies()
    fn = lambda exprs: sp.lambdify(ARGS, exprs, "math")
    # the part of Lambda linear in the accelerations: no gravity (and evaluated at qd = 0)
    lam_lin = [e.subs(dmod.g, 0).subs(sub) for e in dmod.lagrange_terms()]
    return dict(
        lam=fn(lam),
        lam_lin=fn(lam_lin),
        qd=fn([e.subs(sub) for e in qd]),
        qdd=fn([e.subs(sub) for e in qdd]),
        grad=fn([[e.subs(sub) for e in row] for row in grads]),
        f=fn(f),
        f2=fn(f2),
        E=fn((K + P).subs(sub)),
    )


class Model:
    def __init__(self):
        self.fn = compile_model()

    def args(self, p, pd, pdd, q, qd, qdd, m):
        return list(p) + list(q) + list(pd) + list(qd) + list(pdd) + list(qdd) + [m[s] for s in MASS_SYMS]

    def tau(self, p, pd, pdd, q, qd, qdd, m, linear=False):
        a = self.args(p, pd, pdd, q, qd, qdd, m)
        lam = np.array(self.fn["lam_lin" if linear else "lam"](*a))
        grad = np.array(self.fn["grad"](*a))          # row i: df_i/dx, dy, dz, dq_i
        mu = np.linalg.solve(grad[:, :3].T, lam[:3])  # (46)
        return lam[3:] - mu * grad[:, 3]              # (47)-(49)

    def evaluate(self, level, payload, p, pd, pdd, q_cpp):
        m = masses(level, payload, p)
        zero3 = [0.0] * 3
        a0 = self.args(p, pd, pdd, q_cpp, zero3, zero3, m)
        f = np.array(self.fn["f"](*a0))
        grad = np.array(self.fn["grad"](*a0))
        qd = np.array(self.fn["qd"](*a0))
        qdd = np.array(self.fn["qdd"](*self.args(p, pd, pdd, q_cpp, qd, zero3, m)))
        tau = self.tau(p, pd, pdd, q_cpp, qd, qdd, m)
        # tau = M qdd + h: pdd follows from qdd through f2_i = grad_p f_i . pdd + fq_i qdd_i + w_i = 0
        w = np.array(self.fn["f2"](*self.args(p, pd, zero3, q_cpp, qd, zero3, m)))
        G = grad[:, :3]
        h = self.tau(p, pd, np.linalg.solve(G, -w), q_cpp, qd, zero3, m)
        # column j of M: the linear part alone (no gravity, qd = 0, no w) at qdd = e_j
        def m_col(j):
            e = np.eye(3)[j]
            return self.tau(p, pd, np.linalg.solve(G, -grad[:, 3] * e), q_cpp, zero3, e, m,
                            linear=True)
        M = np.column_stack([m_col(j) for j in range(3)])
        E = self.fn["E"](*self.args(p, pd, pdd, q_cpp, qd, qdd, m))
        return dict(f=f, fq=grad[:, 3], qd=qd, qdd=qdd, tau=tau, M=M, h=h, E=E)


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    states = []
    for k in range(n):
        level = k % 4
        payload = rng.uniform(0.0, 1.0)
        p = [rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35), rng.uniform(-1.05, -0.45)]
        pd = list(rng.uniform(-4.0, 4.0, 3))
        pdd = list(rng.uniform(-150.0, 150.0, 3))
        states.append((level, payload, p, pd, pdd))
    return states


def run_cpp(exe, states):
    lines = "".join("%d %.17g %s\n" % (lv, pl, " ".join("%.17g" % v for v in p + pd + pdd))
                    for lv, pl, p, pd, pdd in states)
    out = subprocess.run([exe], input=lines, capture_output=True, text=True, check=True).stdout
    rows = out.strip().split("\n")
    if len(rows) != len(states):
        raise RuntimeError("model_eval printed %d lines for %d states" % (len(rows), len(states)))
    res = []
    for row in rows:
        v = row.split()
        if v[0] != "0":
            res.append(None)
            continue
        x = [float(s) for s in v[1:]]
        res.append(dict(q=np.array(x[0:3]), qd=np.array(x[3:6]), qdd=np.array(x[6:9]),
                        tau=np.array(x[9:12]), M=np.array(x[12:21]).reshape(3, 3),
                        h=np.array(x[21:24]), E=x[24]))
    return res


def rel(a, b):
    a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--eval", required=True, help="path of the model_eval helper")
    ap.add_argument("--states", type=int, default=400)
    ap.add_argument("--seed", type=int, default=20070920)
    args = ap.parse_args()

    diffs = dmod.annex_b_differences()
    if any(d != 0 for d in diffs):
        print("FAIL: derived Lambda_j differ from the corrected (59)-(62):", diffs)
        return 1
    print("derived Lambda_1..6 == corrected Annex B (59)-(62), symbolically")

    model = Model()
    states = random_states(args.states, args.seed)
    cpp = run_cpp(args.eval, states)
    worst = {k: 0.0 for k in ("qd", "qdd", "tau", "M", "h", "E")}
    worst_f = 0.0
    used = 0
    failures = 0
    for st, c in zip(states, cpp):
        if c is None:
            continue
        used += 1
        s = model.evaluate(*st, c["q"])
        worst_f = max(worst_f, float(np.max(np.abs(s["f"]))))
        if np.any(s["fq"] >= 0.0):  # the knee-out branch has df_i/dq_i < 0
            print("FAIL: not the knee-out branch at", st, c["q"])
            failures += 1
        for k in worst:
            e = rel(c[k], s[k])
            worst[k] = max(worst[k], e)
            if not e <= TOL:
                failures += 1
                if failures < 10:
                    print("FAIL: %s differs by %.3g (relative) at %s" % (k, e, st))
    print("states: %d drawn, %d reachable and compared; max |f_i(p, q_cpp)| = %.3g m^2" %
          (len(states), used, worst_f))
    for k, v in worst.items():
        print("  %-4s max relative difference C++ vs SymPy: %.3g" % (k, v))
    if used < 200:
        print("FAIL: fewer than 200 states compared")
        return 1
    if worst_f > 1e-12:
        print("FAIL: C++ q violates the constraint")
        return 1
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
