#!/usr/bin/python3
"""The delta robot model derived symbolically with SymPy (the report did it in Maxima, Annex C).

From the report's equivalent-mass energies (33)-(44), with the errata's corrections
(eq. (44): platform term m_P + 3 m_BC2 + m_T2, as in (38)), this script forms

  * the Lagrangian L = K - P over the generalised coordinates xi = (x, y, z, q1, q2, q3),
  * the Lagrange terms Lambda_j = d/dt(dL/d xi_dot_j) - dL/d xi_j  (eq. 45), with the
    pose-dependent m_T2 held constant in the derivatives, as the report does,
  * the constraints (1) and, by implicit differentiation of f_i(p(t), q_i(t)) = 0, the
    joint velocities and accelerations qd_i, qdd_i (the report's (15), (16)),
  * the constraint gradients (55)-(58),

and checks symbolically that its Lambda_j equal the corrected Annex B equations (59)-(62).
Units SI; z up, q_i > 0 = crank pointing down (as in the library).

Run it to print the results:  /usr/bin/python3 tools/derive/derive_model.py
It is imported by check_cpp.py, which compares the numbers with the C++ model.
"""
import functools

import sympy as sp

# Generalised coordinates, velocities, accelerations (time enters through the chain rule).
x, y, z, q1, q2, q3 = sp.symbols("x y z q1 q2 q3", real=True)
xd, yd, zd, qd1, qd2, qd3 = sp.symbols("xd yd zd qd1 qd2 qd3", real=True)
xdd, ydd, zdd, qdd1, qdd2, qdd3 = sp.symbols("xdd ydd zdd qdd1 qdd2 qdd3", real=True)
XI = [x, y, z, q1, q2, q3]
XID = [xd, yd, zd, qd1, qd2, qd3]
XIDD = [xdd, ydd, zdd, qdd1, qdd2, qdd3]
Q, QD, QDD = [q1, q2, q3], [qd1, qd2, qd3], [qdd1, qdd2, qdd3]

# Parameters. ct_i, st_i = cos, sin of the drive axis direction theta_i.
r, l_a, l_b, l_TP, l_TO, g = sp.symbols("r l_a l_b l_TP l_TO g", positive=True)
m_P, m_BC1, m_BC2, m_T1, m_T2, Theta_AB, m_AB, l_AB = sp.symbols(
    "m_P m_BC1 m_BC2 m_T1 m_T2 Theta_AB m_AB l_AB", real=True)
CT = sp.symbols("ct1 ct2 ct3", real=True)
ST = sp.symbols("st1 st2 st3", real=True)


def ddt(expr):
    """Total time derivative of an expression in xi, xi_dot."""
    return sum(sp.diff(expr, a) * b for a, b in zip(XI + XID, XID + XIDD))


def energies():
    """Potential (33)-(37) and kinetic (38)-(44) energy of the equivalent masses."""
    P1 = m_P * g * z                                                            # (33)
    P2 = m_T2 * g * (z + l_TP) + m_T1 * g * sp.Rational(1, 2) * (z + l_TP + l_TO)  # (34)
    P3 = -sum(m_AB * g * l_AB * sp.sin(q) for q in Q)                           # (35)
    P4 = sum(m_BC1 * g * sp.Rational(1, 2) * (z - l_a * sp.sin(q)) - m_BC2 * g * l_a * sp.sin(q)
             + m_BC2 * g * z for q in Q)                                        # (36)
    v2 = xd**2 + yd**2 + zd**2
    K1 = sp.Rational(1, 2) * (m_P + 3 * m_BC2 + m_T2) * v2                      # (38)
    K2 = sp.Rational(1, 8) * m_T1 * v2                                          # (39)
    K3 = sum(sp.Rational(1, 2) * Theta_AB * qd**2 for qd in QD)                 # (40)
    K4 = 0
    for i in range(3):
        q, qd = Q[i], QD[i]
        vB = sp.Matrix([-l_a * sp.sin(q) * qd, 0, -l_a * sp.cos(q) * qd])          # (42)
        vC = sp.Matrix([xd * CT[i] + yd * ST[i], -xd * ST[i] + yd * CT[i], zd])  # (43)
        v = vB + vC
        K4 += sp.Rational(1, 2) * m_BC2 * l_a**2 * qd**2 + sp.Rational(1, 8) * m_BC1 * v.dot(v)  # (41)
    return K1 + K2 + K3 + K4, P1 + P2 + P3 + P4


@functools.lru_cache(maxsize=None)
def lagrange_terms():
    """Lambda_1..6 of eq. (45), m_T2 and m_T1 held constant."""
    K, P = energies()
    L = K - P
    return [sp.expand(ddt(sp.diff(L, v)) - sp.diff(L, c)) for c, v in zip(XI, XID)]


def constraint(i):
    """Eq. (1) for chain i."""
    q = Q[i]
    return (((r + l_a * sp.cos(q)) * CT[i] - x)**2 + ((r + l_a * sp.cos(q)) * ST[i] - y)**2
            + (-l_a * sp.sin(q) - z)**2 - l_b**2)


@functools.lru_cache(maxsize=None)
def joint_rates():
    """qd_i and qdd_i by implicit differentiation of f_i(p(t), q_i(t)) = 0."""
    qd, qdd = [], []
    for i in range(3):
        f = constraint(i)
        f1 = sp.expand(ddt(f))            # linear in qd_i: a qd_i + b = 0
        a = sp.diff(f1, QD[i])
        qd_i = -f1.subs(QD[i], 0) / a
        f2 = sp.expand(ddt(f1))           # linear in qdd_i
        a2 = sp.diff(f2, QDD[i])
        qdd_i = -f2.subs(QDD[i], 0) / a2
        qd.append(qd_i)
        qdd.append(qdd_i)                 # still contains qd_i
    return qd, qdd


@functools.lru_cache(maxsize=None)
def constraint_gradients():
    """df_i/dx, df_i/dy, df_i/dz, df_i/dq_i (eqs. 55-58)."""
    return [[sp.expand(sp.diff(constraint(i), c)) for c in (x, y, z, Q[i])] for i in range(3)]


def annex_b_corrected():
    """Eqs. (59)-(62) as printed, with the errata's corrections 4-6 applied."""
    s = [sp.sin(q) for q in Q]
    c = [sp.cos(q) for q in Q]
    L1 = ((4 * m_T2 + m_T1 + 4 * m_P + 12 * m_BC2) * xdd
          + (3 * xdd + sum((-QDD[i] * s[i] - QD[i]**2 * c[i]) * CT[i] for i in range(3)) * l_a) * m_BC1) / 4
    L2 = ((4 * m_T2 + m_T1 + 4 * m_P + 12 * m_BC2) * ydd
          + (3 * ydd + sum((-QDD[i] * s[i] - QD[i]**2 * c[i]) * ST[i] for i in range(3)) * l_a) * m_BC1) / 4
    L3 = ((4 * zdd + 4 * g) * m_T2 + (zdd + 2 * g) * m_T1 + (4 * zdd + 4 * g) * m_P
          + (12 * zdd + 12 * g) * m_BC2
          + (3 * zdd + sum(-QDD[i] * c[i] + QD[i]**2 * s[i] for i in range(3)) * l_a + 6 * g) * m_BC1) / 4
    Lq = [-(4 * g * l_a * m_BC2 * c[i] + l_a * zdd * m_BC1 * c[i] + l_a * ydd * m_BC1 * s[i] * ST[i]
            + l_a * xdd * m_BC1 * s[i] * CT[i] - QDD[i] * l_a**2 * m_BC1 + 2 * g * l_a * m_BC1 * c[i]
            + 4 * g * l_AB * m_AB * c[i] - 4 * QDD[i] * Theta_AB - 4 * QDD[i] * m_BC2 * l_a**2) / 4
          for i in range(3)]
    return [L1, L2, L3] + Lq


def annex_b_differences():
    """Lambda_j (derived) minus the corrected (59)-(62), expanded with cos^2 + sin^2 = 1
    (for q_i and theta_i): all zero if they agree."""
    unit = {ST[i]**2: 1 - CT[i]**2 for i in range(3)}
    unit.update({sp.sin(q)**2: 1 - sp.cos(q)**2 for q in Q})
    return [sp.expand(sp.expand(a - b).subs(unit))
            for a, b in zip(lagrange_terms(), annex_b_corrected())]


def main():
    sp.init_printing(use_unicode=False)
    for j, lam in enumerate(lagrange_terms(), 1):
        print(f"Lambda_{j} =", sp.collect(lam, [xdd, ydd, zdd] + QDD + [g]))
    qd, qdd = joint_rates()
    for i in range(3):
        print(f"qd_{i + 1} =", qd[i])
        print(f"qdd_{i + 1} =", qdd[i])
    for i, row in enumerate(constraint_gradients(), 1):
        print(f"grad f_{i} (x, y, z, q_{i}) =", row)
    diffs = annex_b_differences()
    print("derived Lambda_j - corrected (59)-(62):", diffs)
    return 0 if all(d == 0 for d in diffs) else 1


if __name__ == "__main__":
    raise SystemExit(main())
