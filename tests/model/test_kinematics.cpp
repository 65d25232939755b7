// Kinematics of the model against its definition: constraint (1) over a dense workspace
// grid, forward(inverse(p)) = p, the Jacobian against finite differences of the inverse
// kinematics, qd and qdd against finite differences in time along two trajectories, the
// home pose, and the failure statuses (unreachable, non-finite, singular).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <iostream>
#include <limits>

#include "delta/model/kinematics.hpp"
#include "delta/model/trajectory.hpp"
#include "model_test_util.hpp"

namespace dm = delta::model;
using dm::Code;
using dm::KinData;
using dm::Vec3;
namespace dt = delta::model::testing;

namespace {

const dm::Params& params() {
  static const dm::Params P = dm::default_params();
  return P;
}

// Crank angles at p; asserts the pose is reachable.
Vec3 ik_q(const Vec3& p) {
  KinData kd;
  const dm::Status st = dm::inverse_kinematics(params(), p, kd);
  EXPECT_TRUE(st.ok()) << "p = " << p.transpose();
  return kd.q;
}

}  // namespace

TEST(ModelKinematics, ConstraintResidualAndRoundTripOverWorkspaceGrid) {
  const auto& P = params();
  const double lb = P.raw.geometry.l_b;
  int reachable = 0, singular = 0, unreachable = 0;
  double max_f = 0.0, max_fk = 0.0, max_rod = 0.0;
  for (const Vec3& p : dt::workspace_grid()) {
    KinData kd;
    const dm::Status st = dm::inverse_kinematics(P, p, kd);
    if (st.code == Code::Unreachable) {
      ++unreachable;
      continue;
    }
    if (st.code == Code::Singular) {
      ++singular;
      continue;
    }
    ASSERT_TRUE(st.ok());
    ++reachable;
    for (int i = 0; i < 3; ++i) {
      max_f = std::max(max_f, std::fabs(dm::constraint(P, p, kd.q[i], i)));
      max_rod = std::max(max_rod, std::fabs(kd.D.col(i).norm() - lb));
      EXPECT_NEAR(kd.sq[i], std::sin(kd.q[i]), 1e-15);
      EXPECT_NEAR(kd.cq[i], std::cos(kd.q[i]), 1e-15);
    }
    Vec3 pf;
    ASSERT_TRUE(dm::forward_kinematics(P, kd.q, pf).ok()) << p.transpose();
    max_fk = std::max(max_fk, (pf - p).norm());
  }
  std::cout << "grid: " << reachable << " reachable, " << singular << " singular, " << unreachable
            << " unreachable; max |f_i| = " << max_f << " m^2, max |FK(IK(p)) - p| = " << max_fk
            << " m, max ||d_i| - l_b| = " << max_rod << " m\n";
  EXPECT_GT(reachable, 50000);  // the grid covers the useful workspace, not its corner
  EXPECT_LE(max_f, 1e-12);
  EXPECT_LE(max_fk, 1e-12);
  EXPECT_LE(max_rod, 1e-12);
}

TEST(ModelKinematics, HomePoseIsKneeOut) {
  KinData kd;
  ASSERT_TRUE(dm::inverse_kinematics(params(), Vec3(0.0, 0.0, -0.7556), kd).ok());
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(kd.q[i], 0.0640, 5e-5);  // the errata's figure, 3 significant digits
    EXPECT_NEAR(kd.q[i], kd.q[0], 1e-14);  // symmetric
    // Knee out: the crank tip B is further from the robot axis than the drive axis A.
    EXPECT_GT(params().raw.geometry.l_a * kd.cq[i], 0.0);
  }
  // The other root of A cos q + B sin q = C (the knee-in branch) also satisfies (1): the
  // library must pick the one whose knee points outwards, i.e. the larger cos q here.
  const auto& P = params();
  const double la = P.raw.geometry.l_a, lb = P.raw.geometry.l_b;
  const double X = -P.r, Z = -0.7556;
  const double A = -2 * la * X, B = 2 * la * Z, C = lb * lb - la * la - X * X - Z * Z;
  const double base = std::atan2(B, A), half = std::acos(C / std::hypot(A, B));
  const double q_in = base - half, q_out = base + half;
  EXPECT_NEAR(std::remainder(kd.q[0] - q_out, 2 * M_PI), 0.0, 1e-14);
  EXPECT_GT(std::cos(q_out), std::cos(q_in));
}

TEST(ModelKinematics, InverseOfForwardAtRandomJointAngles) {
  const auto& P = params();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uq(-0.6, 1.2);
  int used = 0;
  for (int n = 0; n < 20000; ++n) {
    const Vec3 q(uq(rng), uq(rng), uq(rng));
    Vec3 p;
    if (!dm::forward_kinematics(P, q, p).ok()) continue;
    KinData kd;
    if (!dm::inverse_kinematics(P, p, kd).ok()) continue;
    // FK has two assembly modes and IK two branches: compare where both are the ones the
    // library documents (platform below, knee out), i.e. where the round trip closes.
    Vec3 p2;
    ASSERT_TRUE(dm::forward_kinematics(P, kd.q, p2).ok());
    EXPECT_LE((p2 - p).norm(), 1e-12);
    if ((kd.q - q).norm() < 1e-6) {
      ++used;
      EXPECT_LE((kd.q - q).cwiseAbs().maxCoeff(), 1e-11) << q.transpose();
    }
  }
  EXPECT_GT(used, 5000);
}

TEST(ModelKinematics, CrankAngleIsAtan2OfItsSineAndCosine) {
  // The IK evaluates q = atan2(sin q, cos q) by its own half-angle arctangent up to
  // |q| < 113 deg and by atan2 beyond: both must agree with atan2 to an ulp or two.
  const auto& P = params();
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> ux(-1.6, 1.6), uz(-2.0, 0.6);
  int ok = 0, steep = 0;
  double worst = 0.0;
  for (int n = 0; n < 200000; ++n) {
    const Vec3 p(ux(rng), ux(rng), uz(rng));
    KinData kd;
    if (!dm::inverse_kinematics(P, p, kd).ok()) continue;
    ++ok;
    for (int i = 0; i < 3; ++i) {
      const double ref = std::atan2(kd.sq[i], kd.cq[i]);
      worst = std::max(worst, std::fabs(kd.q[i] - ref) / std::max(1.0, std::fabs(ref)));
      steep += (kd.cq[i] <= -0.4) ? 1 : 0;
    }
  }
  std::cout << ok << " poses, " << steep << " cranks beyond 113 deg; max |q - atan2| = " << worst << "\n";
  EXPECT_LE(worst, 4.5e-16);  // 2 ulp of 1
  EXPECT_GT(steep, 100);
}

TEST(ModelKinematics, JacobianMatchesFiniteDifferencesOfInverseKinematics) {
  // Five-point differences of the IK with steps h and 2h. Their truncation error scales as
  // h^4, so |J_fd(2h) - J_fd(h)| / 15 estimates the error of J_fd(h); near the workspace
  // boundary the higher derivatives of q(p) grow and so does that estimate. Roundoff of
  // the stencil: ~ eps |q| / h ~ 2e-12 rad/m.
  const auto& P = params();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ux(-0.45, 0.45), uz(-1.15, -0.35);
  int checked = 0, deep_inside = 0;
  double worst_wc = 0.0, worst_ratio = 0.0;
  auto jfd = [&](const Vec3& p, double h) {
    dm::Mat3 Jn;
    for (int k = 0; k < 3; ++k) {
      auto qk = [&](double s) {
        Vec3 pp = p;
        pp[k] += s;
        return ik_q(pp);
      };
      Jn.col(k) = dt::d1_5pt(qk, 0.0, h);
    }
    return Jn;
  };
  while (checked < 5000) {
    const Vec3 p(ux(rng), ux(rng), uz(rng));
    KinData kd;
    if (!dm::inverse_kinematics(P, p, kd).ok()) continue;
    // stay 4h = 4e-4 m inside the workspace so that every stencil point is reachable
    double margin = 1.0;  // distance of l_b from the chains' reach limits [m]
    for (int i = 0; i < 3; ++i) {
      const auto d = dt::chain_distance_range(P, p, i);
      margin = std::min({margin, P.raw.geometry.l_b - d[0], d[1] - P.raw.geometry.l_b});
    }
    if (margin < 1e-3) continue;
    const double h = 1e-4;
    const dm::Mat3 J1 = jfd(p, h), J2 = jfd(p, 2 * h);
    const double scale = kd.J.cwiseAbs().maxCoeff();
    const double err = (J1 - kd.J).cwiseAbs().maxCoeff();
    const double est = (J2 - J1).cwiseAbs().maxCoeff() / 15.0;
    const double bound = 2.0 * est + 1e-10 * scale;
    EXPECT_LE(err, bound) << "p = " << p.transpose();
    worst_ratio = std::max(worst_ratio, err / bound);
    if (margin >= 0.05) {
      ++deep_inside;
      worst_wc = std::max(worst_wc, err / scale);
    }
    ++checked;
  }
  std::cout << "J vs five-point FD at " << checked << " poses: worst err / bound " << worst_ratio
            << "; at the " << deep_inside << " >= 0.05 m inside: max relative error "
            << worst_wc << "\n";
  EXPECT_GT(deep_inside, 1000);
  EXPECT_LE(worst_wc, 1e-9);
}

TEST(ModelKinematics, PlatformVelocityInvertsTheJacobian) {
  const auto& P = params();
  KinData kd;
  ASSERT_TRUE(dm::inverse_kinematics(P, Vec3(0.12, -0.2, -0.9), kd).ok());
  const Vec3 pd(0.7, -1.1, 0.4);
  const Vec3 qd = kd.J * pd;
  EXPECT_LE((dm::platform_velocity(kd, qd) - pd).norm(), 1e-14);
  // The Jacobian of the forward kinematics is its inverse (numerically).
  dm::Mat3 Jf;
  for (int k = 0; k < 3; ++k) {
    auto pk = [&](double s) {
      Vec3 q = kd.q;
      q[k] += s;
      Vec3 p = Vec3::Zero();
      EXPECT_TRUE(dm::forward_kinematics(P, q, p).ok());
      return p;
    };
    Jf.col(k) = dt::d1_5pt(pk, 0.0, 1e-4);
  }
  EXPECT_LE((Jf * kd.J - dm::Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-10);
  // The condition number is that of the singular values.
  Eigen::JacobiSVD<dm::Mat3> svd(kd.J);
  const Vec3 sv = svd.singularValues();
  EXPECT_NEAR(dm::condition_number(kd.J), sv[0] / sv[2], 1e-12 * sv[0] / sv[2]);
}

namespace {

// qd, qdd of the library against five-point differences in time of q(t) = IK(p(t)).
// Truncation of the stencils ~ h^4/30 q^(5) and h^4/90 q^(6): with h = 1e-4 s and
// |q^(n)| <~ 30^n rad/s^n (5 Hz, the trajectory's highest frequency, times the
// kinematic nonlinearity) below 1e-9 rad/s and 1e-8 rad/s^2; the second-difference
// roundoff eps |q| / h^2 ~ 2e-8 rad/s^2 dominates. Tolerances relative to the peaks.
template <class Traj>
void check_derivatives_along(const Traj& traj, double t0, double t1, int samples,
                             const char* name) {
  const auto& P = params();
  const double h = 1e-4;
  double max_qd = 0.0, max_qdd = 0.0, err_qd = 0.0, err_qdd = 0.0;
  for (int n = 0; n < samples; ++n) {
    const double t = t0 + (t1 - t0) * (n + 0.5) / samples;
    const dm::CartesianSample s = traj(t);
    KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok()) << name << " t=" << t;
    ASSERT_TRUE(dm::differential_kinematics(P, s.pd, s.pdd, kd).ok());
    auto q_of_t = [&](double tt) { return ik_q(traj(tt).p); };
    const Vec3 qd_fd = dt::d1_5pt(q_of_t, t, h);
    const Vec3 qdd_fd = dt::d2_5pt(q_of_t, t, h);
    max_qd = std::max(max_qd, kd.qd.cwiseAbs().maxCoeff());
    max_qdd = std::max(max_qdd, kd.qdd.cwiseAbs().maxCoeff());
    err_qd = std::max(err_qd, (kd.qd - qd_fd).cwiseAbs().maxCoeff());
    err_qdd = std::max(err_qdd, (kd.qdd - qdd_fd).cwiseAbs().maxCoeff());
    EXPECT_LE((kd.qd - kd.J * s.pd).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + max_qd));
  }
  std::cout << name << ": peak |qd| " << max_qd << " rad/s, |qd - fd| " << err_qd
            << "; peak |qdd| " << max_qdd << " rad/s^2, |qdd - fd| " << err_qdd << "\n";
  EXPECT_LE(err_qd, 1e-9 * max_qd);
  EXPECT_LE(err_qdd, 1e-7 * max_qdd);
}

}  // namespace

TEST(ModelKinematics, VelocityAndAccelerationAlongTestTrajectory) {
  check_derivatives_along(dm::test_trajectory, 0.0, dm::kTestTrajectoryDuration, 2000,
                          "test trajectory (50)-(52)");
}

TEST(ModelKinematics, VelocityAndAccelerationAlongRandomSmoothTrajectory) {
  const dt::RandomSmoothTrajectory traj(2024);
  check_derivatives_along(traj, 0.0, 5.0, 1000, "random smooth trajectory");
}

TEST(ModelKinematics, UnreachablePosesNameTheFirstChainThatCannotReach) {
  const auto& P = params();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> ux(-1.6, 1.6), uz(-2.0, 0.6);
  int unreachable = 0, per_chain[3] = {0, 0, 0};
  for (int n = 0; n < 200000; ++n) {
    const Vec3 p(ux(rng), ux(rng), uz(rng));
    int expected = -1;
    for (int i = 0; i < 3 && expected < 0; ++i)
      if (!dt::chain_reachable(P, p, i)) expected = i;
    KinData kd;
    const dm::Status st = dm::inverse_kinematics(P, p, kd);
    ASSERT_TRUE(kd.q.allFinite()) << p.transpose();
    if (expected >= 0) {
      ++unreachable;
      ASSERT_EQ(st.code, Code::Unreachable) << p.transpose();
      ASSERT_EQ(st.chain, expected) << p.transpose();
      // exactly one chain out of reach: the status must still name it
      int out = 0;
      for (int i = 0; i < 3; ++i) out += dt::chain_reachable(P, p, i) ? 0 : 1;
      if (out == 1) ++per_chain[expected];
    } else {
      ASSERT_TRUE(st.ok() || st.code == Code::Singular) << p.transpose();
      if (st.ok()) {
        ASSERT_TRUE(kd.q.allFinite() && kd.J.allFinite());
      }
    }
  }
  EXPECT_GT(unreachable, 10000);
  for (int i = 0; i < 3; ++i) EXPECT_GT(per_chain[i], 100) << "chain " << i;
  // A far pose along -u_0 is out of reach of chain 0 only... or of all: chain 0 first.
  KinData kd;
  const dm::Status st = dm::inverse_kinematics(P, Vec3(0.0, 0.0, -3.0), kd);
  EXPECT_EQ(st.code, Code::Unreachable);
  EXPECT_EQ(st.chain, 0);
}

TEST(ModelKinematics, NonFiniteInputs) {
  const auto& P = params();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  KinData kd;
  for (int k = 0; k < 3; ++k) {
    for (double bad : {nan, inf, -inf}) {
      Vec3 p(0.0, 0.0, -0.8);
      p[k] = bad;
      EXPECT_EQ(dm::inverse_kinematics(P, p, kd).code, Code::NonFinite);
      Vec3 q(0.1, 0.1, 0.1);
      q[k] = bad;
      Vec3 pf;
      EXPECT_EQ(dm::forward_kinematics(P, q, pf).code, Code::NonFinite);
      ASSERT_TRUE(dm::inverse_kinematics(P, Vec3(0.0, 0.0, -0.8), kd).ok());
      Vec3 v = Vec3::Zero();
      v[k] = bad;
      EXPECT_EQ(dm::differential_kinematics(P, v, Vec3::Zero(), kd).code, Code::NonFinite);
      EXPECT_EQ(dm::differential_kinematics(P, Vec3::Zero(), v, kd).code, Code::NonFinite);
    }
  }
}

TEST(ModelKinematics, NearTheWorkspaceBoundaryIsSingularNotNaN) {
  // Bisect along rays from a reachable pose to an unreachable one. Where the rod becomes
  // tangent to the crank circle, df_i/dq_i -> 0: the last poses before "unreachable" must be
  // reported singular (with the chain), never as Ok with huge Jacobians or as NaN.
  const auto& P = params();
  const Vec3 inside(0.0, 0.0, -0.8);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd;
  int rays = 0;
  for (int n = 0; n < 200; ++n) {
    Vec3 dir(nd(rng), nd(rng), nd(rng));
    dir.normalize();
    double lo = 0.0, hi = 3.0;
    KinData kd;
    if (dm::inverse_kinematics(P, inside + hi * dir, kd).code != Code::Unreachable) continue;
    for (int it = 0; it < 200 && hi - lo > 0.0; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (mid <= lo || mid >= hi) break;
      if (dm::inverse_kinematics(P, inside + mid * dir, kd).code == Code::Unreachable)
        hi = mid;
      else
        lo = mid;
    }
    const dm::Status st = dm::inverse_kinematics(P, inside + lo * dir, kd);
    ASSERT_EQ(st.code, Code::Singular) << "ray " << dir.transpose() << " at " << lo;
    ASSERT_GE(st.chain, 0);
    ASSERT_LE(st.chain, 2);
    ++rays;
    // The chain named is the one whose rod is (numerically) tangent to its crank circle.
    const auto d = dt::chain_distance_range(P, inside + lo * dir, st.chain);
    const double lb = P.raw.geometry.l_b;
    ASSERT_LT(std::min(std::fabs(d[0] - lb), std::fabs(d[1] - lb)), 1e-9);
  }
  EXPECT_GT(rays, 150);
}
