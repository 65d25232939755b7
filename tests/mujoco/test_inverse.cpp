// Exact constrained inverse dynamics of the MuJoCo models against the model
// (point-mass equivalents) and against closed forms (rigid bodies).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdio>
#include <string>
#include <vector>

#include "delta/model/dynamics.hpp"
#include "delta/model/params.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/sim/mujoco/inverse.hpp"
#include "delta/sim/mujoco/validation.hpp"

namespace dm = delta::model;
namespace mj = delta::sim::mujoco;

namespace {

std::unique_ptr<mj::ConstrainedInverse> make(const dm::Params& P, mj::BodyModel kind, int level,
                                             double payload, double tiny = mj::kTinyInertia) {
  mj::ModelSpec spec;
  spec.kind = kind;
  spec.reduction = static_cast<dm::Reduction>(level);
  spec.payload = payload;
  spec.tiny_inertia = tiny;
  spec.tiny_mass = tiny;
  std::string err;
  auto ci = mj::ConstrainedInverse::create(P, spec, err);
  EXPECT_TRUE(ci) << err;
  return ci;
}

mj::TorqueSeries mujoco(mj::ConstrainedInverse& ci, const std::vector<double>& t,
                        mj::SolveDiagnostics* diag = nullptr) {
  mj::TorqueSeries tau;
  mj::SolveDiagnostics dg;
  std::string err;
  EXPECT_TRUE(mj::mujoco_torques(ci, t, tau, dg, err)) << err;
  if (diag != nullptr) *diag = dg;
  return tau;
}

mj::TorqueSeries model(const dm::Params& P, int level, double payload, const std::vector<double>& t) {
  mj::TorqueSeries tau;
  std::string err;
  EXPECT_TRUE(mj::model_torques(P, static_cast<dm::Reduction>(level), payload, t, tau, err)) << err;
  return tau;
}

double e_max(const mj::TorqueSeries& a, const mj::TorqueSeries& ref, const std::vector<double>& t) {
  return mj::error_stats(mj::error_series(a, ref), t).e_max;
}

dm::Params without_shaft_inertia() {
  dm::RawParams raw;
  raw.inertia.Theta_T = 0.0;
  dm::Params P;
  dm::ParamError e;
  EXPECT_TRUE(dm::make_params(raw, P, e)) << e.reason;
  return P;
}

}  // namespace

// The report's validation, done with the same equivalent masses: every reduction
// level against its own MJCF, without and with 0.5 kg payload, on the whole test
// trajectory sampled at 500 Hz.
TEST(MujocoInverse, PointMassModelMatchesAtEveryLevelAndPayload) {
  const dm::Params P = dm::default_params();
  const auto t = mj::sample_times(dm::kTestTrajectoryDuration, 500.0);
  for (int level = 0; level < 4; ++level) {
    for (const double payload : {0.0, 0.5}) {
      SCOPED_TRACE("level " + std::to_string(level) + " payload " + std::to_string(payload));
      auto ci = make(P, mj::BodyModel::PointMass, level, payload);
      ASSERT_TRUE(ci);
      mj::SolveDiagnostics diag;
      const auto ref = mujoco(*ci, t, &diag);
      const double e = e_max(model(P, level, payload, t), ref, t);
      EXPECT_LE(e, 1e-6);
      EXPECT_LT(diag.max_residual, 1e-12);   // the state is consistent
      EXPECT_LT(diag.max_violation, 1e-12);  // and assembled
      RecordProperty("E_max_L" + std::to_string(level) + "_m" + std::to_string(int(payload * 1000)),
                     std::to_string(e));
    }
  }
}

// What is left between model and point-mass MJCF is the regularisation MuJoCo needs
// (tiny rod inertias, tiny masses for massless rods): it scales with it.
TEST(MujocoInverse, RemainingDifferenceIsTheRegularisation) {
  const dm::Params P = dm::default_params();
  const auto t = mj::sample_times(1.0, 200.0);
  const auto tm = model(P, 2, 0.0, t);
  auto coarse = make(P, mj::BodyModel::PointMass, 2, 0.0, 1e-10);
  auto fine = make(P, mj::BodyModel::PointMass, 2, 0.0, 1e-12);
  ASSERT_TRUE(coarse && fine);
  const double e_coarse = e_max(tm, mujoco(*coarse, t), t);
  const double e_fine = e_max(tm, mujoco(*fine, t), t);
  EXPECT_GT(e_coarse / e_fine, 30.0);
  EXPECT_LT(e_coarse / e_fine, 300.0);
  EXPECT_LT(e_fine, 1e-9);
}

// qpos, qvel written by set_state satisfy the position and velocity constraints.
TEST(MujocoInverse, StateSatisfiesTheConstraints) {
  const dm::Params P = dm::default_params();
  for (const auto kind : {mj::BodyModel::PointMass, mj::BodyModel::Rigid}) {
    auto ci = make(P, kind, 0, 0.0);
    ASSERT_TRUE(ci);
    for (double t = 0.0; t <= 10.0; t += 0.37) {
      ASSERT_TRUE(ci->set_state(dm::test_trajectory(t)).ok());
      EXPECT_LT(ci->constraint_violation(), 1e-12) << t;
      EXPECT_LT(ci->constraint_velocity(), 1e-11) << t;
    }
  }
}

TEST(MujocoInverse, UnreachablePoseIsReportedNotSolved) {
  const dm::Params P = dm::default_params();
  auto ci = make(P, mj::BodyModel::PointMass, 0, 0.0);
  ASSERT_TRUE(ci);
  dm::CartesianSample s;
  s.p = dm::Vec3(0.0, 0.0, -3.0);
  dm::Vec3 tau;
  const mj::SolveStatus st = ci->solve(s, tau);
  EXPECT_EQ(st.code, mj::SolveCode::Kinematics);
  EXPECT_EQ(st.kin.code, dm::Code::Unreachable);
}

// Statically the equivalents are exact (three-mass rods and shaft keep mass and first
// moment): rigid and point-mass MuJoCo models need the same holding torques.
TEST(MujocoRigid, StaticGravityTorquesEqualThePointMassModel) {
  const dm::Params P = dm::default_params();
  auto rigid = make(P, mj::BodyModel::Rigid, 0, 0.5);
  auto point = make(P, mj::BodyModel::PointMass, 0, 0.5);
  ASSERT_TRUE(rigid && point);
  int n = 0;
  for (double x = -0.25; x <= 0.25; x += 0.125) {
    for (double y = -0.25; y <= 0.25; y += 0.125) {
      for (double z = -0.85; z <= -0.65; z += 0.1) {
        dm::CartesianSample s;
        s.p = dm::Vec3(x, y, z);
        dm::Vec3 tr, tp;
        ASSERT_TRUE(rigid->solve(s, tr).ok());
        ASSERT_TRUE(point->solve(s, tp).ok());
        EXPECT_LT((tr - tp).cwiseAbs().maxCoeff(), 1e-9 * tp.cwiseAbs().maxCoeff()) << s.p.transpose();
        ++n;
      }
    }
  }
  EXPECT_EQ(n, 75);
}

// With Theta_T = 0 the shaft is a point mass at its midpoint and the rigid model has
// the same kinetic energy as the equivalents: two rods per parallelogram move like
// the central one, a rod with m_BC, Theta_BC is exactly its three-mass equivalent,
// the crank is m_AB at l_AB (central inertia 0 by default). Dynamics then agree too.
TEST(MujocoRigid, EqualsThePointMassModelWhenTheShaftHasNoInertia) {
  const dm::Params P = without_shaft_inertia();
  const auto t = mj::sample_times(dm::kTestTrajectoryDuration, 200.0);
  auto rigid = make(P, mj::BodyModel::Rigid, 0, 0.5);
  ASSERT_TRUE(rigid);
  EXPECT_LE(e_max(model(P, 0, 0.5, t), mujoco(*rigid, t), t), 1e-8);
}

// The rigid shaft against its closed form: a rod of mass m_T, centre at the midpoint
// of s = p + (0, 0, l_TP - l_TO), inertia Theta_T about it. Its Lagrangian
//   K = m_T/8 |pd|^2 + Theta_T/2 |s x pd|^2 / |s|^4,  U = m_T g (z + ...)/2
// gives the platform force (v = pd, a = pdd, L = |s|)
//   F = m_T/4 a + m_T g/2 e_z + Theta_T [a/L^2 - 2 (s.v) v/L^4 - (s.a) s/L^4 + 2 (s.v)^2 s/L^6],
// which the drives supply as J^-T F on top of the torques of the model without shaft.
TEST(MujocoRigid, ShaftIsTheClosedFormRigidRod) {
  const dm::Params P = dm::default_params();
  const auto t = mj::sample_times(dm::kTestTrajectoryDuration, 200.0);
  auto rigid = make(P, mj::BodyModel::Rigid, 0, 0.0);
  ASSERT_TRUE(rigid);
  const auto ref = mujoco(*rigid, t);
  auto expected = model(P, 1, 0.0, t);  // everything but the shaft
  const double mT = P.raw.inertia.m_T, Th = P.raw.inertia.Theta_T, g = P.raw.gravity;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const dm::CartesianSample s = dm::test_trajectory(t[k]);
    const dm::Vec3 sv = s.p + dm::Vec3(0.0, 0.0, P.raw.geometry.l_TP - P.raw.geometry.l_TO);
    const dm::Vec3& v = s.pd;
    const dm::Vec3& a = s.pdd;
    const double L2 = sv.squaredNorm(), sv_v = sv.dot(v);
    const dm::Vec3 F = 0.25 * mT * a + dm::Vec3(0.0, 0.0, 0.5 * mT * g) +
                       Th * (a / L2 - 2.0 * sv_v * v / (L2 * L2) - sv.dot(a) * sv / (L2 * L2) +
                             2.0 * sv_v * sv_v * sv / (L2 * L2 * L2));
    dm::KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
    expected[k] += kd.J.transpose().partialPivLu().solve(F);
  }
  EXPECT_LE(e_max(expected, ref, t), 1e-8);
}

// So the distance of level 0 from the rigid robot is the report's shaft equivalent
// (pose-dependent m_T2 held constant, axial motion counted as rotation): real, but
// smaller than leaving the shaft out (level 1).
TEST(MujocoRigid, LevelZeroIsCloserThanLevelOne) {
  const dm::Params P = dm::default_params();
  const auto t = mj::sample_times(dm::kTestTrajectoryDuration, 200.0);
  auto rigid = make(P, mj::BodyModel::Rigid, 0, 0.0);
  ASSERT_TRUE(rigid);
  const auto ref = mujoco(*rigid, t);
  const double e0 = e_max(model(P, 0, 0.0, t), ref, t);
  const double e1 = e_max(model(P, 1, 0.0, t), ref, t);
  RecordProperty("E_max_rigid_L0", std::to_string(e0));
  RecordProperty("E_max_rigid_L1", std::to_string(e1));
  EXPECT_GT(e0, 1e-3);
  EXPECT_LT(e0, e1);
}

// model.shaft: rigid is that rod in the model: level 0 then agrees with the rigid robot
// (the report's trajectory, with and without payload) as the point-mass model agrees with
// its own MJCF; level 2 (rods without m_BC1) keeps only the rods' difference.
TEST(MujocoRigid, RigidShaftModelMatchesTheRigidRobot) {
  dm::Params P = dm::default_params();
  P.raw.shaft = dm::ShaftModel::Rigid;
  const auto t = mj::sample_times(dm::kTestTrajectoryDuration, 200.0);
  for (const double payload : {0.0, 0.5}) {
    auto rigid = make(P, mj::BodyModel::Rigid, 0, payload);
    ASSERT_TRUE(rigid);
    const auto ref = mujoco(*rigid, t);
    const double e0 = e_max(model(P, 0, payload, t), ref, t);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3e", e0);
    RecordProperty("E_max_rigid_shaft_L0_m" + std::to_string(int(payload * 1000)), buf);
    EXPECT_LE(e0, 1e-6) << payload;
    dm::Params Pe = P;
    Pe.raw.shaft = dm::ShaftModel::Equivalent;
    EXPECT_GT(e_max(model(Pe, 0, payload, t), ref, t), 1e-2) << payload;  // the 3.6 % it replaces
  }
}
