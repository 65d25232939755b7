#include "delta/model/kinematics.hpp"

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <limits>

namespace delta::model {
namespace {

inline bool finite3(const Vec3& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

inline Vec3 axis_dir(const Params& P, int i) { return {P.cos_theta[i], P.sin_theta[i], 0.0}; }

// atan(t) for |t| <= kAtanMax, about twice as fast as std::atan and as accurate (<= 2 ulp):
// atan(t) = atan(t_k) + atan(r), t_k = k / 32 the nearest grid point, r = (t - t_k) / (1 + t t_k),
// |r| <= 1/64, atan(r) by its Taylor series to r^9 (remainder < r^11 / 11 < 2e-21).
constexpr int kAtanSteps = 32;
constexpr double kAtanMax = 2.0;
const std::array<double, 2 * kAtanSteps + 1> kAtanTable = [] {
  std::array<double, 2 * kAtanSteps + 1> t{};
  for (int k = 0; k <= 2 * kAtanSteps; ++k) t[k] = std::atan(static_cast<double>(k) / kAtanSteps);
  return t;
}();

inline double atan_small(double t) {
  const double a = std::fabs(t);
  const int k = static_cast<int>(a * kAtanSteps + 0.5);
  const double tk = static_cast<double>(k) * (1.0 / kAtanSteps);
  const double r = (a - tk) / (1.0 + a * tk);
  const double r2 = r * r;
  const double series =
      r * (1.0 + r2 * (-1.0 / 3.0 + r2 * (1.0 / 5.0 + r2 * (-1.0 / 7.0 + r2 * (1.0 / 9.0)))));
  const double v = kAtanTable[k] + series;
  return std::copysign(v, t);
}

// q from its sine and cosine: 2 atan(s / (1 + c)) where that is well conditioned and the
// argument in range (|q| < 2 atan(2) = 126.9 deg; 1 + c > 0.4), atan2 otherwise.
inline double angle_of(double s, double c) {
  if (c > -0.4) {
    const double t = s / (1.0 + c);
    if (std::fabs(t) <= kAtanMax) return 2.0 * atan_small(t);
  }
  return std::atan2(s, c);
}

}  // namespace

const char* describe(Code c) {
  switch (c) {
    case Code::Ok: return "ok";
    case Code::NonFinite: return "non-finite input";
    case Code::Unreachable: return "pose out of reach of the rod";
    case Code::Singular: return "kinematic singularity";
  }
  return "unknown";
}

double constraint(const Params& P, const Vec3& p, double q_i, int i) {
  const double la = P.raw.geometry.l_a, lb = P.raw.geometry.l_b;
  const double rc = P.r + la * std::cos(q_i);
  const double dx = rc * P.cos_theta[i] - p.x();
  const double dy = rc * P.sin_theta[i] - p.y();
  const double dz = -la * std::sin(q_i) - p.z();
  return dx * dx + dy * dy + dz * dz - lb * lb;
}

Status inverse_kinematics(const Params& P, const Vec3& p, KinData& kd) {
  if (!finite3(p)) return {Code::NonFinite, -1};
  const double la = P.raw.geometry.l_a, lb = P.raw.geometry.l_b;
  kd.p = p;
  for (int i = 0; i < 3; ++i) {
    const double c = P.cos_theta[i], s = P.sin_theta[i];
    // Platform joint seen from the drive axis, in the chain's frame (eqs. 2-4, 8):
    // X = x'_i + r_b outwards along the crank plane, Y = y'_i along the axis.
    const double X = p.x() * c + p.y() * s - P.r;
    const double Y = -p.x() * s + p.y() * c;
    const double Z = p.z();
    // (l_a cos q - X)^2 + Y^2 + (l_a sin q + Z)^2 = l_b^2  <=>  A cos q + B sin q = C
    const double A = -2.0 * la * X;
    const double B = 2.0 * la * Z;
    const double C = lb * lb - la * la - X * X - Y * Y - Z * Z;
    const double R2 = A * A + B * B;
    const double disc = R2 - C * C;
    if (!(R2 > 0.0) || disc < 0.0) return {Code::Unreachable, static_cast<std::int8_t>(i)};
    // Knee-out branch q = atan2(B, A) + acos(C / R), in sine/cosine form.
    const double S = std::sqrt(disc);  // = -df_i/dq_i at the solution
    const double inv_R2 = 1.0 / R2;
    const double cq = (A * C - B * S) * inv_R2;
    const double sq = (B * C + A * S) * inv_R2;
    if (S < 2.0 * kSingularTolerance * la * lb) return {Code::Singular, static_cast<std::int8_t>(i)};
    kd.cq[i] = cq;
    kd.sq[i] = sq;
    kd.q[i] = angle_of(sq, cq);  // = atan2(sq, cq)
    const Vec3 u = axis_dir(P, i);
    // d_i = C_i - B_i, e_i = dd_i/dq_i
    const Vec3 d{p.x() - (P.r + la * cq) * c, p.y() - (P.r + la * cq) * s, p.z() + la * sq};
    const Vec3 e = la * (sq * u + Vec3(0.0, 0.0, cq));
    kd.D.col(i) = d;
    kd.E.col(i) = e;
    kd.fq[i] = 2.0 * d.dot(e);
    kd.J.row(i) = (-2.0 / kd.fq[i]) * d.transpose();
  }
  return {};
}

Status differential_kinematics(const Params& P, const Vec3& pd, const Vec3& pdd, KinData& kd) {
  if (!finite3(pd) || !finite3(pdd)) return {Code::NonFinite, -1};
  const double la = P.raw.geometry.l_a;
  kd.pd = pd;
  kd.pdd = pdd;
  for (int i = 0; i < 3; ++i) {
    const Vec3 d = kd.D.col(i);
    const Vec3 e = kd.E.col(i);
    const double de = 0.5 * kd.fq[i];
    const double qd = -d.dot(pd) / de;  // eq. (15)
    const Vec3 u = axis_dir(P, i);
    const Vec3 e_q = la * (kd.cq[i] * u - Vec3(0.0, 0.0, kd.sq[i]));  // de_i/dq_i
    const Vec3 dd = pd + qd * e;                                      // d/dt d_i
    kd.qd[i] = qd;
    kd.qdd[i] = -(dd.dot(dd) + d.dot(pdd) + qd * qd * d.dot(e_q)) / de;  // eq. (16)
  }
  return {};
}

Status forward_kinematics(const Params& P, const Vec3& q, Vec3& p) {
  if (!finite3(q)) return {Code::NonFinite, -1};
  const double la = P.raw.geometry.l_a, lb = P.raw.geometry.l_b;
  // Sphere centres: the platform point is at distance l_b from c_i = B_i - r_b u_i.
  Vec3 c[3];
  for (int i = 0; i < 3; ++i) {
    const double rc = P.r + la * std::cos(q[i]);
    c[i] = Vec3(rc * P.cos_theta[i], rc * P.sin_theta[i], -la * std::sin(q[i]));
  }
  const Vec3 a = c[1] - c[0];
  const Vec3 b = c[2] - c[0];
  const double dist = a.norm();
  if (!(dist > 1e-12)) return {Code::Singular, 1};
  const Vec3 ex = a / dist;
  const double ib = ex.dot(b);
  Vec3 ey = b - ib * ex;
  const double jb = ey.norm();
  if (!(jb > 1e-12)) return {Code::Singular, 2};
  ey /= jb;
  const Vec3 ez = ex.cross(ey);
  // Equal radii: x = dist / 2; y from the third sphere.
  const double x = 0.5 * dist;
  const double y = (ib * ib + jb * jb - 2.0 * ib * x) / (2.0 * jb);
  const double h2 = lb * lb - x * x - y * y;
  if (h2 < 0.0) return {Code::Unreachable, -1};
  const double h = std::sqrt(h2);
  const Vec3 base = c[0] + x * ex + y * ey;
  const Vec3 p1 = base + h * ez;
  const Vec3 p2 = base - h * ez;
  p = (p1.z() < p2.z()) ? p1 : p2;
  return {};
}

Status joint_motion_kinematics(const Params& P, const Vec3& q, const Vec3& qd, const Vec3& qdd,
                               KinData& kd) {
  if (!finite3(qd) || !finite3(qdd)) return {Code::NonFinite, -1};
  Vec3 p;
  Status st = forward_kinematics(P, q, p);
  if (!st.ok()) return st;
  st = inverse_kinematics(P, p, kd);
  if (!st.ok()) return st;
  const Vec3 pd = platform_velocity(kd, qd);
  const double la = P.raw.geometry.l_a;
  Vec3 b;
  for (int i = 0; i < 3; ++i) {
    const Vec3 d = kd.D.col(i);
    const Vec3 e = kd.E.col(i);
    const Vec3 e_q = la * (kd.cq[i] * axis_dir(P, i) - Vec3(0.0, 0.0, kd.sq[i]));
    const Vec3 dd = pd + qd[i] * e;
    b[i] = -qdd[i] * d.dot(e) - dd.dot(dd) - qd[i] * qd[i] * d.dot(e_q);
  }
  const Vec3 pdd = kd.D.transpose().partialPivLu().solve(b);
  return differential_kinematics(P, pd, pdd, kd);
}

double condition_number(const Mat3& J) {
  // Singular values are the square roots of the eigenvalues of J^T J (ascending).
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(J.transpose() * J, Eigen::EigenvaluesOnly);
  const Vec3 ev = es.eigenvalues();
  if (!(ev[0] > 0.0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(ev[2] / ev[0]);
}

Vec3 platform_velocity(const KinData& kd, const Vec3& qd) { return kd.J.partialPivLu().solve(qd); }

}  // namespace delta::model
