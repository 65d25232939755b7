// The node in closed loop, in one process: the node on the loopback bus against four
// simulated CiA 402 drives moving the robot's rigid-body model, in lock-step on a
// simulated clock. Boot -> enable -> the report's test trajectory (50)-(52) -> controlled
// stop -> disable, in CSP with computed-torque feedforward and in CST computed torque;
// a drive fault mid-run quick-stops all drives.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "delta/config/trajectory_csv.hpp"
#include "delta/control/ramp_in.hpp"
#include "node_rig.hpp"

using namespace delta;
using namespace delta::node;
using namespace delta::node::test;
using control::SupervisorState;
using State = canopen::cia402::State;

namespace {

/// The test trajectory entered from rest over `ramp` (control/ramp_in.hpp: position, speed
/// and acceleration start at rest at p_test(0) and equal the report's trajectory from
/// t = ramp on), written to a CSV file sampled at `period` over [0, duration].
std::string gentle_trajectory_file(double period, double duration, double ramp = 1.0) {
  std::vector<model::CartesianSample> v;
  const model::CartesianSample s0 = model::test_trajectory(0.0);
  for (int k = 0; k * period <= duration + 1e-12; ++k) {
    const double t = k * period;
    v.push_back(control::ramp_in(model::test_trajectory(t), s0, t, ramp));
  }
  // One file per process: the tests of this file run as parallel processes, each with
  // its own period (a shared name let one read another's trajectory).
  const std::string path =
      ::testing::TempDir() + "node_gentle_trajectory_" + std::to_string(::getpid()) + ".csv";
  EXPECT_TRUE(config::write_trajectory_csv(path, v, true));
  return path;
}

std::string yaml(const char* mode, const char* extra = "", int period_us = 4000) {
  const std::string bus = period_us == 4000 ? "bus: {interface: vcan0, period_us: 4000}\n"
                                            : "bus: {interface: vcan0, fd: true, data_bitrate: 5000000, period_us: " +
                                                  std::to_string(period_us) + "}\n";
  return bus + std::string(
                     "drives:\n") +
         "  - {node_id: 1, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
         "  - {node_id: 2, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
         "  - {node_id: 3, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
         "  - {node_id: 4, gear_ratio: 10, torque_limit: 5, heartbeat_ms: 20}\n"
         "control: {mode: " + mode + ", start: {speed_max: 10}, computed_torque: {kp: [1600, 1600, 1600, 1600], kd: [80, 80, 80, 80]}}\n"
         "pose_input: {source: file, file: \"" + gentle_trajectory_file(1e-6 * period_us, 2.0) + "\"}\n" + extra;
}

struct Tracking {
  double rms_m = 0, max_m = 0;      ///< Cartesian path error
  double rms_rad = 0, max_rad = 0;  ///< crank angle error
  double peak_cmd_Nm = 0;           ///< largest commanded crank torque (CST) or offset (CSP)
  double x_span_m = 0;              ///< range of the desired x: the trajectory was followed
  std::size_t n = 0;
};

/// Runs `cycles` control cycles in Running and compares the desired pose of cycle k
/// (the target for t(k+1)) with the measured pose of cycle k + 2: the setpoint of cycle k
/// acts at the next SYNC, whose feedback the node reads one cycle later.
Tracking track(Rig& r, int cycles) {
  constexpr int kLag = 2;
  std::vector<model::Vec3> p_des;
  std::vector<model::Vec4> q_des;
  Tracking t;
  double s2 = 0, q2 = 0, x_lo = 1e9, x_hi = -1e9;
  double lag_s2[4] = {0, 0, 0, 0};
  for (int k = 0; k < cycles; ++k) {
    r.step();
    const auto& out = r.node->last_output();
    if (out.state != SupervisorState::Running) break;
    p_des.push_back(out.diag.desired.p);
    x_lo = std::min(x_lo, out.diag.desired.p.x());
    x_hi = std::max(x_hi, out.diag.desired.p.x());
    q_des.push_back(out.diag.target.q);
    t.peak_cmd_Nm = std::max(t.peak_cmd_Nm, out.diag.tau_command.head<3>().cwiseAbs().maxCoeff());
    const int j = k - kLag;
    if (j < 5) continue;  // the hold cycle and the first poses
    model::Vec3 p;
    if (!model::forward_kinematics(r.cfg.robot.params, out.diag.actual.q.head<3>(), p).ok()) {
      ADD_FAILURE() << "FK of the measured state failed at cycle " << k;
      break;
    }
    for (int L = 1; L <= 3; ++L) lag_s2[L] += (p - p_des[static_cast<std::size_t>(k - L)]).squaredNorm();
    const double e = (p - p_des[static_cast<std::size_t>(j)]).norm();
    const double eq = (out.diag.actual.q - q_des[static_cast<std::size_t>(j)]).head<3>().cwiseAbs().maxCoeff();
    s2 += e * e;
    q2 += eq * eq;
    t.max_m = std::max(t.max_m, e);
    t.max_rad = std::max(t.max_rad, eq);
    ++t.n;
  }
  t.x_span_m = x_hi - x_lo;
  std::printf("path error RMS against the desired pose 1, 2, 3 cycles earlier: %.3e %.3e %.3e m\n",
              std::sqrt(lag_s2[1] / static_cast<double>(t.n)), std::sqrt(lag_s2[2] / static_cast<double>(t.n)),
              std::sqrt(lag_s2[3] / static_cast<double>(t.n)));
  if (t.n) {
    t.rms_m = std::sqrt(s2 / static_cast<double>(t.n));
    t.rms_rad = std::sqrt(q2 / static_cast<double>(t.n));
  }
  return t;
}

void boot_to_running(Rig& r) {
  r.node->request(kRequestStart);
  ASSERT_TRUE(r.reach(SupervisorState::Running, 1500))
      << "state " << control::state_name(r.node->state()) << ", drive 1 boot "
      << canopen::boot_step_name(r.node->master().status(0).boot);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.node->master().status(i).state, State::OperationEnabled) << i;
    EXPECT_DOUBLE_EQ(r.node->master().status(i).rated_torque_mNm, 3200.0) << "read from 0x6076";
  }
}

/// boot_to_running(), then track() over `cycles`; prints the figures under `what` (`peak`:
/// what peak_cmd_Nm is) and checks that the robot followed the motion (at least 390
/// cycles compared, the desired x spanning more than 0.2 m of the trajectory's +-0.25 m).
Tracking boot_and_track(Rig& r, int cycles, const char* what, const char* peak) {
  boot_to_running(r);
  const Tracking t = track(r, cycles);
  std::printf("%s: path error RMS %.3e m, max %.3e m; crank RMS %.3e rad, max %.3e rad; %s %.2f N m "
              "(%zu cycles)\n",
              what, t.rms_m, t.max_m, t.rms_rad, t.max_rad, peak, t.peak_cmd_Nm, t.n);
  EXPECT_GE(t.n, 390u);
  EXPECT_GT(t.x_span_m, 0.2) << "the robot followed the trajectory (x spans +-0.25 m)";
  return t;
}

void stop_and_disable(Rig& r) {
  r.node->request(kRequestShutdown);
  ASSERT_TRUE(r.reach(SupervisorState::Idle, 500)) << control::state_name(r.node->state());
  for (int k = 0; k < 10; ++k) r.step();  // the drives follow the shutdown controlword
  for (std::size_t i = 0; i < 4; ++i) {
    const State s = r.node->master().status(i).state;
    EXPECT_TRUE(s == State::ReadyToSwitchOn || s == State::SwitchOnDisabled) << i << ": " << canopen::cia402::state_name(s);
  }
  const std::vector<SupervisorState> expected = {SupervisorState::Idle,     SupervisorState::Booting,
                                                 SupervisorState::Enabling, SupervisorState::Running,
                                                 SupervisorState::Stopping, SupervisorState::Stopped,
                                                 SupervisorState::Idle};
  EXPECT_EQ(r.states, expected);
  EXPECT_EQ(r.plant->failures(), 0u);
}

}  // namespace

TEST(NodeClosedLoop, CspComputedTorqueFeedforwardTracksTheTestTrajectory) {
  Rig r(yaml("csp_torque"), model::test_trajectory(0.0));
  // 1.6 s of the trajectory at 250 Hz
  const Tracking t = boot_and_track(r, 400, "CSP + computed-torque feedforward", "peak torque offset");
  // Measured 1.37 mm RMS, 2.71 mm max at 250 Hz: the simulated drives' own position and
  // velocity loops (8 kHz) with the node's velocity and torque offsets.
  EXPECT_LT(t.rms_m, 2e-3);
  EXPECT_LT(t.max_m, 4e-3);
  EXPECT_GT(t.peak_cmd_Nm, 20.0) << "the feedforward reached the bus";
  stop_and_disable(r);
}

TEST(NodeClosedLoop, CstComputedTorqueTracksTheTestTrajectory) {
  Rig r(yaml("cst_computed_torque", "", 1000), model::test_trajectory(0.0));
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(r.cfg.master.drives[i].mode, canopen::cia402::kModeCst);
  const Tracking t = boot_and_track(r, 1600, "CST computed torque", "peak torque");
  // Measured 10.5 mm RMS, 19.6 mm max at 1 kHz on CAN FD. The node closes the loop over
  // the bus: the law compares the target for t(k+1) with feedback sampled at t(k-1)
  // (two periods of delay), which bounds what computed torque achieves here.
  EXPECT_LT(t.rms_m, 2e-2);
  EXPECT_LT(t.max_m, 4e-2);
  EXPECT_LT(t.peak_cmd_Nm, 100.0) << "within the drives' torque limit";
  stop_and_disable(r);
}

TEST(NodeClosedLoop, BaselineWithoutFeedforwardTracksWorse) {
  Rig a(yaml("csp_none"), model::test_trajectory(0.0));
  boot_to_running(a);
  const Tracking none = track(a, 400);
  Rig b(yaml("csp_torque"), model::test_trajectory(0.0));
  boot_to_running(b);
  const Tracking ff = track(b, 400);
  std::printf("path error RMS: no feedforward %.3e m, computed-torque feedforward %.3e m (ratio %.1f)\n",
              none.rms_m, ff.rms_m, none.rms_m / ff.rms_m);
  EXPECT_GT(none.rms_m, 5.0 * ff.rms_m);
}

TEST(NodeClosedLoop, DriveFaultMidRunQuickStopsAllDrives) {
  // Drive 3 faults 1.2 s after the drives started, during the motion (communication clock since the drives started).
  Rig r(yaml("csp_torque"), model::test_trajectory(0.0), [](std::size_t i, sim::drives::DriveParams& p) {
    if (i == 2) p.faults.fault_at_s = 1.2;
  });
  boot_to_running(r);
  ASSERT_TRUE(r.reach(SupervisorState::Fault, 600)) << control::state_name(r.node->state());
  const auto& out = r.node->last_output();
  bool saw_fault_event = false;
  for (std::size_t k = 0; k < out.events.size; ++k)
    if (out.events.items[k].code == control::EventCode::DriveFault && out.events.items[k].index == 2) saw_fault_event = true;
  EXPECT_TRUE(saw_fault_event);
  for (const auto& d : out.drives) EXPECT_EQ(d.command, control::DriveCommand::QuickStop);
  for (int k = 0; k < 50; ++k) r.step();  // the node stays up and keeps cycling
  EXPECT_EQ(r.node->state(), SupervisorState::Fault);
  const auto& m = r.node->master();
  EXPECT_TRUE(m.status(2).has_emcy);
  EXPECT_EQ(m.status(2).last_emcy.error_code, 0x2310);
  EXPECT_EQ(m.status(2).state, State::Fault);
  for (std::size_t i : {0u, 1u, 3u}) {
    const State s = m.status(i).state;
    EXPECT_TRUE(s == State::QuickStopActive || s == State::SwitchOnDisabled) << i << ": " << canopen::cia402::state_name(s);
  }
  NodeStatus st;
  r.node->read_status(st);
  EXPECT_EQ(st.state, SupervisorState::Fault);
  EXPECT_EQ(st.faults, 1u);
  EXPECT_TRUE(st.drives[2].has_emcy);
  // reset: fault reset -> Idle
  r.node->request(kRequestReset);
  EXPECT_TRUE(r.reach(SupervisorState::Idle, 50));
}

TEST(NodeClosedLoop, BuiltInPickPlaceSourceRunsTheCycleAndEndsAtRest) {
  // pose_input.source: pick_place, two cycles (0.8 s at 250 Hz), a shape of its own
  const std::string pp = "pose_input: {source: pick_place, duration: 0.8, pick_place: {center: [0.01, 0.02, -0.8], "
                         "direction_deg: 90, width: 0.3, height: 0.03}}\n";
  std::string text = yaml("csp_torque");
  text = text.substr(0, text.find("pose_input:")) + pp;
  model::PickPlaceShape shape;
  shape.center = model::Vec3(0.01, 0.02, -0.8);
  shape.direction_deg = 90.0;
  shape.width = 0.3;
  shape.height = 0.03;
  Rig r(text, model::pick_place(shape, 0.0));
  ASSERT_EQ(r.cfg.pose.source, PoseInputKind::PickPlace);
  boot_to_running(r);
  double y_lo = 1e9, y_hi = -1e9, z_hi = -1e9, worst = 0.0;
  int running = 0;
  std::vector<model::Vec3> des;
  for (int k = 0; k < 400 && r.node->state() == SupervisorState::Running; ++k) {
    r.step();
    const auto& out = r.node->last_output();
    if (out.state != SupervisorState::Running) break;
    ++running;
    des.push_back(out.diag.desired.p);
    y_lo = std::min(y_lo, out.diag.desired.p.y());
    y_hi = std::max(y_hi, out.diag.desired.p.y());
    z_hi = std::max(z_hi, out.diag.desired.p.z());
    // the desired pose of cycle k is the cycle's sample for that cycle's time
    EXPECT_NEAR(out.diag.desired.p.x(), 0.01, 1e-12);
    if (des.size() > 4) {
      model::Vec3 p;
      ASSERT_TRUE(model::forward_kinematics(r.cfg.robot.params, out.diag.actual.q.head<3>(), p).ok());
      worst = std::max(worst, (p - des[des.size() - 3]).norm());
    }
  }
  // 0.8 s of samples (201), then the end of the source rides the gap for
  // control.stop.stale_cycles - 1 = 2 cycles before it stops, at rest: stopped at once
  EXPECT_EQ(running, 201 + 2);
  EXPECT_NEAR(y_hi - y_lo, 0.3, 1e-9) << "pick to place along y";
  EXPECT_NEAR(z_hi, -0.8 + 0.03, 1e-9) << "the lift";
  std::printf("pick-and-place built-in source: largest path error %.3e m\n", worst);
  EXPECT_LT(worst, 2e-3);
  ASSERT_TRUE(r.reach(SupervisorState::Stopped, 10));
  const std::vector<SupervisorState> expected = {SupervisorState::Idle, SupervisorState::Booting,
                                                 SupervisorState::Enabling, SupervisorState::Running,
                                                 SupervisorState::Stopped};
  EXPECT_EQ(r.states, expected) << "ends at rest: no controlled stop to ride";
}
