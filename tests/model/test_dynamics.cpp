// Inverse dynamics of the model against: the corrected Annex B equations written out
// literally (tests/model/report_forms.hpp), the principle of virtual work over the same
// point masses with numerical Jacobians (no closed form from the report), the power
// balance, its own joint-space form, payload linearity and the reduction levels.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>

#include "delta/model/dynamics.hpp"
#include "delta/model/trajectory.hpp"
#include "model_test_util.hpp"
#include "report_forms.hpp"

namespace dm = delta::model;
namespace rf = delta::model::report;
namespace dt = delta::model::testing;
using dm::KinData;
using dm::Mat3;
using dm::Reduction;
using dm::Vec3;
using dm::Vec4;

namespace {

const dm::Params& params() {
  static const dm::Params P = dm::default_params();
  return P;
}

using Trajectory = std::function<dm::CartesianSample(double)>;

struct Named {
  const char* name;
  Trajectory traj;
  double t1;
};

std::vector<Named> trajectories() {
  return {{"test trajectory", dm::test_trajectory, dm::kTestTrajectoryDuration},
          {"random smooth trajectory", dt::RandomSmoothTrajectory(99), 5.0}};
}

constexpr Reduction kLevels[] = {Reduction::Full, Reduction::NoShaft, Reduction::NoRodMass,
                                 Reduction::NoShaftNoRod};

KinData kin(const dm::Params& P, const dm::CartesianSample& s) {
  KinData kd;
  EXPECT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
  EXPECT_TRUE(dm::differential_kinematics(P, s.pd, s.pdd, kd).ok());
  return kd;
}

Vec3 tau3(const dm::Params& P, Reduction red, double payload, const KinData& kd) {
  Vec4 tau;
  EXPECT_TRUE(dm::inverse_dynamics(P, dm::mass_model(P, red, payload, kd.p), kd, 0.0, 0.0, tau).ok());
  return tau.head<3>();
}

rf::Masses report_masses(const dm::Params& P, Reduction red, double payload, const Vec3& p) {
  rf::Masses m = rf::masses(P, payload, p, rf::Text::Corrected);
  if (red == Reduction::NoShaft || red == Reduction::NoShaftNoRod) m.m_T1 = m.m_T2 = 0.0;
  if (red == Reduction::NoRodMass || red == Reduction::NoShaftNoRod) m.m_BC1 = 0.0;
  return m;
}

}  // namespace

TEST(ModelDynamics, DerivedMasses) {
  const auto& P = params();
  // Annex D's m_BC2 = 0.033299 kg and the errata's m_BC1 = 0.076356 kg; l_b = 0.8899 m is
  // given to 0.05 mm, so m_BC2 = 4 Theta_BC / l_b^2 is known to 2 * 0.05e-3 / 0.8899 = 1.1e-4
  // relative (3.7e-6 kg), m_BC1 = 2 m_BC - 2 m_BC2 to twice that.
  EXPECT_NEAR(P.m_BC2, 0.033299, 3.7e-6);  // eq. (27)
  EXPECT_NEAR(P.m_BC1, 0.076356, 7.4e-6);  // errata 2: 2 m_BC - 2 m_BC2, not 0.10965
  EXPECT_NEAR(P.m_BC2, 4.0 * P.raw.inertia.Theta_BC / std::pow(P.raw.geometry.l_b, 2), 1e-17);
  EXPECT_NEAR(P.m_BC1 + 2 * P.m_BC2, 2 * P.raw.inertia.m_BC, 1e-15);  // mass per chain
  const dm::ShaftMasses s = dm::shaft_masses(P, Vec3(0.0, 0.0, -0.7556));
  EXPECT_NEAR(s.m_T2, 2 * 0.020445 / std::pow(0.7556 - 0.030, 2), 1e-15);
  EXPECT_NEAR(s.m_T1 + 2 * s.m_T2, P.raw.inertia.m_T, 1e-15);
}

TEST(ModelDynamics, CorrectedAnnexBEquationsMatchTheLibrary) {
  const auto& P = params();
  for (const auto& tr : trajectories()) {
    for (Reduction red : kLevels) {
      for (double payload : {0.0, 0.5}) {
        double worst = 0.0, peak = 0.0;
        for (int n = 0; n <= 4000; ++n) {
          const dm::CartesianSample s = tr.traj(tr.t1 * n / 4000.0);
          const KinData kd = kin(P, s);
          const Vec3 lib = tau3(P, red, payload, kd);
          const Vec3 lit = rf::torques(P, report_masses(P, red, payload, s.p), s.p, s.pdd, kd.q,
                                       kd.qd, kd.qdd, rf::Text::Corrected);
          worst = std::max(worst, (lib - lit).cwiseAbs().maxCoeff());
          peak = std::max(peak, lib.cwiseAbs().maxCoeff());
        }
        EXPECT_LE(worst, 1e-12 * peak) << tr.name << " level " << static_cast<int>(red)
                                       << " payload " << payload;
        if (red == Reduction::Full && payload == 0.0)
          std::cout << tr.name << ": |tau - tau_(59)-(62)| <= " << worst << " N m (peak " << peak
                    << " N m)\n";
      }
    }
  }
}

TEST(ModelDynamics, PrintedAnnexBEquationsAreWrong) {
  // As printed (with Annex D's m_BC1), on the test trajectory: the report's error measure
  // E(t) = sum_i |tau_i - tau_i,printed| / max(tau).
  const auto& P = params();
  double peak = 0.0, worst_sum = 0.0;
  for (int n = 0; n <= 10000; ++n) {
    const dm::CartesianSample s = dm::test_trajectory(n * 1e-3);
    const KinData kd = kin(P, s);
    const Vec3 lib = tau3(P, Reduction::Full, 0.0, kd);
    const Vec3 printed = rf::torques(P, rf::masses(P, 0.0, s.p, rf::Text::Printed), s.p, s.pdd,
                                     kd.q, kd.qd, kd.qdd, rf::Text::Printed);
    peak = std::max(peak, lib.cwiseAbs().maxCoeff());
    worst_sum = std::max(worst_sum, (lib - printed).cwiseAbs().sum());
  }
  std::cout << "printed Annex B on the test trajectory: max E = " << worst_sum / peak << "\n";
  EXPECT_GT(worst_sum / peak, 0.10);
}

namespace {

// Principle of virtual work over the equivalent point masses, all derivatives numerical:
//   tau_j = sum_k m_k (a_k + g z) . dr_k/dq_j + Theta_AB qdd_j,
// positions r_k(q) from the forward kinematics, dr_k/dq_j by five-point differences in q
// (h = 1e-5 rad: roundoff ~ eps / h = 2e-11), a_k and qdd by five-point second differences
// in time of r_k(q(t)) (h = 1e-4 s: roundoff ~ eps |r| / h^2 = 2e-8 m/s^2, truncation
// ~ h^4 r^(6) / 90 < 1e-9 m/s^2). m_T2 is frozen at the pose, as in the model.
Vec3 virtual_work_torques(const dm::Params& P, const dm::MassModel& m, const Trajectory& traj,
                          double t) {
  const auto& g = P.raw.geometry;
  const Vec3 ez = Vec3::UnitZ();
  struct Masses {
    Vec3 plat, shaft_mid, rod_mid[3], crank_tip[3], crank_com[3];
  };
  auto u = [&](int i) { return Vec3(P.cos_theta[i], P.sin_theta[i], 0.0); };
  auto positions = [&](const Vec3& q) {
    Vec3 p = Vec3::Zero();
    EXPECT_TRUE(dm::forward_kinematics(P, q, p).ok());
    Masses r;
    r.plat = p;
    r.shaft_mid = 0.5 * (p + g.l_TP * ez + g.l_TO * ez);
    for (int i = 0; i < 3; ++i) {
      const Vec3 B = (g.r_a + g.l_a * std::cos(q[i])) * u(i) - g.l_a * std::sin(q[i]) * ez;
      r.crank_tip[i] = B;
      r.rod_mid[i] = 0.5 * (B + p + g.r_b * u(i));
      r.crank_com[i] = (g.r_a + m.l_AB * std::cos(q[i])) * u(i) - m.l_AB * std::sin(q[i]) * ez;
    }
    return r;
  };
  auto q_of_t = [&](double tt) {
    KinData kd;
    EXPECT_TRUE(dm::inverse_kinematics(P, traj(tt).p, kd).ok());
    return Vec3(kd.q);
  };
  const double ht = 1e-4, hq = 1e-5;
  const Vec3 q = q_of_t(t);
  const Vec3 qdd = dt::d2_5pt(q_of_t, t, ht);
  // accelerations of every point
  auto acc = [&](const std::function<Vec3(const Masses&)>& pick) {
    return dt::d2_5pt([&](double tt) { return pick(positions(q_of_t(tt))); }, t, ht);
  };
  auto jac = [&](const std::function<Vec3(const Masses&)>& pick, int j) {
    return dt::d1_5pt(
        [&](double s) {
          Vec3 qq = q;
          qq[j] += s;
          return pick(positions(qq));
        },
        0.0, hq);
  };
  // the platform carries m_plat + 3 m_BC2 (the rods' lower ends) + m_T2 (the shaft's end)
  const double grav = P.raw.gravity;
  std::vector<std::pair<double, std::function<Vec3(const Masses&)>>> points = {
      {m.m_plat + 3 * m.m_BC2 + m.m_T2, [](const Masses& r) { return r.plat; }},
      {m.m_T1, [](const Masses& r) { return r.shaft_mid; }}};
  for (int i = 0; i < 3; ++i) {
    points.push_back({m.m_BC1, [i](const Masses& r) { return r.rod_mid[i]; }});
    points.push_back({m.m_BC2, [i](const Masses& r) { return r.crank_tip[i]; }});
  }
  Vec3 tau = m.Theta_AB * qdd;
  for (const auto& [mass, pick] : points) {
    if (mass == 0.0) continue;
    const Vec3 a = acc(pick) + grav * ez;
    for (int j = 0; j < 3; ++j) tau[j] += mass * a.dot(jac(pick, j));
  }
  for (int i = 0; i < 3; ++i) {  // the crank's m_AB: gravity only
    auto pick = [i](const Masses& r) { return r.crank_com[i]; };
    for (int j = 0; j < 3; ++j) tau[j] += m.m_AB * grav * ez.dot(jac(pick, j));
  }
  return tau;
}

}  // namespace

TEST(ModelDynamics, PrincipleOfVirtualWorkWithNumericalJacobians) {
  const auto& P = params();
  for (const auto& tr : trajectories()) {
    for (Reduction red : kLevels) {
      for (double payload : {0.0, 0.5}) {
        double worst = 0.0, peak = 0.0;
        for (int n = 0; n < 60; ++n) {
          const double t = tr.t1 * (n + 0.5) / 60.0;
          const dm::CartesianSample s = tr.traj(t);
          const KinData kd = kin(P, s);
          const dm::MassModel m = dm::mass_model(P, red, payload, s.p);
          const Vec3 lib = tau3(P, red, payload, kd);
          const Vec3 vw = virtual_work_torques(P, m, tr.traj, t);
          worst = std::max(worst, (lib - vw).cwiseAbs().maxCoeff());
          peak = std::max(peak, lib.cwiseAbs().maxCoeff());
        }
        if (payload == 0.0)
          std::cout << tr.name << ", level " << static_cast<int>(red)
                    << ": |tau - tau_virtual_work| <= " << worst << " N m (peak " << peak << ")\n";
        EXPECT_LE(worst, 1e-7 * peak) << tr.name << " level " << static_cast<int>(red);
      }
    }
  }
}

namespace {

// Power balance along a trajectory: sum_i tau_i qd_i against dE/dt, with E from
// model::energy differentiated by a five-point stencil (h = 1e-4 s). `frozen` keeps the
// mass model of time t for E(t +- kh) (what the Lagrange derivation assumes); otherwise
// the masses follow the pose. Returns the largest |mismatch - predicted| and fills the
// largest |mismatch| and the peak power.
struct Balance {
  double max_mismatch = 0.0, max_residual = 0.0, peak_power = 0.0;
};

Balance power_balance(const Named& tr, Reduction red, double payload, bool frozen) {
  const auto& P = params();
  const auto& g = P.raw.geometry;
  const double h = 1e-4;
  Balance b;
  for (int n = 0; n < 2000; ++n) {
    const double t = tr.t1 * (n + 0.5) / 2000.0;
    const dm::CartesianSample s = tr.traj(t);
    const KinData kd = kin(P, s);
    const dm::MassModel m = dm::mass_model(P, red, payload, s.p);
    const double power = tau3(P, red, payload, kd).dot(kd.qd);
    auto E = [&](double tt) {
      const dm::CartesianSample ss = tr.traj(tt);
      const KinData k2 = kin(P, ss);
      return dm::energy(P, frozen ? m : dm::mass_model(P, red, payload, ss.p), k2);
    };
    const double dE = dt::d1_5pt(E, t, h);
    // With pose-dependent m_T2 (and m_T1 = m_T - 2 m_T2), dE/dt has the extra term
    // dE/dm_T2 * dm_T2/dt, dE/dm_T2 = |v|^2/2 - |v|^2/4 + g (z + l_TP) - g (z + l_TP + l_TO),
    // that the frozen-mass Lagrange equations do not see.
    double predicted = 0.0;
    if (!frozen && m.m_T2 != 0.0) {
      const Vec3 L = s.p + (g.l_TP - g.l_TO) * Vec3::UnitZ();
      const double mT2_dot = -4.0 * P.raw.inertia.Theta_T * L.dot(s.pd) / std::pow(L.squaredNorm(), 2);
      predicted = -(0.25 * s.pd.squaredNorm() - P.raw.gravity * g.l_TO) * mT2_dot;
    }
    const double mismatch = power - dE;
    b.max_mismatch = std::max(b.max_mismatch, std::fabs(mismatch));
    b.max_residual = std::max(b.max_residual, std::fabs(mismatch - predicted));
    b.peak_power = std::max(b.peak_power, std::fabs(power));
  }
  return b;
}

}  // namespace

TEST(ModelDynamics, PowerBalanceIsExactWithoutTheShaft) {
  // Levels 1 and 3 have no pose-dependent mass: sum tau qd = dE/dt up to the stencil's
  // error (truncation ~ h^4 E^(5) / 30 ~ 1e-9 W, roundoff ~ eps E / h ~ 1e-11 W).
  for (const auto& tr : trajectories()) {
    for (Reduction red : {Reduction::NoShaft, Reduction::NoShaftNoRod}) {
      for (double payload : {0.0, 0.5}) {
        const Balance b = power_balance(tr, red, payload, false);
        if (payload == 0.0)
          std::cout << tr.name << ", level " << static_cast<int>(red) << ": |sum tau qd - dE/dt| <= "
                    << b.max_mismatch << " W (peak power " << b.peak_power << " W)\n";
        EXPECT_LE(b.max_mismatch, 1e-9 * b.peak_power);
      }
    }
  }
}

TEST(ModelDynamics, PowerBalanceWithTheShaftMissesExactlyTheMovingMassTerm) {
  // Levels 0 and 2: the model holds m_T2 constant in the Lagrange derivatives (as the
  // report does), so the balance misses dE/dm_T2 * dm_T2/dt. With the masses frozen at t
  // the balance is exact again; with the masses following the pose, the mismatch is
  // exactly the predicted term, and not negligible.
  for (const auto& tr : trajectories()) {
    for (Reduction red : {Reduction::Full, Reduction::NoRodMass}) {
      const Balance frozen = power_balance(tr, red, 0.0, true);
      const Balance moving = power_balance(tr, red, 0.0, false);
      std::cout << tr.name << ", level " << static_cast<int>(red)
                << ": frozen masses |sum tau qd - dE/dt| <= " << frozen.max_mismatch
                << " W; pose-dependent m_T2: mismatch up to " << moving.max_mismatch
                << " W, of which unexplained " << moving.max_residual << " W (peak power "
                << moving.peak_power << " W)\n";
      EXPECT_LE(frozen.max_mismatch, 1e-9 * frozen.peak_power);
      EXPECT_LE(moving.max_residual, 1e-9 * moving.peak_power);
      EXPECT_GT(moving.max_mismatch, 1e-4 * moving.peak_power);
    }
  }
}

TEST(ModelDynamics, JointSpaceModelIsConsistentSymmetricAndPositiveDefinite) {
  const auto& P = params();
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> ux(-0.3, 0.3), uz(-1.0, -0.5), uv(-3.0, 3.0), ua(-100.0, 100.0);
  int n = 0;
  while (n < 2000) {
    const Vec3 p(ux(rng), ux(rng), uz(rng));
    KinData kd;
    if (!dm::inverse_kinematics(P, p, kd).ok()) continue;
    const Vec3 pd(uv(rng), uv(rng), uv(rng)), pdd(ua(rng), ua(rng), ua(rng));
    ASSERT_TRUE(dm::differential_kinematics(P, pd, pdd, kd).ok());
    const Reduction red = kLevels[n % 4];
    const double payload = (n % 3) * 0.3;
    const dm::MassModel m = dm::mass_model(P, red, payload, p);
    Mat3 M;
    Vec3 h;
    ASSERT_TRUE(dm::joint_space_model(P, m, kd, M, h).ok());
    const Vec3 tau = tau3(P, red, payload, kd);
    const double scale = tau.cwiseAbs().maxCoeff() + (M * kd.qdd).cwiseAbs().maxCoeff() +
                         h.cwiseAbs().maxCoeff();
    EXPECT_LE((M * kd.qdd + h - tau).cwiseAbs().maxCoeff(), 1e-12 * scale)
        << "p " << p.transpose() << " pd " << pd.transpose() << " pdd " << pdd.transpose() << "\nM\n"
        << M << "\nh " << h.transpose() << "\ntau " << tau.transpose() << " level "
        << static_cast<int>(red) << " cond(J) " << dm::condition_number(kd.J) << " qd "
        << kd.qd.transpose() << " qdd " << kd.qdd.transpose();
    EXPECT_LE((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-12 * M.cwiseAbs().maxCoeff());
    Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (M + M.transpose()));
    EXPECT_GT(es.eigenvalues()[0], 0.0);
    // The kinetic energy is qd^T M qd / 2: E(p, pd) - E(p, 0).
    KinData still = kd;
    ASSERT_TRUE(dm::differential_kinematics(P, Vec3::Zero(), Vec3::Zero(), still).ok());
    const double K = dm::energy(P, m, kd) - dm::energy(P, m, still);
    EXPECT_NEAR(0.5 * kd.qd.dot(M * kd.qd), K,
                1e-11 * (std::fabs(K) + std::fabs(dm::energy(P, m, still))));
    ++n;
  }
}

TEST(ModelDynamics, PayloadEntersLinearlyAsAPlatformForce) {
  // tau(payload) - tau(0) = J^-T payload (pdd + g z): the force the platform must exert on
  // the payload, mapped to the cranks by virtual work (tau . dq = F . dp, dq = J dp).
  const auto& P = params();
  for (int n = 0; n <= 500; ++n) {
    const dm::CartesianSample s = dm::test_trajectory(n * 0.02);
    const KinData kd = kin(P, s);
    for (Reduction red : kLevels) {
      const Vec3 t0 = tau3(P, red, 0.0, kd), t1 = tau3(P, red, 0.5, kd), t2 = tau3(P, red, 1.0, kd);
      const double scale = t2.cwiseAbs().maxCoeff();
      EXPECT_LE((t2 - 2.0 * t1 + t0).cwiseAbs().maxCoeff(), 1e-12 * scale);
      const Vec3 F = 0.5 * (s.pdd + P.raw.gravity * Vec3::UnitZ());
      const Vec3 expected = kd.J.transpose().partialPivLu().solve(F);
      EXPECT_LE((t1 - t0 - expected).cwiseAbs().maxCoeff(), 1e-12 * scale);
    }
  }
}

TEST(ModelDynamics, ReductionLevelsDropTheShaftAndTheRodMass) {
  const auto& P = params();
  dm::RawParams no_shaft = P.raw, no_rod = P.raw, neither = P.raw;
  no_shaft.inertia.m_T = no_shaft.inertia.Theta_T = 0.0;
  // m_BC1 = 2 m_BC - 2 m_BC2 = 0 when m_BC = m_BC2 = 4 Theta_BC / l_b^2
  no_rod.inertia.m_BC = 4.0 * P.raw.inertia.Theta_BC / (P.raw.geometry.l_b * P.raw.geometry.l_b);
  neither.inertia = no_shaft.inertia;
  neither.inertia.m_BC = no_rod.inertia.m_BC;
  dm::Params Ps, Pr, Pn;
  dm::ParamError err;
  ASSERT_TRUE(dm::make_params(no_shaft, Ps, err));
  ASSERT_TRUE(dm::make_params(no_rod, Pr, err));
  ASSERT_TRUE(dm::make_params(neither, Pn, err));
  EXPECT_NEAR(Pr.m_BC1, 0.0, 1e-17);
  double d1 = 0.0, d2 = 0.0;
  for (int n = 0; n <= 1000; ++n) {
    const dm::CartesianSample s = dm::test_trajectory(n * 0.01);
    const KinData kd = kin(P, s);
    const Vec3 full = tau3(P, Reduction::Full, 0.2, kd);
    const double scale = full.cwiseAbs().maxCoeff();
    EXPECT_LE((tau3(P, Reduction::NoShaft, 0.2, kd) - tau3(Ps, Reduction::Full, 0.2, kd)).cwiseAbs().maxCoeff(),
              1e-13 * scale);
    EXPECT_LE((tau3(P, Reduction::NoRodMass, 0.2, kd) - tau3(Pr, Reduction::Full, 0.2, kd)).cwiseAbs().maxCoeff(),
              1e-13 * scale);
    EXPECT_LE((tau3(P, Reduction::NoShaftNoRod, 0.2, kd) - tau3(Pn, Reduction::Full, 0.2, kd)).cwiseAbs().maxCoeff(),
              1e-13 * scale);
    d1 = std::max(d1, (tau3(P, Reduction::NoShaft, 0.2, kd) - full).cwiseAbs().maxCoeff());
    d2 = std::max(d2, (tau3(P, Reduction::NoRodMass, 0.2, kd) - full).cwiseAbs().maxCoeff());
    const dm::MassModel m0 = dm::mass_model(P, Reduction::Full, 0.2, s.p);
    const dm::MassModel m1 = dm::mass_model(P, Reduction::NoShaft, 0.2, s.p);
    const dm::MassModel m2 = dm::mass_model(P, Reduction::NoRodMass, 0.2, s.p);
    EXPECT_EQ(m1.m_T1, 0.0);
    EXPECT_EQ(m1.m_T2, 0.0);
    EXPECT_EQ(m1.m_BC1, m0.m_BC1);
    EXPECT_EQ(m2.m_BC1, 0.0);
    EXPECT_EQ(m2.m_T2, m0.m_T2);
    EXPECT_EQ(m2.m_BC2, m0.m_BC2);
    EXPECT_EQ(m2.m_plat, m0.m_plat);
  }
  std::cout << "test trajectory, 0.2 kg: level 1 differs from level 0 by up to " << d1
            << " N m, level 2 by up to " << d2 << " N m\n";
  EXPECT_GT(d1, 0.1);  // the levels are different models
  EXPECT_GT(d2, 0.1);
}

TEST(ModelDynamics, FourthAxisAndNonFiniteInput) {
  const auto& P = params();
  const KinData kd = kin(P, dm::test_trajectory(1.234));
  const dm::MassModel m = dm::mass_model(P, Reduction::Full, 0.0, kd.p);
  Vec4 tau;
  ASSERT_TRUE(dm::inverse_dynamics(P, m, kd, 0.0, 12.5, tau).ok());
  EXPECT_DOUBLE_EQ(tau[3], P.raw.inertia.Theta_Tphi * 12.5);  // (54)
  EXPECT_EQ(dm::inverse_dynamics(P, m, kd, 0.0, std::numeric_limits<double>::quiet_NaN(), tau).code,
            dm::Code::NonFinite);
}
