#pragma once
// The report's own formulas, written out literally as a reference for the tests:
// inverse kinematics (2)-(4), (11)-(14); velocities and accelerations (15), (16); the
// Jacobian elements (21)-(23) with (24)-(26); the constraint gradients (55)-(58); the
// Lagrange terms (59)-(62) and the multiplier scheme (46)-(49).
//
// Where the report is wrong (../shared/notes/seed-errata.md), `Printed` selects the text
// as printed and `Corrected` the corrected form:
//   (12)      gamma = atan2(C'_x, -z')              printed: arctan((r_b - x')/z')
//   (28)      m_BC1 = 2 m_BC - 2 m_BC2              printed table value: 0.10965 kg
//   (59),(60) 12 m_BC2 inside the braces           printed: 4 m_BC2
//   (60)      (-qdd sin q - qd^2 cos q) sin(theta)   printed: (+qdd sin q + qd^2 cos q)
//   (62)      theta_i, +l_a ydd m_BC1 sin q sin theta_i, and -4 qdd_i m_BC2 l_a^2 in the bracket
//                                                   printed: theta_1, -l_a ydd ..., no m_BC2 term
// Units: SI (m, rad, kg, N m); the sign conventions are the library's (z up, q > 0 down).
#include <Eigen/Dense>
#include <array>
#include <cmath>

#include "delta/model/dynamics.hpp"

namespace delta::model::report {

enum class Text { Printed, Corrected };

struct ChainIK {
  double q = 0.0, gamma = 0.0, beta = 0.0, lambda = 0.0;
  double xp = 0.0, yp = 0.0, zp = 0.0, Cx = 0.0;  ///< x'_i, y'_i, z'_i, C'_x,i
};

/// Eqs. (2)-(4), (11)-(14) for chain i.
inline ChainIK ik_chain(const Params& P, const Vec3& p, int i, Text text = Text::Corrected) {
  const double ra = P.raw.geometry.r_a, rb = P.raw.geometry.r_b;
  const double la = P.raw.geometry.l_a, lb = P.raw.geometry.l_b;
  const double ct = P.cos_theta[i], st = P.sin_theta[i];
  ChainIK k;
  k.xp = p.x() * ct + p.y() * st - ra;  // (2)
  k.yp = -p.x() * st + p.y() * ct;      // (3)
  k.zp = p.z();                         // (4)
  k.Cx = k.xp + rb;                     // (8)
  k.lambda = std::asin(k.yp / lb);      // (11)
  k.gamma = (text == Text::Corrected) ? std::atan2(k.Cx, -k.zp)        // (12), corrected
                                      : std::atan((rb - k.xp) / k.zp);  // (12), as printed
  const double rho = k.Cx / std::sin(k.gamma);
  const double lbc = lb * std::cos(k.lambda);
  k.beta = std::acos((la * la + rho * rho - lbc * lbc) / (2.0 * la * rho));  // (13)
  k.q = M_PI / 2.0 - k.gamma - k.beta;                                      // (14)
  return k;
}

/// Row i of the Jacobian qd = J pd from eqs. (21)-(23), rotated by (24)-(26).
inline Eigen::RowVector3d jacobian_row(const Params& P, const Vec3& p, int i) {
  const double la = P.raw.geometry.l_a, lb = P.raw.geometry.l_b;
  const ChainIK k = ik_chain(P, p, i);
  const double zp = k.zp, Cx = k.Cx, yp = k.yp;
  const double sg = std::sin(k.gamma), cg = std::cos(k.gamma);
  const double sl = std::sin(k.lambda), cl = std::cos(k.lambda);
  const double cb = std::cos(k.beta);
  const double sb = std::sqrt(1.0 - cb * cb);
  const double n2 = zp * zp + Cx * Cx;
  const double dgam_dx = -zp / n2, dgam_dz = Cx / n2;
  const double dlam_dy = 1.0 / std::sqrt(lb * lb - yp * yp);
  const double dq_dx =  // (21)
      zp / n2 + (sg - Cx * cg * dgam_dx) / sb *
                    ((lb * sg * cl) * (lb * sg * cl) - (la * sg) * (la * sg) + Cx * Cx) /
                    (2.0 * la * Cx * Cx * sg * sg);
  const double dq_dy = sg / sb * (lb * lb * cl * sl * dlam_dy) / (la * Cx);  // (22)
  const double rho = Cx / sg;
  const double dq_dz =  // (23)
      -Cx / n2 + cg * dgam_dz / (la * sb) *
                     ((la * la + rho * rho - (lb * cl) * (lb * cl)) / (2.0 * Cx) - Cx / (sg * sg));
  // qd_i = dq/dx' x'd + dq/dy' y'd + dq/dz' z'd with (24)-(26)
  const double ct = P.cos_theta[i], st = P.sin_theta[i];
  return {dq_dx * ct - dq_dy * st, dq_dx * st + dq_dy * ct, dq_dz};
}

/// Eqs. (15) and (16) for chain i at crank angle q: returns {qd, qdd}.
inline std::array<double, 2> qd_qdd(const Params& P, const Vec3& p, const Vec3& pd,
                                    const Vec3& pdd, double q, int i) {
  const double la = P.raw.geometry.l_a, r = P.r;
  const double x = p.x(), y = p.y(), z = p.z();
  const double xd = pd.x(), yd = pd.y(), zd = pd.z();
  const double xdd = pdd.x(), ydd = pdd.y(), zdd = pdd.z();
  const double sq = std::sin(q), cq = std::cos(q), st = P.sin_theta[i], ct = P.cos_theta[i];
  const double qd = -((z + la * sq) * zd + (y + (-r - la * cq) * st) * yd +
                      (x + (-r - la * cq) * ct) * xd) /
                    (la * (z * cq + y * sq * st + x * sq * ct - r * sq));  // (15)
  const double Z = (z + la * sq) * zdd + zd * zd + 2 * la * cq * qd * zd - la * sq * qd * qd * z +
                   (y + (-r - la * cq) * st) * ydd + yd * yd + 2 * la * sq * st * qd * yd +
                   la * cq * st * qd * qd * y + (x + (-r - la * cq) * ct) * xdd + xd * xd +
                   2 * la * sq * ct * qd * xd + la * cq * ct * qd * qd * x - r * la * cq * qd * qd;
  const double N = la * cq * z + la * sq * st * y + la * sq * ct * x - r * la * sq;
  return {qd, -Z / N};  // (16)
}

/// Equivalent masses as the report's text uses them.
struct Masses {
  double m_P = 0.0;  ///< platform incl. payload
  double m_BC1 = 0.0, m_BC2 = 0.0, m_T1 = 0.0, m_T2 = 0.0, Theta_AB = 0.0, m_AB = 0.0, l_AB = 0.0;
};

/// The report's masses: eqs. (27)-(30), or with `Printed` Annex D's m_BC1 = 0.10965 kg.
inline Masses masses(const Params& P, double payload, const Vec3& p, Text text) {
  const Inertia& in = P.raw.inertia;
  const Geometry& g = P.raw.geometry;
  Masses m;
  m.m_P = in.m_P + payload;
  m.m_BC2 = 4.0 * in.Theta_BC / (g.l_b * g.l_b);                                       // (27)
  m.m_BC1 = (text == Text::Corrected) ? 2.0 * in.m_BC - 2.0 * m.m_BC2 : 0.10965;       // (28)
  const double dz = p.z() + g.l_TP - g.l_TO;
  m.m_T2 = 2.0 * in.Theta_T / (p.x() * p.x() + p.y() * p.y() + dz * dz);               // (29)
  m.m_T1 = in.m_T - 2.0 * m.m_T2;                                                      // (30)
  m.Theta_AB = in.m_AB * in.l_AB * in.l_AB + in.Theta_motor;
  m.m_AB = in.m_AB;
  m.l_AB = in.l_AB;
  return m;
}

/// Crank torques from eqs. (46)-(49) with (55)-(58) and (59)-(62).
inline Vec3 torques(const Params& P, const Masses& M, const Vec3& p, const Vec3& pdd,
                    const Vec3& q, const Vec3& qd, const Vec3& qdd, Text text) {
  const double la = P.raw.geometry.l_a, r = P.r, g = P.raw.gravity;
  const double x = p.x(), y = p.y(), z = p.z();
  const double xdd = pdd.x(), ydd = pdd.y(), zdd = pdd.z();
  const double mT2 = M.m_T2, mT1 = M.m_T1, mP = M.m_P, mBC1 = M.m_BC1, mBC2 = M.m_BC2;
  const bool fix = (text == Text::Corrected);
  double s[3], c[3], ct[3], st[3];
  for (int i = 0; i < 3; ++i) {
    s[i] = std::sin(q[i]);
    c[i] = std::cos(q[i]);
    ct[i] = P.cos_theta[i];
    st[i] = P.sin_theta[i];
  }
  const double kBC2 = fix ? 12.0 : 4.0;
  const double L1 =  // (59)
      ((4 * mT2 + mT1 + 4 * mP + kBC2 * mBC2) * xdd +
       (3 * xdd + ((-qdd[2] * s[2] - qd[2] * qd[2] * c[2]) * ct[2] +
                   (-qdd[1] * s[1] - qd[1] * qd[1] * c[1]) * ct[1] +
                   (-qdd[0] * s[0] - qd[0] * qd[0] * c[0]) * ct[0]) * la) * mBC1) / 4;
  const double sgn60 = fix ? -1.0 : 1.0;
  const double L2 =  // (60)
      ((4 * mT2 + mT1 + 4 * mP + kBC2 * mBC2) * ydd +
       (3 * ydd + sgn60 * ((qdd[2] * s[2] + qd[2] * qd[2] * c[2]) * st[2] +
                           (qdd[1] * s[1] + qd[1] * qd[1] * c[1]) * st[1] +
                           (qdd[0] * s[0] + qd[0] * qd[0] * c[0]) * st[0]) * la) * mBC1) / 4;
  const double L3 =  // (61)
      ((4 * zdd + 4 * g) * mT2 + (zdd + 2 * g) * mT1 + (4 * zdd + 4 * g) * mP +
       (12 * zdd + 12 * g) * mBC2 +
       (3 * zdd +
        (-qdd[2] * c[2] + qd[2] * qd[2] * s[2] - qdd[1] * c[1] + qd[1] * qd[1] * s[1] -
         qdd[0] * c[0] + qd[0] * qd[0] * s[0]) * la +
        6 * g) * mBC1) / 4;
  Vec3 Lq;
  for (int i = 0; i < 3; ++i) {
    const double cth = fix ? ct[i] : ct[0], sth = fix ? st[i] : st[0];
    const double sy = fix ? 1.0 : -1.0;
    const double extra = fix ? -4 * qdd[i] * mBC2 * la * la : 0.0;
    Lq[i] = -(4 * g * la * mBC2 * c[i] + la * zdd * mBC1 * c[i] + sy * la * ydd * mBC1 * s[i] * sth +
              la * xdd * mBC1 * s[i] * cth - qdd[i] * la * la * mBC1 + 2 * g * la * mBC1 * c[i] +
              4 * g * M.l_AB * M.m_AB * c[i] - 4 * qdd[i] * M.Theta_AB + extra) / 4;  // (62)
  }
  // (46): [df_j/dxi_k] mu = Lambda_1..3, columns per constraint, with (55)-(57)
  Mat3 G;
  Vec3 fq;
  for (int i = 0; i < 3; ++i) {
    G(0, i) = 2 * x - 2 * r * ct[i] - 2 * la * c[i] * ct[i];                      // (55)
    G(1, i) = 2 * y - 2 * r * st[i] - 2 * la * c[i] * st[i];                      // (56)
    G(2, i) = 2 * z + 2 * la * s[i];                                              // (57)
    fq[i] = 2 * la * z * c[i] + 2 * la * y * s[i] * st[i] + 2 * la * x * s[i] * ct[i] -
            2 * la * r * s[i];                                                    // (58)
  }
  const Vec3 mu = G.partialPivLu().solve(Vec3(L1, L2, L3));
  return Lq - mu.cwiseProduct(fq);  // (47)-(49)
}

}  // namespace delta::model::report
