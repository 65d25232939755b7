// The cycle: bring-up, a perfect plant gives zero correction in every mode, run-time
// payload, and the start check.
#include <gtest/gtest.h>

#include "control_rig.hpp"

using namespace delta::control;
using namespace delta::control::test;
using delta::model::CartesianSample;

namespace {

constexpr double kDt = 2e-3;

}  // namespace

TEST(Controller, BringUpAndHoldWithoutPoses) {
  Rig r;
  r.make();
  const Vec4 q0 = joints_at(r.P, delta::model::test_trajectory(0.0));
  r.bring_up(q0);
  for (int k = 0; k < 50; ++k) {
    r.step();
    ASSERT_EQ(r.out.state, SupervisorState::Running);  // waiting for a first pose: no stop
    for (std::size_t j = 0; j < kDrives; ++j)
      EXPECT_NEAR(r.out.drives[j].position, q0[static_cast<Eigen::Index>(j)], 1e-12);
    expect_all_commands(r.out, DriveCommand::Enable);
    EXPECT_TRUE(r.out.setpoints_active);
  }
}

// actual = desired in the same cycle: CSP emits exactly q_d (and qd_d, tau_ff as the
// variant says); CST PD emits exactly tau_ff; computed torque emits tau_ff to rounding.
// A plant without delay: the laws without delay compensation (test_delay_compensation.cpp
// has the delayed plant and the compensated laws).
TEST(Controller, PerfectPlantGivesZeroCorrection) {
  for (ControlMode mode : {ControlMode::CspPosition, ControlMode::CspVelocity, ControlMode::CspTorque,
                           ControlMode::CstPd, ControlMode::CstComputedTorque}) {
    Rig r;
    r.cfg.mode = mode;
    r.cfg.delay_compensation = false;
    r.cfg.payload = 0.5;
    r.make();
    const TestTrajectorySource src(kDt, 0.0, 4.0);
    r.c->set_pose_source(&src);
    PoseMessage m0;
    src.sample(0, m0);
    r.bring_up(joints_at(r.P, m0.sample));
    delta::model::KinData kd;
    double worst = 0.0;
    for (std::uint64_t j = 0; j < src.size(); ++j) {
      PoseMessage m;
      ASSERT_TRUE(src.sample(j, m));
      JointTarget jt;
      ASSERT_TRUE(joint_target(r.P, r.cfg.reduction, 0.5, m.sample, kd, jt).ok());
      r.set_actual(jt.q, jt.qd);
      r.step();
      ASSERT_EQ(r.out.state, SupervisorState::Running) << mode_name(mode) << " j=" << j;
      for (std::size_t e = 0; e < r.out.events.size; ++e)
        ADD_FAILURE() << mode_name(mode) << " j=" << j << " event "
                      << event_name(r.out.events.items[e].code);
      EXPECT_FALSE(r.out.diag.guard.any());
      for (std::size_t i = 0; i < kDrives; ++i) {
        const auto ii = static_cast<Eigen::Index>(i);
        const auto& d = r.out.drives[i];
        switch (mode) {
          case ControlMode::CspPosition:
          case ControlMode::CspVelocity:
          case ControlMode::CspTorque:
            EXPECT_EQ(d.mode, 8);
            ASSERT_EQ(d.position, jt.q[ii]);
            ASSERT_EQ(d.velocity_offset, mode == ControlMode::CspPosition ? 0.0 : jt.qd[ii]);
            ASSERT_EQ(d.torque_offset, mode == ControlMode::CspTorque ? jt.tau_ff[ii] : 0.0);
            ASSERT_EQ(d.torque, 0.0);
            break;
          case ControlMode::CstPd:
            EXPECT_EQ(d.mode, 10);
            ASSERT_EQ(d.torque, jt.tau_ff[ii]);
            break;
          case ControlMode::CstComputedTorque:
            worst = std::max(worst, std::abs(d.torque - jt.tau_ff[ii]));
            break;
        }
      }
    }
    EXPECT_LT(worst, 1e-9 * 110.0) << "computed torque correction at zero error [N m]";
  }
}

TEST(Controller, PayloadAtRunTime) {
  Rig r;
  r.cfg.mode = ControlMode::CspTorque;
  r.cfg.delay_compensation = false;  // the offset at the pose's instant, as computed below
  r.cfg.payload_rate = 0.0;          // taken at once (the ramp: test_commands.cpp)
  r.make();
  EXPECT_FALSE(r.c->set_payload(std::nan("")));
  EXPECT_FALSE(r.c->set_payload(-0.1));
  EXPECT_FALSE(r.c->set_payload(1e6));
  EXPECT_EQ(r.c->payload(), 0.0);
  const TestTrajectorySource src(kDt, 2.0, 1.0);
  r.c->set_pose_source(&src);
  PoseMessage m;
  src.sample(0, m);
  r.bring_up(joints_at(r.P, m.sample));
  delta::model::KinData kd;
  for (std::uint64_t j = 0; j < 20; ++j) {
    const double payload = j < 10 ? 0.0 : 0.5;
    if (j == 10) {
      ASSERT_TRUE(r.c->set_payload(0.5));
    }
    src.sample(j, m);
    JointTarget jt;
    ASSERT_TRUE(joint_target(r.P, r.cfg.reduction, payload, m.sample, kd, jt).ok());
    r.set_actual(jt.q, jt.qd);
    r.step();
    for (std::size_t i = 0; i < kDrives; ++i)
      ASSERT_EQ(r.out.drives[i].torque_offset, jt.tau_ff[static_cast<Eigen::Index>(i)]) << j;
  }
}

TEST(Controller, StartRejectedWhenFirstPoseIsFarAway) {
  Rig r;
  r.make();
  const TestTrajectorySource src(kDt, 0.0, 1.0);
  PoseMessage m0;
  src.sample(0, m0);
  CartesianSample elsewhere = m0.sample;
  elsewhere.p.x() += 0.05;  // the robot is 5 cm away from the stream's start
  const Vec4 q0 = joints_at(r.P, elsewhere);
  r.bring_up(q0);
  bool rejected = false;
  for (std::uint64_t j = 0; j < 20; ++j) {
    r.send_pose(src, j);
    r.step();
    rejected |= has_event(r.out, EventCode::StartRejected);
    ASSERT_EQ(r.out.state, SupervisorState::Running);
    for (std::size_t i = 0; i < kDrives; ++i)
      ASSERT_NEAR(r.out.drives[i].position, q0[static_cast<Eigen::Index>(i)], 1e-12);  // holds
  }
  EXPECT_TRUE(rejected);
  EXPECT_EQ(r.c->stats().event_counts[static_cast<std::size_t>(EventCode::StartRejected)], 1u);  // edge only
}

TEST(Controller, BusPosesWithoutDerivativesAreDifferentiated) {
  Rig r;
  r.cfg.mode = ControlMode::CspVelocity;
  r.cfg.start_speed_max = 0.1;
  r.make();
  // A slow straight line at 0.2 m/s in x, poses only.
  CartesianSample s0;
  s0.p = Vec3(0.0, 0.0, -0.7556);
  r.bring_up(joints_at(r.P, s0));
  for (std::uint64_t j = 0; j < 30; ++j) {
    PoseMessage m;
    m.counter = static_cast<std::uint16_t>(j % 256);
    m.sample.p = s0.p + Vec3(0.2 * kDt * static_cast<double>(j), 0.0, 0.0);
    r.in.pose = m;
    r.in.has_pose = true;
    r.step();
    r.plant_follows();
    if (j >= 2) {
      EXPECT_NEAR(r.out.diag.desired.pd.x(), 0.2, 1e-9) << j;
      EXPECT_NEAR(r.out.diag.desired.pdd.x(), 0.0, 1e-6) << j;
    }
  }
  EXPECT_EQ(r.out.state, SupervisorState::Running);
}
