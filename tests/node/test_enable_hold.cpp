// Enabling drives that take their time: the node in closed loop against simulated drives
// with a holding brake on each axis (node_rig.hpp, per-axis brakes) on the robot's
// rigid-body model under gravity, one drive taking 200 ms from the enable command to
// operation enabled, or one brake releasing 40 ms after its drive's enable. An axis
// already enabled must hold the position latched at its enable, with the gravity
// feedforward from its first enabled cycle, while the others still enable; the robot then
// starts on the trajectory without a step and runs it. Each case prints the cranks'
// drift from their rest position up to the first cycle of the trajectory and the step
// between that position and the first target [mrad].
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "delta/config/trajectory_csv.hpp"
#include "node_rig.hpp"

using namespace delta;
using namespace delta::node;
using namespace delta::node::test;
using control::SupervisorState;

namespace {

/// 1 s at rest at the test trajectory's first pose, then 0.4 s of a quintic move of 20 mm
/// in x (from rest to rest): a start that needs the robot where it rested.
std::string rest_then_move_file(double period) {
  std::vector<model::CartesianSample> v;
  const model::CartesianSample s0 = model::test_trajectory(0.0);
  for (int k = 0; k * period <= 1.4 + 1e-12; ++k) {
    model::CartesianSample s = s0;
    s.t = k * period;
    s.pd.setZero();
    s.pdd.setZero();
    s.phid = s.phidd = 0.0;
    const double u = std::clamp((s.t - 1.0) / 0.4, 0.0, 1.0);
    s.p.x() += 0.02 * u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    v.push_back(s);
  }
  const std::string path = ::testing::TempDir() + "node_rest_then_move.csv";
  EXPECT_TRUE(config::write_trajectory_csv(path, v, true));
  return path;
}

std::string yaml(const char* mode) {
  return std::string("bus: {interface: vcan0, period_us: 4000, enable_timeout_ms: 2000}\n") +
         "drives:\n"
         "  - {node_id: 1, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
         "  - {node_id: 2, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
         "  - {node_id: 3, gear_ratio: 10, torque_limit: 100, heartbeat_ms: 20}\n"
         "  - {node_id: 4, gear_ratio: 10, torque_limit: 5, heartbeat_ms: 20}\n"
         "control: {mode: " + mode + ", computed_torque: {kp: [1600, 1600, 1600, 1600], kd: [80, 80, 80, 80]}}\n"
         "pose_input: {source: file, file: \"" + rest_then_move_file(0.004) + "\"}\n";
}

struct Boot {
  double drift_mrad = 0;      ///< largest |q - q(rest)| of a crank before the trajectory's first cycle
  double step_mrad = 0;       ///< largest |first target - q| of a crank at that cycle
  int enabling_cycles = 0;    ///< cycles in Enabling
  bool started = false;       ///< the first pose was accepted (Running with the stream)
  double moved_m = 0;         ///< the platform's x at the end minus at the start
};

/// Boots the rig with the drive tweak, runs it through the 1.4 s file and reports.
template <typename Tweak>
Boot run(const char* mode, Tweak tweak) {
  Rig r(yaml(mode), model::test_trajectory(0.0), [&](std::size_t i, sim::drives::DriveParams& p) {
    p.brake = true;  // every axis on its own holding brake, released at its drive's enable
    tweak(i, p);
  });
  r.whole_brake = false;
  EXPECT_TRUE(r.set->brakes_supported());
  Boot b;
  model::Vec4 q0;
  for (int j = 0; j < 4; ++j) q0[j] = r.plant->joint(static_cast<std::size_t>(j)).q;
  model::Vec3 p_start;
  EXPECT_TRUE(model::forward_kinematics(r.cfg.robot.params, q0.head<3>(), p_start).ok());
  r.node->request(kRequestStart);
  int running = 0;
  for (int k = 0; k < 1500; ++k) {
    r.step();
    const auto& out = r.node->last_output();
    model::Vec4 q;
    for (int j = 0; j < 4; ++j) q[j] = r.plant->joint(static_cast<std::size_t>(j)).q;
    if (out.state == SupervisorState::Enabling) ++b.enabling_cycles;
    if (out.state == SupervisorState::Running) ++running;
    if (running <= 1) b.drift_mrad = std::max(b.drift_mrad, 1e3 * (q - q0).head<3>().cwiseAbs().maxCoeff());
    if (running == 2) b.step_mrad = 1e3 * (out.diag.target.q - q).head<3>().cwiseAbs().maxCoeff();
    if (out.state == SupervisorState::Stopped || out.state == SupervisorState::Fault) break;
  }
  const auto& st = r.node->controller().stats();
  b.started = r.node->state() == SupervisorState::Stopped &&
              st.event_counts[static_cast<std::size_t>(control::EventCode::StartRejected)] == 0;
  model::Vec4 q;
  for (int j = 0; j < 4; ++j) q[j] = r.plant->joint(static_cast<std::size_t>(j)).q;
  model::Vec3 p_end;
  EXPECT_TRUE(model::forward_kinematics(r.cfg.robot.params, q.head<3>(), p_end).ok());
  b.moved_m = p_end.x() - p_start.x();
  EXPECT_EQ(r.plant->failures(), 0u);
  return b;
}

// How still "held" is. CSP: the drives' own position loops on a latched target with the
// gravity offset (without: the cycle after each enable sags under gravity, 0.06 mrad with
// these drives, and a drive without an integral in its velocity loop follows its own sag).
// CST: the node's computed-torque law at rest, whose torque steps of one per mille of the
// rated torque (0.032 N m at the crank) keep a limit cycle of +-0.05 mrad in Running too.
constexpr double kCspHeldMrad = 0.01;
constexpr double kCstHeldMrad = 0.1;

/// Prints the figures under `what` and checks: held (drift and step within the mode's
/// bound), started and (if `moved`) ran the 20 mm move.
void expect_held(const char* what, const char* mode, const Boot& b, bool moved = true) {
  std::printf("%s: %d cycles enabling, drift before the trajectory %.4f mrad, step to the first target %.4f mrad, "
              "started %s, moved %.4f m in x\n",
              what, b.enabling_cycles, b.drift_mrad, b.step_mrad, b.started ? "yes" : "no", b.moved_m);
  const double held = std::string(mode) == "csp_torque" ? kCspHeldMrad : kCstHeldMrad;
  EXPECT_LT(b.drift_mrad, held) << what;
  EXPECT_LT(b.step_mrad, held) << what;
  EXPECT_TRUE(b.started) << what;
  if (moved) {
    EXPECT_NEAR(b.moved_m, 0.02, 1e-3) << what;
  }
}

auto drive3_in_200ms(bool integral) {
  return [integral](std::size_t i, sim::drives::DriveParams& p) {
    if (!integral) p.ti_velocity = 0.0;
    if (i == 2) p.enable_delay_s = 0.2;
  };
}

}  // namespace

TEST(NodeEnableHold, CspCranksHoldWhileDrive3TakesTwoHundredMillisecondsToEnable) {
  const Boot b = run("csp_torque", drive3_in_200ms(true));
  EXPECT_GE(b.enabling_cycles, 50);  // 200 ms at 4 ms
  expect_held("CSP, drive 3 enabling in 200 ms", "csp_torque", b);
}

// Drives whose velocity loop has no integral (P position, P velocity): what holds an
// enabled crank is the target and the torque offset alone.
TEST(NodeEnableHold, CspCranksWithoutAVelocityIntegralHoldToo) {
  expect_held("CSP, P-P drives, drive 3 enabling in 200 ms", "csp_torque", run("csp_torque", drive3_in_200ms(false)));
}

TEST(NodeEnableHold, CstCranksHoldWhileDrive3TakesTwoHundredMillisecondsToEnable) {
  const Boot b = run("cst_computed_torque", drive3_in_200ms(true));
  EXPECT_GE(b.enabling_cycles, 50);
  expect_held("CST, drive 3 enabling in 200 ms", "cst_computed_torque", b);
}

TEST(NodeEnableHold, ALateBrakeReleaseDoesNotMoveTheRobot) {
  const Boot b = run("csp_torque", [](std::size_t i, sim::drives::DriveParams& p) {
    if (i == 0) p.brake_release_s = 0.04;
    if (i == 1) p.enable_delay_s = 0.1;
  });
  expect_held("CSP, brake 1 released 40 ms after its enable, drive 2 enabling in 100 ms", "csp_torque", b);
}

TEST(NodeEnableHold, ANormalBootDoesNotDriftOrStep) {
  for (const char* mode : {"csp_torque", "cst_computed_torque"})
    expect_held(mode, mode, run(mode, [](std::size_t, sim::drives::DriveParams&) {}));
}
