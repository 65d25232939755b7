#pragma once
// Test rig for the controller: default robot, a drive model that is perfect (the
// measured state is what the cycle commanded), helpers to bring the node up.
#include <gtest/gtest.h>

#include <memory>

#include "delta/control/controller.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::control::test {

using canopen::cia402::State;

inline Vec4 joints_at(const model::Params& P, const model::CartesianSample& s) {
  model::KinData kd;
  EXPECT_TRUE(model::inverse_kinematics(P, s.p, kd).ok());
  Vec4 q;
  q << kd.q, s.phi;
  return q;
}

struct Rig {
  model::Params P = model::default_params();
  ControllerConfig cfg;
  std::unique_ptr<Controller> c;
  CycleInput in;
  CycleOutput out;
  std::uint64_t counter = 0;

  Rig() { cfg.start_speed_max = 10.0; }  // the test trajectory starts at 7.85 m/s

  void make() {
    ASSERT_EQ(validate(cfg), nullptr) << validate(cfg);
    c = std::make_unique<Controller>(P, cfg);
  }

  void set_actual(const Vec4& q, const Vec4& qd, State st = State::OperationEnabled) {
    for (std::size_t j = 0; j < kDrives; ++j) {
      auto& d = in.drives[j];
      d.position = q[static_cast<Eigen::Index>(j)];
      d.velocity = qd[static_cast<Eigen::Index>(j)];
      d.state = st;
      d.fresh = true;
      d.heartbeat_ok = true;
    }
  }

  void step() {
    c->step(in, out);
    in.cmd = Commands{};
    in.has_pose = false;
  }

  /// Perfect plant: next measured state = what was commanded (CSP target position and
  /// the desired velocity; in CST the desired state, as if the torque were exact).
  void plant_follows() {
    for (std::size_t j = 0; j < kDrives; ++j) {
      const auto i = static_cast<Eigen::Index>(j);
      in.drives[j].position = out.drives[j].position;
      in.drives[j].velocity = out.diag.target.qd[i];
    }
  }

  /// Idle -> Booting -> Enabling -> Running with the robot at q0.
  void bring_up(const Vec4& q0) {
    set_actual(q0, Vec4::Zero(), State::SwitchOnDisabled);
    step();
    ASSERT_EQ(out.state, SupervisorState::Idle);
    EXPECT_EQ(out.drives[0].command, DriveCommand::Disable);
    in.cmd.start = true;
    step();
    ASSERT_EQ(out.state, SupervisorState::Booting);
    EXPECT_EQ(out.drives[0].command, DriveCommand::None);
    in.bus_ready = true;
    step();
    ASSERT_EQ(out.state, SupervisorState::Enabling);
    EXPECT_EQ(out.drives[3].command, DriveCommand::Enable);
    for (std::size_t j = 0; j < kDrives; ++j)
      EXPECT_EQ(out.drives[j].position, q0[static_cast<Eigen::Index>(j)]);  // no step on enable
    set_actual(q0, Vec4::Zero(), State::OperationEnabled);
    step();
    ASSERT_EQ(out.state, SupervisorState::Running);
  }

  /// Puts sample j of `src` on the bus input with counter j mod 256.
  void send_pose(const PoseSource& src, std::uint64_t j) {
    PoseMessage m;
    ASSERT_TRUE(src.sample(j, m));
    m.counter = static_cast<std::uint16_t>(j % 256);
    in.pose = m;
    in.has_pose = true;
  }
};

inline bool has_event(const CycleOutput& o, EventCode c, int index = -2) {
  for (std::size_t i = 0; i < o.events.size; ++i)
    if (o.events.items[i].code == c && (index == -2 || o.events.items[i].index == index)) return true;
  return false;
}

inline void expect_all_commands(const CycleOutput& o, DriveCommand c) {
  for (std::size_t j = 0; j < kDrives; ++j) EXPECT_EQ(o.drives[j].command, c) << "drive " << j;
}

}  // namespace delta::control::test
