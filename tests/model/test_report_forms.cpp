// The library against the report's own forms (tests/model/report_forms.hpp): the
// geometric inverse kinematics (11)-(14) with the corrected (12), the Jacobian elements
// (21)-(23) with (24)-(26), the velocity and acceleration formulas (15), (16) and the
// constraint gradients (55)-(58). And the printed (12), to show that it is wrong.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "delta/model/kinematics.hpp"
#include "delta/model/trajectory.hpp"
#include "model_test_util.hpp"
#include "report_forms.hpp"

namespace dm = delta::model;
namespace rf = delta::model::report;
namespace dt = delta::model::testing;
using dm::KinData;
using dm::Vec3;

namespace {

const dm::Params& params() {
  static const dm::Params P = dm::default_params();
  return P;
}

// Distance of l_b from chain i's reach limits [m]: the report's acos in (13) and the
// 1/sin(beta) in (21)-(23) lose digits as it goes to zero (beta -> 0 or pi).
double margin(const Vec3& p) {
  double m = 1.0;
  for (int i = 0; i < 3; ++i) {
    const auto d = dt::chain_distance_range(params(), p, i);
    m = std::min({m, params().raw.geometry.l_b - d[0], d[1] - params().raw.geometry.l_b});
  }
  return m;
}

// |C'_x| of the chains: (13) and (21)-(23) divide by it (the platform joint right below
// the drive axis). The corrected forms are continuous there, the printed ones are not.
double min_abs_Cx(const Vec3& p) {
  double m = 1e9;
  for (int i = 0; i < 3; ++i) m = std::min(m, std::fabs(rf::ik_chain(params(), p, i).Cx));
  return m;
}

}  // namespace

TEST(ModelReportForms, InverseKinematicsElevenToFourteenOverGrid) {
  const auto& P = params();
  int n = 0;
  double worst = 0.0;
  for (const Vec3& p : dt::workspace_grid()) {
    KinData kd;
    if (!dm::inverse_kinematics(P, p, kd).ok()) continue;
    if (margin(p) < 1e-3 || min_abs_Cx(p) < 1e-3) continue;
    for (int i = 0; i < 3; ++i) {
      const rf::ChainIK k = rf::ik_chain(P, p, i);
      worst = std::max(worst, std::fabs(std::remainder(k.q - kd.q[i], 2 * M_PI)));
    }
    ++n;
  }
  std::cout << "(11)-(14) vs library at " << n << " grid poses: max |dq| = " << worst << " rad\n";
  EXPECT_GT(n, 50000);
  EXPECT_LE(worst, 1e-12);
}

TEST(ModelReportForms, PrintedGammaIsWrong) {
  // The printed final form of (12), arctan((r_b - x')/z'), along the test trajectory.
  const auto& P = params();
  double worst_q = 0.0, worst_fixed = 0.0, worst_f = 0.0, worst_gamma = 0.0;
  for (int n = 0; n <= 10000; ++n) {
    const dm::CartesianSample s = dm::test_trajectory(n * 1e-3);
    KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
    for (int i = 0; i < 3; ++i) {
      const rf::ChainIK printed = rf::ik_chain(P, s.p, i, rf::Text::Printed);
      const rf::ChainIK fixed = rf::ik_chain(P, s.p, i, rf::Text::Corrected);
      worst_gamma = std::max(worst_gamma, std::fabs(printed.gamma - fixed.gamma));
      worst_q = std::max(worst_q, std::fabs(printed.q - kd.q[i]));
      worst_fixed = std::max(worst_fixed, std::fabs(fixed.q - kd.q[i]));
      worst_f = std::max(worst_f, std::fabs(dm::constraint(P, s.p, printed.q, i)));
    }
  }
  std::cout << "test trajectory: printed (12) gives gamma off by up to " << worst_gamma
            << " rad and q off by up to " << worst_q
            << " rad (constraint residual up to " << worst_f << " m^2); corrected: " << worst_fixed
            << " rad\n";
  EXPECT_GT(worst_gamma, 0.05);
  EXPECT_GT(worst_q, 0.05);  // grossly wrong: it violates the constraint (1)
  EXPECT_GT(worst_f, 1e-3);
  EXPECT_LE(worst_fixed, 1e-12);
}

TEST(ModelReportForms, JacobianElementsTwentyOneToTwentySix) {
  const auto& P = params();
  int n = 0;
  double worst = 0.0;
  for (const Vec3& p : dt::workspace_grid()) {
    KinData kd;
    if (!dm::inverse_kinematics(P, p, kd).ok()) continue;
    if (margin(p) < 1e-2 || min_abs_Cx(p) < 1e-3) continue;
    for (int i = 0; i < 3; ++i) {
      const Eigen::RowVector3d row = rf::jacobian_row(P, p, i);
      worst = std::max(worst, (row - kd.J.row(i)).cwiseAbs().maxCoeff() /
                                  kd.J.row(i).cwiseAbs().maxCoeff());
    }
    ++n;
  }
  std::cout << "(21)-(26) vs library J at " << n << " grid poses: max relative error " << worst
            << "\n";
  EXPECT_GT(n, 50000);
  // The errata found 5e-11 against a numerical Jacobian; against the library's closed
  // form only the roundoff of (21)-(23) remains (their 1/sin(beta), 1/C'_x factors).
  EXPECT_LE(worst, 1e-12);
}

TEST(ModelReportForms, JacobianAlongTestTrajectory) {
  const auto& P = params();
  double worst = 0.0;
  for (int n = 0; n <= 10000; ++n) {
    const dm::CartesianSample s = dm::test_trajectory(n * 1e-3);
    KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
    if (min_abs_Cx(s.p) < 1e-3) continue;
    for (int i = 0; i < 3; ++i)
      worst = std::max(worst, (rf::jacobian_row(P, s.p, i) - kd.J.row(i)).norm() / kd.J.row(i).norm());
  }
  std::cout << "(21)-(26) vs library J on the test trajectory: max relative error " << worst << "\n";
  EXPECT_LE(worst, 1e-12);
}

TEST(ModelReportForms, VelocityAndAccelerationFifteenSixteen) {
  const auto& P = params();
  double worst_qd = 0.0, worst_qdd = 0.0;
  for (int n = 0; n <= 10000; ++n) {
    const dm::CartesianSample s = dm::test_trajectory(n * 1e-3);
    KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
    ASSERT_TRUE(dm::differential_kinematics(P, s.pd, s.pdd, kd).ok());
    for (int i = 0; i < 3; ++i) {
      const auto r = rf::qd_qdd(P, s.p, s.pd, s.pdd, kd.q[i], i);
      worst_qd = std::max(worst_qd, std::fabs(r[0] - kd.qd[i]) / (1.0 + std::fabs(kd.qd[i])));
      worst_qdd = std::max(worst_qdd, std::fabs(r[1] - kd.qdd[i]) / (1.0 + std::fabs(kd.qdd[i])));
    }
  }
  std::cout << "(15), (16) vs library on the test trajectory: " << worst_qd << ", " << worst_qdd
            << " (relative)\n";
  EXPECT_LE(worst_qd, 1e-13);
  EXPECT_LE(worst_qdd, 1e-12);
}

TEST(ModelReportForms, ConstraintGradientsFiftyFiveToFiftyEight) {
  const auto& P = params();
  const double la = P.raw.geometry.l_a, r = P.r;
  for (const Vec3& p : {Vec3(0, 0, -0.7556), Vec3(0.2, -0.1, -0.9), Vec3(-0.25, 0.2, -0.6)}) {
    KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, p, kd).ok());
    for (int i = 0; i < 3; ++i) {
      const double s = std::sin(kd.q[i]), c = std::cos(kd.q[i]);
      const double ct = P.cos_theta[i], st = P.sin_theta[i];
      const Vec3 grad(2 * p.x() - 2 * r * ct - 2 * la * c * ct, 2 * p.y() - 2 * r * st - 2 * la * c * st,
                      2 * p.z() + 2 * la * s);
      const double fq = 2 * la * p.z() * c + 2 * la * p.y() * s * st + 2 * la * p.x() * s * ct -
                        2 * la * r * s;
      EXPECT_LE((grad - 2.0 * kd.D.col(i)).norm(), 1e-14);
      EXPECT_NEAR(fq, kd.fq[i], 1e-14);
    }
  }
}
