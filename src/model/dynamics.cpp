#include "delta/model/dynamics.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace delta::model {
namespace {

inline Vec3 axis_dir(const Params& P, int i) { return {P.cos_theta[i], P.sin_theta[i], 0.0}; }

// The rods' cross products c_i = d_j x d_k ((i, j, k) cyclic) and det D = d_0 . c_0: with
// them D^T x = b is x = sum_i b_i c_i / det D and (2 D) mu = a is mu_i = a . c_i / (2 det D)
// (Cramer's rule), cheaper and as accurate as a factorisation for these 3 x 3 systems.
struct RodFrame {
  Vec3 c[3];
  double inv_det = 0.0;
  bool ok = false;  ///< false at (or too near) a singularity of D: det(2 D) <= 1e-14 (2 l_b)^3
};

RodFrame rod_frame(const Params& P, const KinData& kd) {
  RodFrame f;
  const Vec3 d0 = kd.D.col(0), d1 = kd.D.col(1), d2 = kd.D.col(2);
  f.c[0] = d1.cross(d2);
  f.c[1] = d2.cross(d0);
  f.c[2] = d0.cross(d1);
  const double det = d0.dot(f.c[0]);
  const double lb = P.raw.geometry.l_b;
  f.ok = std::fabs(det) > 1e-14 * lb * lb * lb;
  f.inv_det = f.ok ? 1.0 / det : 0.0;
  return f;
}

// Crank torques from a consistent acceleration pair (pdd, qdd) at the state in kd.
// Lagrange-multiplier scheme, eqs. (45)-(49):
//   Lambda_p = sum_i mu_i grad_p f_i           (x, y, z: no external force)
//   tau_i    = Lambda_{q_i} - mu_i df_i/dq_i    (cranks)
// with the Lambda terms of Annex B, corrected as in the errata:
//   Lambda_p = M_lin pdd + m_BC1/4 sum_i a_B,i + g_lin z
//   Lambda_qi = (Theta_AB + (m_BC2 + m_BC1/4) l_a^2) qdd_i + m_BC1/4 pdd . b_i
//               - g cos q_i (m_BC1 l_a / 2 + m_BC2 l_a + m_AB l_AB)
// where b_i = dB_i/dq_i = -e_i and a_B,i = qdd_i b_i + qd_i^2 db_i/dq_i.
// With bias = false the gravity and velocity terms are left out: only the part linear in
// (pdd, qdd) remains, which gives the mass matrix without cancellation against h.
bool crank_torques(const Params& P, const MassModel& m, const KinData& kd, const RodFrame& rf,
                   const Vec3& pdd, const Vec3& qdd, Vec3& tau, bool bias = true) {
  const double la = P.raw.geometry.l_a;
  const double g = bias ? P.raw.gravity : 0.0;
  const double M_lin = m.m_plat + 3.0 * m.m_BC2 + m.m_T2 + 0.25 * m.m_T1 + 0.75 * m.m_BC1;
  const double g_lin = g * (m.m_plat + m.m_T2 + 0.5 * m.m_T1 + 1.5 * m.m_BC1 + 3.0 * m.m_BC2);
  const double Theta_q = m.Theta_AB + (m.m_BC2 + 0.25 * m.m_BC1) * la * la;
  const double g_q = g * (0.5 * m.m_BC1 * la + m.m_BC2 * la + m.m_AB * m.l_AB);

  Vec3 lambda_p = M_lin * pdd;
  lambda_p.z() += g_lin;
  if (m.m_T_rod != 0.0 || m.Theta_T_rod != 0.0)
    lambda_p += shaft_force(P, m.m_T_rod, m.Theta_T_rod, kd.p, kd.pd, pdd, bias);
  Vec3 lambda_q;
  const double qm = 0.25 * m.m_BC1;
  for (int i = 0; i < 3; ++i) {
    lambda_q[i] = Theta_q * qdd[i] - g_q * kd.cq[i];
    if (qm != 0.0) {
      // b_i = -e_i = -l_a (sin q_i u_i + cos q_i z), db_i/dq_i = -l_a (cos q_i u_i - sin q_i z)
      const double qd2 = bias ? kd.qd[i] * kd.qd[i] : 0.0;
      const double bu = -la * (qdd[i] * kd.sq[i] + qd2 * kd.cq[i]);  // along u_i
      const double bz = -la * (qdd[i] * kd.cq[i] - qd2 * kd.sq[i]);  // along z
      lambda_p.x() += qm * bu * P.cos_theta[i];
      lambda_p.y() += qm * bu * P.sin_theta[i];
      lambda_p.z() += qm * bz;
      lambda_q[i] -= qm * pdd.dot(kd.E.col(i));
    }
  }
  // grad_p f_i = 2 d_i: solve (2 D) mu = Lambda_p, mu_i = Lambda_p . c_i / (2 det D).
  if (!rf.ok) return false;
  const double s = 0.5 * rf.inv_det;
  tau[0] = lambda_q[0] - s * lambda_p.dot(rf.c[0]) * kd.fq[0];
  tau[1] = lambda_q[1] - s * lambda_p.dot(rf.c[1]) * kd.fq[1];
  tau[2] = lambda_q[2] - s * lambda_p.dot(rf.c[2]) * kd.fq[2];
  return std::isfinite(tau[0]) && std::isfinite(tau[1]) && std::isfinite(tau[2]);
}

}  // namespace

double friction_torque(const Friction& f, int j, double qd) {
  const auto i = static_cast<std::size_t>(j);
  const double c = f.coulomb[i];
  return f.viscous[i] * qd + (c != 0.0 ? c * std::tanh(qd / f.smoothing) : 0.0);
}

Vec3 shaft_force(const Params& P, double m_T, double Theta_T, const Vec3& p, const Vec3& pd,
                 const Vec3& pdd, bool bias) {
  const Geometry& g = P.raw.geometry;
  const Vec3 s(p.x(), p.y(), p.z() + g.l_TP - g.l_TO);
  const double L2 = s.squaredNorm();
  const double inv2 = L2 > 0.0 ? 1.0 / L2 : 0.0;
  const double sa = s.dot(pdd);
  Vec3 F = (0.25 * m_T) * pdd + (Theta_T * inv2) * (pdd - (sa * inv2) * s);
  if (bias) {
    const double sv = s.dot(pd);
    F += (Theta_T * inv2 * inv2) * (2.0 * sv * sv * inv2 * s - 2.0 * sv * pd);
    F.z() += 0.5 * m_T * P.raw.gravity;
  }
  return F;
}

ShaftMasses shaft_masses(const Params& P, const Vec3& p) {
  const Inertia& in = P.raw.inertia;
  if (in.Theta_T == 0.0 && in.m_T == 0.0) return {};
  const double dz = p.z() + P.raw.geometry.l_TP - P.raw.geometry.l_TO;
  const double L2 = p.x() * p.x() + p.y() * p.y() + dz * dz;
  ShaftMasses s;
  s.m_T2 = (L2 > 0.0) ? 2.0 * in.Theta_T / L2 : 0.0;  // eq. (29)
  s.m_T1 = in.m_T - 2.0 * s.m_T2;                      // eq. (30)
  return s;
}

MassModel mass_model(const Params& P, Reduction red, double payload, const Vec3& p) {
  const Inertia& in = P.raw.inertia;
  MassModel m;
  m.m_plat = in.m_P + payload;
  m.m_BC2 = P.m_BC2;
  m.m_BC1 = (red == Reduction::NoRodMass || red == Reduction::NoShaftNoRod) ? 0.0 : P.m_BC1;
  if (red == Reduction::Full || red == Reduction::NoRodMass) {
    if (P.raw.shaft == ShaftModel::Rigid) {
      m.m_T_rod = in.m_T;
      m.Theta_T_rod = in.Theta_T;
    } else {
      const ShaftMasses s = shaft_masses(P, p);
      m.m_T1 = s.m_T1;
      m.m_T2 = s.m_T2;
    }
  }
  m.Theta_AB = P.Theta_AB;
  m.m_AB = in.m_AB;
  m.l_AB = in.l_AB;
  m.Theta_Tphi = in.Theta_Tphi;
  return m;
}

Status inverse_dynamics(const Params& P, const MassModel& m, const KinData& kd, double phid,
                        double phidd, Vec4& tau) {
  if (!std::isfinite(phidd) || !std::isfinite(phid)) return {Code::NonFinite, -1};
  Vec3 t3;
  if (!crank_torques(P, m, kd, rod_frame(P, kd), kd.pdd, kd.qdd, t3)) return {Code::Singular, -1};
  const Friction& f = P.raw.friction;
  for (int i = 0; i < 3; ++i) tau[i] = t3[i] + friction_torque(f, i, kd.qd[i]);
  tau[3] = m.Theta_Tphi * phidd + friction_torque(f, 3, phid);  // eq. (54) and friction
  return {};
}

Status payload_torques(const Params& P, const KinData& kd, Vec3& y) {
  MassModel unit;
  unit.m_plat = 1.0;
  if (!crank_torques(P, unit, kd, rod_frame(P, kd), kd.pdd, kd.qdd, y)) return {Code::Singular, -1};
  return {};
}

Status joint_space_model(const Params& P, const MassModel& m, const KinData& kd, Mat3& M,
                         Vec3& h) {
  const double la = P.raw.geometry.l_a;
  // Second derivative of the constraints: d_i . pdd = -(d_i . e_i) qdd_i - w_i, with
  // w_i = |d/dt d_i|^2 + qd_i^2 d_i . de_i/dq_i, so pdd is affine in qdd.
  Vec3 w, de;
  for (int i = 0; i < 3; ++i) {
    const Vec3 d = kd.D.col(i);
    const Vec3 e = kd.E.col(i);
    const Vec3 e_q = la * (kd.cq[i] * axis_dir(P, i) - Vec3(0.0, 0.0, kd.sq[i]));
    const Vec3 dd = kd.pd + kd.qd[i] * e;
    w[i] = dd.dot(dd) + kd.qd[i] * kd.qd[i] * d.dot(e_q);
    de[i] = d.dot(e);
  }
  const RodFrame rf = rod_frame(P, kd);
  if (!rf.ok) return {Code::Singular, -1};
  // D^T pdd = b  =>  pdd = sum_i b_i c_i / det D
  auto solve_DT = [&](const Vec3& b) -> Vec3 {
    return (b[0] * rf.c[0] + b[1] * rf.c[1] + b[2] * rf.c[2]) * rf.inv_det;
  };
  // h: the torques at qdd = 0 (pdd from the velocity terms alone); column j of M: the
  // linear part alone at qdd = e_j (pdd = -D^-T (d_j . e_j) e_j), so that M is not the
  // difference of two large numbers.
  if (!crank_torques(P, m, kd, rf, solve_DT(-w), Vec3::Zero(), h)) return {Code::Singular, -1};
  for (int i = 0; i < 3; ++i) h[i] += friction_torque(P.raw.friction, i, kd.qd[i]);
  for (int j = 0; j < 3; ++j) {
    const Vec3 unit = Vec3::Unit(j);
    Vec3 col;
    if (!crank_torques(P, m, kd, rf, -de[j] * rf.inv_det * rf.c[j], unit, col, false))
      return {Code::Singular, -1};
    M.col(j) = col;
  }
  return {};
}

double energy(const Params& P, const MassModel& m, const KinData& kd) {
  const Geometry& g = P.raw.geometry;
  const double grav = P.raw.gravity;
  const Vec3& p = kd.p;
  const Vec3& pd = kd.pd;
  const double v2 = pd.squaredNorm();
  double K = 0.5 * (m.m_plat + 3.0 * m.m_BC2 + m.m_T2) * v2 + 0.125 * m.m_T1 * v2;  // (38), (39)
  double U = m.m_plat * p.z() + m.m_T2 * (p.z() + g.l_TP) +
             0.5 * (m.m_T1 + m.m_T_rod) * (p.z() + g.l_TP + g.l_TO);  // (33), (34)
  if (m.m_T_rod != 0.0 || m.Theta_T_rod != 0.0) {  // the rigid rod (shaft_force)
    const Vec3 s(p.x(), p.y(), p.z() + g.l_TP - g.l_TO);
    const double L2 = s.squaredNorm();
    K += 0.125 * m.m_T_rod * v2 + (L2 > 0.0 ? 0.5 * m.Theta_T_rod * s.cross(pd).squaredNorm() / (L2 * L2) : 0.0);
  }
  for (int i = 0; i < 3; ++i) {
    const double qd = kd.qd[i];
    const Vec3 vB = -qd * kd.E.col(i);
    K += 0.5 * (m.Theta_AB + m.m_BC2 * g.l_a * g.l_a) * qd * qd +
         0.125 * m.m_BC1 * (vB + pd).squaredNorm();  // (40), (41)
    U += 0.5 * m.m_BC1 * (p.z() - g.l_a * kd.sq[i]) - m.m_BC2 * g.l_a * kd.sq[i] +
         m.m_BC2 * p.z() - m.m_AB * m.l_AB * kd.sq[i];  // (35), (36)
  }
  return K + grav * U;
}

}  // namespace delta::model
