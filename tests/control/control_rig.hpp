#pragma once
// Test rig for the controller: default robot, a drive model that is perfect (the
// measured state is what the cycle commanded), helpers to bring the node up, to read the
// written setpoints and to check the cycle's output.
#include <gtest/gtest.h>

#include <memory>

#include "delta/control/controller.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::control::test {

using canopen::cia402::State;
using model::CartesianSample;
using model::KinData;
using model::Reduction;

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

  /// bring_up() with the robot at the first pose of `src`.
  void bring_up_at_start(const PoseSource& src) {
    PoseMessage m0;
    ASSERT_TRUE(src.sample(0, m0));
    bring_up(joints_at(P, m0.sample));
  }

  /// How often event `e` was raised since make().
  [[nodiscard]] std::uint64_t event_count(EventCode e) const {
    return c->stats().event_counts[static_cast<std::size_t>(e)];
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

/// The cycle went to Fault with event `e` (of drive `index`; -2: any) and commands `c` to
/// every drive.
inline ::testing::AssertionResult faulted(const CycleOutput& o, EventCode e, DriveCommand c, int index = -2) {
  if (o.state != SupervisorState::Fault) return ::testing::AssertionFailure() << "state " << state_name(o.state);
  if (!has_event(o, e, index))
    return ::testing::AssertionFailure() << "no event " << event_name(e) << " (index " << index << ")";
  for (std::size_t j = 0; j < kDrives; ++j)
    if (o.drives[j].command != c)
      return ::testing::AssertionFailure() << "drive " << j << " commanded " << command_name(o.drives[j].command)
                                           << ", not " << command_name(c);
  return ::testing::AssertionSuccess();
}

/// One field of the four drives' setpoints of a cycle (e.g. &DriveSetpoint::position).
inline Vec4 drive_values(const CycleOutput& o, double DriveSetpoint::*field) {
  Vec4 v;
  for (std::size_t j = 0; j < kDrives; ++j) v[static_cast<Eigen::Index>(j)] = o.drives[j].*field;
  return v;
}

}  // namespace delta::control::test
