// Control laws against hand computation, and the model path they use.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "delta/control/control_law.hpp"
#include "delta/model/trajectory.hpp"

using namespace delta::control;
using delta::model::CartesianSample;
using delta::model::KinData;
using delta::model::Params;
using delta::model::Reduction;

namespace {

JointTarget some_target() {
  JointTarget d;
  d.q = Vec4(0.1, 0.2, -0.3, 1.5);
  d.qd = Vec4(1.0, -2.0, 3.0, 4.0);
  d.qdd = Vec4(10.0, 20.0, -30.0, 40.0);
  d.tau_ff = Vec4(5.0, -6.0, 7.0, 0.08);
  return d;
}

}  // namespace

TEST(ControlLaw, CspVariants) {
  const JointTarget d = some_target();
  LawOutput o;
  csp_law(ControlMode::CspPosition, d, o);
  EXPECT_EQ(o.position, d.q);
  EXPECT_EQ(o.velocity_offset, Vec4::Zero());
  EXPECT_EQ(o.torque_offset, Vec4::Zero());
  csp_law(ControlMode::CspVelocity, d, o);
  EXPECT_EQ(o.position, d.q);
  EXPECT_EQ(o.velocity_offset, d.qd);
  EXPECT_EQ(o.torque_offset, Vec4::Zero());
  csp_law(ControlMode::CspTorque, d, o);
  EXPECT_EQ(o.position, d.q);
  EXPECT_EQ(o.velocity_offset, d.qd);
  EXPECT_EQ(o.torque_offset, d.tau_ff);
  EXPECT_EQ(o.torque, Vec4::Zero());
}

TEST(ControlLaw, PdByHand) {
  const JointTarget d = some_target();
  JointState a;
  a.q = Vec4(0.09, 0.21, -0.3, 1.4);
  a.qd = Vec4(1.5, -2.0, 2.0, 4.5);
  PdGains g;
  g.kp = Vec4(1000, 2000, 3000, 10);
  g.kd = Vec4(10, 20, 30, 0.5);
  LawOutput o;
  pd_law(g, d, a, o);
  // joint 0: 5 + 1000*0.01 + 10*(-0.5) = 10
  EXPECT_NEAR(o.torque[0], 10.0, 1e-12);
  // joint 1: -6 + 2000*(-0.01) + 0 = -26
  EXPECT_NEAR(o.torque[1], -26.0, 1e-12);
  // joint 2: 7 + 0 + 30*1 = 37
  EXPECT_NEAR(o.torque[2], 37.0, 1e-12);
  // joint 3: 0.08 + 10*0.1 + 0.5*(-0.5) = 0.83
  EXPECT_NEAR(o.torque[3], 0.83, 1e-12);
}

TEST(ControlLaw, ComputedTorqueByHand) {
  const JointTarget d = some_target();
  JointState a;
  a.q = d.q - Vec4(0.01, 0.0, -0.02, 0.1);
  a.qd = d.qd - Vec4(0.0, 0.5, 0.0, -1.0);
  CtGains g;
  g.kp = Vec4(100, 100, 100, 400);
  g.kd = Vec4(20, 20, 20, 40);
  Mat3 M;
  M << 2, 0.5, 0.1, 0.5, 3, 0.2, 0.1, 0.2, 4;
  const Vec3 h(1, -2, 3);
  LawOutput o;
  computed_torque_law(g, M, h, 0.002, 0.0, d, a, o);
  // v = qdd + Kd e_dot + Kp e = (10 + 0 + 1, 20 + 10 + 0, -30 + 0 - 2, 40 - 40 + 40)
  const Vec3 v(11, 30, -32);
  const Vec3 expect = M * v + h;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(o.torque[i], expect[i], 1e-12);
  EXPECT_NEAR(o.torque[3], 0.002 * 40.0, 1e-15);
}

TEST(ControlLaw, JointTargetMatchesTheModel) {
  const Params P = delta::model::default_params();
  const CartesianSample s = delta::model::test_trajectory(3.21);
  KinData kd;
  JointTarget jt;
  ASSERT_TRUE(joint_target(P, Reduction::Full, 0.5, s, kd, jt).ok());
  KinData ref;
  ASSERT_TRUE(delta::model::inverse_kinematics(P, s.p, ref).ok());
  ASSERT_TRUE(delta::model::differential_kinematics(P, s.pd, s.pdd, ref).ok());
  Vec4 tau;
  ASSERT_TRUE(delta::model::inverse_dynamics(P, delta::model::mass_model(P, Reduction::Full, 0.5, s.p),
                                             ref, s.phid, s.phidd, tau).ok());
  EXPECT_EQ(jt.q.head<3>(), ref.q);
  EXPECT_EQ(jt.qd.head<3>(), ref.qd);
  EXPECT_EQ(jt.qdd.head<3>(), ref.qdd);
  EXPECT_EQ(jt.tau_ff, tau);
  // Unreachable and non-finite targets are refused with the model's status.
  CartesianSample far = s;
  far.p.z() = -2.0;
  EXPECT_EQ(joint_target(P, Reduction::Full, 0.0, far, kd, jt).code, delta::model::Code::Unreachable);
  CartesianSample nan = s;
  nan.phidd = std::nan("");
  EXPECT_EQ(joint_target(P, Reduction::Full, 0.0, nan, kd, jt).code, delta::model::Code::NonFinite);
}

// At the desired state, M(q) qdd_d + h(q, qd) is the feedforward: the computed-torque law
// with zero error reproduces tau_ff, so its correction is zero.
TEST(ControlLaw, ComputedTorqueAtTheDesiredStateEqualsFeedforward) {
  const Params P = delta::model::default_params();
  for (Reduction red : {Reduction::Full, Reduction::NoShaft, Reduction::NoRodMass}) {
    for (double t : {0.0, 1.7, 4.2, 8.9}) {
      const CartesianSample s = delta::model::test_trajectory(t);
      KinData kd, kd2;
      JointTarget jt;
      ASSERT_TRUE(joint_target(P, red, 0.5, s, kd, jt).ok());
      JointState a{jt.q, jt.qd};
      Mat3 M;
      Vec3 h;
      ASSERT_TRUE(actual_joint_model(P, red, 0.5, a, kd2, M, h).ok());
      LawOutput o;
      computed_torque_law(CtGains{}, M, h, P.raw.inertia.Theta_Tphi, 0.0, jt, a, o);
      const double scale = jt.tau_ff.head<3>().cwiseAbs().maxCoeff();
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(o.torque[i], jt.tau_ff[i], 1e-9 * scale) << t << " " << i;
    }
  }
}

TEST(ControlLaw, ActualModelRefusesNonFinite) {
  const Params P = delta::model::default_params();
  JointState a;
  a.q = Vec4(0.1, 0.1, std::nan(""), 0.0);
  KinData kd;
  Mat3 M;
  Vec3 h;
  EXPECT_EQ(actual_joint_model(P, Reduction::Full, 0.0, a, kd, M, h).code, delta::model::Code::NonFinite);
}
