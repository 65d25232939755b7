// Bus-off and error-passive cannot happen on vcan (no controller, no error counters), so
// the node's reaction to controller error frames is tested here, on the loopback bus that
// delivers them as the SocketCAN transport does (CanFrame::kErr, decoded into the error
// counters). The node, running in lock-step against the simulated drives, gets bus-off,
// error-passive and warning reports every cycle for 100 cycles: it counts them, keeps
// running (an error frame is a report about the bus, not a frame of any node; the loss it
// may imply is caught by the feedback and heartbeat time-outs) and every setpoint it sends
// stays finite and within the configured limits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "delta/config/trajectory_csv.hpp"
#include "delta/io/can_error.hpp"
#include "node_rig.hpp"

namespace {

using namespace delta;
using delta::node::test::Rig;
using control::SupervisorState;

/// A constant pose at home for `duration` s: the node holds it.
std::string rest_file(double period, double duration) {
  std::vector<model::CartesianSample> v;
  for (int k = 0; k * period <= duration + 1e-12; ++k) {
    model::CartesianSample s;
    s.t = k * period;
    s.p = model::Vec3(0.0, 0.0, -0.7556);
    v.push_back(s);
  }
  const std::string path = ::testing::TempDir() + "faults_rest.csv";
  EXPECT_TRUE(config::write_trajectory_csv(path, v, true));
  return path;
}

canopen::CanFrame error_frame(std::uint32_t cls, std::uint8_t crtl) {
  canopen::CanFrame f;
  f.flags = canopen::CanFrame::kErr;
  f.id = cls;
  f.len = 8;
  f.data[1] = crtl;
  return f;
}

TEST(ErrorFrames, NodeCountsBusOffAndPassiveKeepsRunningAndStaysWithinLimits) {
  const std::string y = std::string("bus: {interface: vcan0, period_us: 4000}\n") +
                        "drives:\n"
                        "  - {node_id: 1, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
                        "  - {node_id: 2, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
                        "  - {node_id: 3, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
                        "  - {node_id: 4, gear_ratio: 10, torque_limit: 5, heartbeat_ms: 20}\n"
                        "control: {mode: csp_torque}\n"
                        "pose_input: {source: file, file: \"" + rest_file(0.004, 3.0) + "\"}\n";
  model::CartesianSample start;
  start.p = model::Vec3(0.0, 0.0, -0.7556);
  Rig r(y, start);
  r.node->request(node::kRequestStart);
  ASSERT_TRUE(r.reach(SupervisorState::Running, 3000));
  for (int k = 0; k < 20; ++k) r.step();
  auto st = std::make_unique<node::NodeStatus>();
  r.node->read_status(*st);
  const std::uint64_t err0 = st->error_frames;
  EXPECT_EQ(st->bus_off, 0u);

  const control::JointLimits lim;  // the defaults, which the YAML above keeps
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(r.bus.port(1).send(error_frame(io::can_err::kBusOff, 0)), io::SendResult::Ok);
    ASSERT_EQ(r.bus.port(1).send(error_frame(io::can_err::kCrtl, io::can_err::kCrtlRxPassive | io::can_err::kCrtlTxPassive)),
              io::SendResult::Ok);
    ASSERT_EQ(r.bus.port(1).send(error_frame(io::can_err::kCrtl, io::can_err::kCrtlTxWarning)), io::SendResult::Ok);
    r.step();
    ASSERT_EQ(r.node->state(), SupervisorState::Running) << "cycle " << k;
    const auto& out = r.node->last_output();
    EXPECT_TRUE(out.setpoints_active);
    for (int j = 0; j < 4; ++j) {
      const auto& d = out.drives[static_cast<std::size_t>(j)];
      ASSERT_TRUE(std::isfinite(d.position) && std::isfinite(d.velocity_offset) && std::isfinite(d.torque_offset));
      EXPECT_GE(d.position, lim.q_min[j]);
      EXPECT_LE(d.position, lim.q_max[j]);
      EXPECT_LE(std::abs(d.velocity_offset), lim.qd_max[j]);
      EXPECT_LE(std::abs(d.torque_offset), lim.tau_max[j]);
    }
  }
  r.node->read_status(*st);
  EXPECT_EQ(st->error_frames - err0, 300u);
  EXPECT_EQ(st->bus_off, 100u);
  EXPECT_EQ(st->faults, 0u);
  EXPECT_TRUE(st->all_enabled);
}

}  // namespace
