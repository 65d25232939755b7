// The model linear in its parameters (regressor.hpp): Y theta against the inverse
// dynamics at random states for every reduction level and both shaft models, with
// friction and payload; the rigid shaft's exact power balance; friction's law; the joint
// space kinematics the identification uses.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "delta/model/dynamics.hpp"
#include "delta/model/regressor.hpp"
#include "delta/model/trajectory.hpp"
#include "model_test_util.hpp"

namespace dm = delta::model;
namespace dt = delta::model::testing;
using dm::KinData;
using dm::Reduction;
using dm::Vec3;
using dm::Vec4;

namespace {

constexpr Reduction kLevels[] = {Reduction::Full, Reduction::NoShaft, Reduction::NoRodMass,
                                 Reduction::NoShaftNoRod};
constexpr dm::ShaftModel kShafts[] = {dm::ShaftModel::Equivalent, dm::ShaftModel::Rigid};

/// Robot parameters off the report's, with friction, and the shaft model `shaft`.
dm::Params robot(dm::ShaftModel shaft) {
  dm::RawParams raw;
  raw.inertia.m_P = 0.17;
  raw.inertia.Theta_motor = 0.0031;
  raw.friction.viscous = {0.3, 0.25, 0.35, 0.002};
  raw.friction.coulomb = {1.0, 1.2, 0.9, 0.02};
  raw.friction.smoothing = 0.05;
  raw.shaft = shaft;
  dm::Params P;
  dm::ParamError e;
  EXPECT_TRUE(dm::make_params(raw, P, e)) << e.key << ": " << e.reason;
  return P;
}

struct State {
  KinData kd;
  double phid = 0.0, phidd = 0.0;
};

/// A random reachable state: position in the working volume, speeds up to 3 m/s,
/// accelerations up to 100 m/s^2, the fourth axis up to 20 rad/s and 500 rad/s^2.
State random_state(const dm::Params& P, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (;;) {
    State s;
    const Vec3 p(0.25 * u(rng), 0.25 * u(rng), -0.78 + 0.12 * u(rng));
    const Vec3 pd(3.0 * u(rng), 3.0 * u(rng), 3.0 * u(rng));
    const Vec3 pdd(100.0 * u(rng), 100.0 * u(rng), 100.0 * u(rng));
    if (!dm::inverse_kinematics(P, p, s.kd).ok()) continue;
    if (!dm::differential_kinematics(P, pd, pdd, s.kd).ok()) continue;
    s.phid = 20.0 * u(rng);
    s.phidd = 500.0 * u(rng);
    return s;
  }
}

}  // namespace

TEST(ModelRegressor, ParameterNamesAndVector) {
  const dm::Params P = robot(dm::ShaftModel::Equivalent);
  const dm::ParamVector th = dm::parameter_vector(P, 0.5);
  EXPECT_DOUBLE_EQ(th[dm::kParMP], 0.17 + 0.5);
  EXPECT_DOUBLE_EQ(th[dm::kParThetaAB], P.raw.inertia.m_AB * std::pow(P.raw.inertia.l_AB, 2) + 0.0031);
  EXPECT_DOUBLE_EQ(th[dm::kParMABlAB], P.raw.inertia.m_AB * P.raw.inertia.l_AB);
  EXPECT_DOUBLE_EQ(th[dm::kParViscous + 1], 0.25);
  EXPECT_DOUBLE_EQ(th[dm::kParCoulomb + 3], 0.02);
  EXPECT_STREQ(dm::param_name(dm::kParThetaBC), "Theta_BC");
  EXPECT_STREQ(dm::param_name(dm::kParCoulomb), "c_1");
  EXPECT_STREQ(dm::param_unit(dm::kParViscous + 3), "N m s/rad");
  EXPECT_STREQ(dm::param_name(dm::kParamCount), "?");
}

// The test: Y theta equals the inverse dynamics to 1e-12 relative at random
// states, every level (and both shaft models, with friction and payload).
TEST(ModelRegressor, EqualsTheInverseDynamicsAtRandomStates) {
  std::mt19937_64 rng(20261219);
  double worst = 0.0;
  for (const auto shaft : kShafts) {
    const dm::Params P = robot(shaft);
    for (const Reduction red : kLevels) {
      for (const double payload : {0.0, 0.5}) {
        const dm::ParamVector th = dm::parameter_vector(P, payload);
        for (int n = 0; n < 500; ++n) {
          const State s = random_state(P, rng);
          Vec4 tau;
          ASSERT_TRUE(dm::inverse_dynamics(P, dm::mass_model(P, red, payload, s.kd.p), s.kd, s.phid, s.phidd, tau).ok());
          dm::Regressor Y;
          ASSERT_TRUE(dm::regressor(P, red, s.kd, s.phid, s.phidd, Y).ok());
          const Vec4 y = Y * th;
          const double rel = (y - tau).cwiseAbs().maxCoeff() / tau.cwiseAbs().maxCoeff();
          worst = std::max(worst, rel);
          ASSERT_LE(rel, 1e-12) << "shaft " << static_cast<int>(shaft) << " level " << static_cast<int>(red)
                                << " payload " << payload << " tau " << tau.transpose() << " Y theta " << y.transpose();
        }
      }
    }
  }
  RecordProperty("worst_relative", std::to_string(worst));
}

// Columns a level leaves out are zero: without the shaft (1, 3) m_T and Theta_T, without
// the rod mass m_BC1 (2, 3) m_BC (Theta_BC stays: it is also m_BC2). The fourth axis'
// columns act on the fourth axis only, the cranks' on the cranks only.
TEST(ModelRegressor, ColumnsOfTheLevels) {
  std::mt19937_64 rng(7);
  for (const auto shaft : kShafts) {
    const dm::Params P = robot(shaft);
    const State s = random_state(P, rng);
    for (const Reduction red : kLevels) {
      dm::Regressor Y;
      ASSERT_TRUE(dm::regressor(P, red, s.kd, s.phid, s.phidd, Y).ok());
      const bool shaft_in = red == Reduction::Full || red == Reduction::NoRodMass;
      const bool rod_in = red == Reduction::Full || red == Reduction::NoShaft;
      EXPECT_EQ(Y.col(dm::kParMT).norm() > 0.0, shaft_in);
      EXPECT_EQ(Y.col(dm::kParThetaT).norm() > 0.0, shaft_in);
      EXPECT_EQ(Y.col(dm::kParMBC).norm() > 0.0, rod_in);
      EXPECT_GT(Y.col(dm::kParThetaBC).norm(), 0.0);
      EXPECT_EQ((Y.block<3, 1>(0, dm::kParThetaTphi).norm()), 0.0);
      EXPECT_DOUBLE_EQ(Y(3, dm::kParThetaTphi), s.phidd);
      for (int k = 0; k < dm::kInertialParams; ++k) {
        if (k != dm::kParThetaTphi) {
          EXPECT_EQ(Y(3, k), 0.0) << k;
        }
      }
      for (int j = 0; j < 4; ++j) {
        const double qd = j < 3 ? s.kd.qd[j] : s.phid;
        EXPECT_DOUBLE_EQ(Y(j, dm::kParViscous + j), qd);
        EXPECT_DOUBLE_EQ(Y(j, dm::kParCoulomb + j), std::tanh(qd / 0.05));
        EXPECT_EQ(Y.col(dm::kParViscous + j).norm(), std::abs(qd));
      }
    }
  }
}

// Friction adds b qd + c tanh(qd / v_s) per joint to tau and to h, nothing to M.
TEST(ModelFriction, LawInTauAndInTheJointSpaceModel) {
  const dm::Params P = robot(dm::ShaftModel::Equivalent);
  dm::Params Q = P;
  Q.raw.friction = dm::Friction{};
  std::mt19937_64 rng(3);
  const State s = random_state(P, rng);
  Vec4 with, without;
  ASSERT_TRUE(dm::inverse_dynamics(P, dm::mass_model(P, Reduction::Full, 0.2, s.kd.p), s.kd, s.phid, s.phidd, with).ok());
  ASSERT_TRUE(dm::inverse_dynamics(Q, dm::mass_model(Q, Reduction::Full, 0.2, s.kd.p), s.kd, s.phid, s.phidd, without).ok());
  for (int j = 0; j < 4; ++j) {
    const double qd = j < 3 ? s.kd.qd[j] : s.phid;
    const double f = P.raw.friction.viscous[j] * qd + P.raw.friction.coulomb[j] * std::tanh(qd / 0.05);
    EXPECT_NEAR(with[j] - without[j], f, 1e-12 * std::abs(with[j])) << j;
    EXPECT_DOUBLE_EQ(dm::friction_torque(P.raw.friction, j, qd), f);
  }
  dm::Mat3 M1, M0;
  Vec3 h1, h0;
  ASSERT_TRUE(dm::joint_space_model(P, dm::mass_model(P, Reduction::Full, 0.2, s.kd.p), s.kd, M1, h1).ok());
  ASSERT_TRUE(dm::joint_space_model(Q, dm::mass_model(Q, Reduction::Full, 0.2, s.kd.p), s.kd, M0, h0).ok());
  EXPECT_EQ(M1, M0);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(h1[j] - h0[j], dm::friction_torque(P.raw.friction, j, s.kd.qd[j]), 1e-12);
  // and the joint-space model still reproduces tau = M qdd + h with friction
  const Vec3 t = M1 * s.kd.qdd + h1;
  EXPECT_LT((t - with.head<3>()).cwiseAbs().maxCoeff(), 1e-11 * with.head<3>().cwiseAbs().maxCoeff());
}

// The rigid shaft is an exact Lagrangian (no mass held constant): without friction the
// power balance sum_i tau_i qd_i = dE/dt holds to the finite-difference error at level 0
// and 2, where the equivalent shaft's m_T2 makes it fail.
TEST(ModelRigidShaft, PowerBalanceIsExact) {
  dm::Params P = robot(dm::ShaftModel::Rigid);
  P.raw.friction = dm::Friction{};
  dm::Params Pe = P;
  Pe.raw.shaft = dm::ShaftModel::Equivalent;
  const double h = 1e-4;
  for (const Reduction red : {Reduction::Full, Reduction::NoRodMass}) {
    double worst_rigid = 0.0, worst_equiv = 0.0;
    for (double t = 0.3; t < 9.8; t += 0.37) {
      auto E = [&](const dm::Params& Q, double tt) {
        const dm::CartesianSample s = dm::test_trajectory(tt);
        KinData kd;
        EXPECT_TRUE(dm::inverse_kinematics(Q, s.p, kd).ok());
        EXPECT_TRUE(dm::differential_kinematics(Q, s.pd, s.pdd, kd).ok());
        return dm::energy(Q, dm::mass_model(Q, red, 0.3, s.p), kd);
      };
      for (const dm::Params* Q : {&P, &Pe}) {
        const dm::CartesianSample s = dm::test_trajectory(t);
        KinData kd;
        ASSERT_TRUE(dm::inverse_kinematics(*Q, s.p, kd).ok());
        ASSERT_TRUE(dm::differential_kinematics(*Q, s.pd, s.pdd, kd).ok());
        Vec4 tau;
        ASSERT_TRUE(dm::inverse_dynamics(*Q, dm::mass_model(*Q, red, 0.3, s.p), kd, 0.0, 0.0, tau).ok());
        const double power = tau.head<3>().dot(kd.qd);
        const double dEdt = dt::d1_5pt([&](double x) { return E(*Q, x); }, t, h);
        const double rel = std::abs(power - dEdt) / 2000.0;  // of the trajectory's peak power ~ 2 kW
        (Q == &P ? worst_rigid : worst_equiv) = std::max(Q == &P ? worst_rigid : worst_equiv, rel);
      }
    }
    EXPECT_LT(worst_rigid, 1e-9) << "level " << static_cast<int>(red);
    EXPECT_GT(worst_equiv, 1e-4) << "level " << static_cast<int>(red);  // the report's approximation
  }
}

// Rigid and equivalent shaft have the same mass and first moment: at rest (gravity only)
// they need the same torques.
TEST(ModelRigidShaft, StaticTorquesEqualTheEquivalent) {
  const dm::Params Pr = robot(dm::ShaftModel::Rigid);
  const dm::Params Pe = robot(dm::ShaftModel::Equivalent);
  for (double x = -0.2; x <= 0.2; x += 0.1) {
    KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(Pr, Vec3(x, 0.5 * x, -0.8), kd).ok());
    ASSERT_TRUE(dm::differential_kinematics(Pr, Vec3::Zero(), Vec3::Zero(), kd).ok());
    Vec4 tr, te;
    ASSERT_TRUE(dm::inverse_dynamics(Pr, dm::mass_model(Pr, Reduction::Full, 0.1, kd.p), kd, 0.0, 0.0, tr).ok());
    ASSERT_TRUE(dm::inverse_dynamics(Pe, dm::mass_model(Pe, Reduction::Full, 0.1, kd.p), kd, 0.0, 0.0, te).ok());
    EXPECT_LT((tr - te).cwiseAbs().maxCoeff(), 1e-12 * te.cwiseAbs().maxCoeff()) << x;
  }
}

// joint_motion_kinematics inverts the Cartesian route: from (q, qd, qdd) of a Cartesian
// sample back to its (p, pd, pdd).
TEST(ModelKinematics, JointMotionGivesThePlatformMotion) {
  const dm::Params P = dm::default_params();
  double worst_p = 0.0, worst_v = 0.0, worst_a = 0.0;
  for (double t = 0.0; t <= 10.0; t += 0.0913) {
    const dm::CartesianSample s = dm::test_trajectory(t);
    KinData ref, kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, s.p, ref).ok());
    ASSERT_TRUE(dm::differential_kinematics(P, s.pd, s.pdd, ref).ok());
    ASSERT_TRUE(dm::joint_motion_kinematics(P, ref.q, ref.qd, ref.qdd, kd).ok());
    worst_p = std::max(worst_p, (kd.p - s.p).norm());
    worst_v = std::max(worst_v, (kd.pd - s.pd).norm() / std::max(1.0, s.pd.norm()));
    worst_a = std::max(worst_a, (kd.pdd - s.pdd).norm() / std::max(1.0, s.pdd.norm()));
    EXPECT_LT((kd.q - ref.q).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((kd.qdd - ref.qdd).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, ref.qdd.cwiseAbs().maxCoeff()));
  }
  EXPECT_LT(worst_p, 1e-12);
  EXPECT_LT(worst_v, 1e-12);
  EXPECT_LT(worst_a, 1e-11);
  KinData kd;
  EXPECT_EQ(dm::joint_motion_kinematics(P, Vec3::Zero(), Vec3(NAN, 0, 0), Vec3::Zero(), kd).code, dm::Code::NonFinite);
}

// payload_torques is the m_P column: tau(payload) - tau(0) = payload * y.
TEST(ModelRegressor, PayloadTorquesAreThePlatformMassColumn) {
  const dm::Params P = robot(dm::ShaftModel::Rigid);
  std::mt19937_64 rng(17);
  for (int n = 0; n < 50; ++n) {
    const State s = random_state(P, rng);
    Vec3 y;
    ASSERT_TRUE(dm::payload_torques(P, s.kd, y).ok());
    dm::Regressor Y;
    ASSERT_TRUE(dm::regressor(P, Reduction::Full, s.kd, s.phid, s.phidd, Y).ok());
    EXPECT_LT((y - Y.block<3, 1>(0, dm::kParMP)).cwiseAbs().maxCoeff(), 1e-13 * y.cwiseAbs().maxCoeff());
    Vec4 t0, t1;
    ASSERT_TRUE(dm::inverse_dynamics(P, dm::mass_model(P, Reduction::Full, 0.0, s.kd.p), s.kd, s.phid, s.phidd, t0).ok());
    ASSERT_TRUE(dm::inverse_dynamics(P, dm::mass_model(P, Reduction::Full, 0.7, s.kd.p), s.kd, s.phid, s.phidd, t1).ok());
    EXPECT_LT((t1.head<3>() - t0.head<3>() - 0.7 * y).cwiseAbs().maxCoeff(), 1e-12 * t1.cwiseAbs().maxCoeff());
  }
}
