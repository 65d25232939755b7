// Supervisor: the bad inputs and faults at the pure level, the controlled stop,
// the output guard, and the invariant that nothing non-finite or out of limits is ever
// emitted, for random inputs including NaN.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <limits>
#include <random>

#include "control_rig.hpp"

using namespace delta::control;
using namespace delta::control::test;

namespace {

constexpr double kDt = 2e-3;

/// Running on the bus-fed test trajectory for n cycles with a perfect plant.
void run_stream(Rig& r, const PoseSource& src, std::uint64_t n) {
  r.bring_up_at_start(src);
  for (std::uint64_t j = 0; j < n; ++j) {
    r.send_pose(src, j);
    r.step();
    ASSERT_EQ(r.out.state, SupervisorState::Running) << j;
    r.plant_follows();
  }
}

/// The default rig streaming the 2 s test trajectory at kDt.
struct StreamRig : Rig {
  const TestTrajectorySource src{kDt, 0.0, 2.0};

  /// make(), then n cycles of run_stream().
  void run(std::uint64_t n) {
    make();
    run_stream(*this, src, n);
  }
};

}  // namespace

TEST(StopPath, DeceleratesAlongTheLastDirection) {
  CartesianSample s0;
  s0.p = Vec3(0.1, -0.05, -0.8);
  s0.pd = Vec3(3.0, 4.0, 0.0);  // 5 m/s
  s0.pdd = Vec3(100.0, 0.0, 0.0);
  s0.phi = 1.0;
  s0.phid = -2.0;
  StopConfig c;
  c.decel = 50.0;
  c.phi_decel = 100.0;
  CartesianSample s;
  EXPECT_FALSE(stop_sample(s0, c, 0.05, s));
  EXPECT_NEAR(s.pd.norm(), 2.5, 1e-12);
  EXPECT_NEAR((s.pd.normalized() - s0.pd.normalized()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((s.p - s0.p).norm(), 5.0 * 0.05 - 25.0 * 0.05 * 0.05, 1e-12);
  EXPECT_NEAR(s.pdd.norm(), 50.0, 1e-12);
  EXPECT_NEAR(s.phid, 0.0, 1e-12);  // 2 rad/s at 100 rad/s^2: stopped after 20 ms
  EXPECT_NEAR(s.phi, 1.0 - 0.5 * 2.0 * 0.02, 1e-12);
  EXPECT_TRUE(stop_sample(s0, c, 0.2, s));
  EXPECT_EQ(s.pd, Vec3::Zero());
  EXPECT_NEAR((s.p - s0.p).norm(), 25.0 / 100.0, 1e-12);  // v^2 / 2a
}

TEST(Guard, RandomValuesComeOutFiniteAndWithinLimits) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const JointLimits L;
  const double special[] = {std::nan(""), INFINITY, -INFINITY, 1e300, -1e300, 0.0};
  auto pick = [&](double scale) {
    const int k = static_cast<int>(rng() % 8);
    return k < 6 && (rng() % 4 == 0) ? special[k] : scale * u(rng);
  };
  for (int n = 0; n < 100000; ++n) {
    LawOutput o;
    Vec4 prev;
    for (int j = 0; j < 4; ++j) {
      o.position[j] = pick(5.0);
      o.velocity_offset[j] = pick(100.0);
      o.torque_offset[j] = pick(400.0);
      o.torque[j] = pick(400.0);
      prev[j] = pick(2.0);
    }
    guard_setpoints(L, kDt, prev, o);
    for (int j = 0; j < 4; ++j) {
      ASSERT_TRUE(std::isfinite(o.position[j]) && std::isfinite(o.velocity_offset[j]) &&
                  std::isfinite(o.torque_offset[j]) && std::isfinite(o.torque[j]));
      ASSERT_GE(o.position[j], L.q_min[j]);
      ASSERT_LE(o.position[j], L.q_max[j]);
      ASSERT_LE(std::abs(o.velocity_offset[j]), L.qd_max[j]);
      ASSERT_LE(std::abs(o.torque_offset[j]), L.tau_max[j]);
      ASSERT_LE(std::abs(o.torque[j]), L.tau_max[j]);
      if (std::isfinite(prev[j]) && prev[j] >= L.q_min[j] && prev[j] <= L.q_max[j]) {
        ASSERT_LE(std::abs(o.position[j] - prev[j]), L.qd_max[j] * kDt * (1 + 1e-12));
      }
    }
  }
}

TEST(Supervisor, StreamStopsControlledStopAlongThePath) {
  StreamRig r;
  r.run(400);
  const CartesianSample last = r.out.diag.desired;
  const double v0 = last.pd.norm();
  ASSERT_GT(v0, 1.0);
  // The stream stops: ride through stale_cycles - 1 gaps, then stop.
  int k = 0;
  for (; k < 10 && r.out.state == SupervisorState::Running; ++k) {
    r.step();
    r.plant_follows();
  }
  EXPECT_EQ(k, static_cast<int>(r.cfg.stop.stale_cycles));
  EXPECT_EQ(r.out.state, SupervisorState::Stopping);
  EXPECT_EQ(r.event_count(EventCode::PoseStale), 1u);
  const CartesianSample first = r.out.diag.desired;
  const Vec3 u = first.pd.normalized();
  double prev_speed = first.pd.norm();
  int cycles = 0;
  while (r.out.state == SupervisorState::Stopping && cycles < 1000) {
    r.step();
    r.plant_follows();
    ++cycles;
    const CartesianSample& s = r.out.diag.desired;
    EXPECT_LE(s.pd.norm(), prev_speed + 1e-12);
    EXPECT_NEAR((s.p - first.p).cross(u).norm(), 0.0, 1e-9);  // on the line
    prev_speed = s.pd.norm();
    expect_all_commands(r.out, DriveCommand::Enable);
  }
  EXPECT_EQ(r.out.state, SupervisorState::Stopped);
  EXPECT_TRUE(has_event(r.out, EventCode::StopComplete));
  // v0 / decel seconds, to a cycle.
  EXPECT_NEAR(cycles * kDt, first.pd.norm() / r.cfg.stop.decel, 2 * kDt);
  const Vec4 held = drive_values(r.out, &DriveSetpoint::position);
  for (int n = 0; n < 20; ++n) {
    r.step();
    for (std::size_t j = 0; j < kDrives; ++j)
      ASSERT_EQ(r.out.drives[j].position, held[static_cast<Eigen::Index>(j)]);
  }
}

TEST(Supervisor, PoseJumpStopsImmediately) {
  StreamRig r;
  r.run(100);
  r.send_pose(r.src, 100);
  r.in.pose.sample.p.y() += 0.02;
  r.step();
  EXPECT_TRUE(has_event(r.out, EventCode::PoseJump));
  EXPECT_EQ(r.out.state, SupervisorState::Stopping);
}

TEST(Supervisor, NaNInAPoseFrameStops) {
  StreamRig r;
  r.run(100);
  // Through the real frame path: NaN -> "not available" on the wire -> NaN decoded.
  PoseMessage m;
  r.src.sample(100, m);
  m.counter = 100;
  m.sample.p.z() = std::nan("");
  const PoseFrameLayout L{};
  std::array<CanFrame, 5> f{};
  PoseEncodeStatus st{};
  const std::size_t n = encode_pose(L, m, f, st);
  PoseFrameAssembler as(L);
  for (std::size_t i = 0; i < n; ++i) as.push(f[i]);
  std::uint64_t rx = 0;
  ASSERT_EQ(as.take(r.in.pose, rx), PoseAssembleStatus::Complete);
  r.in.has_pose = true;
  r.step();
  EXPECT_TRUE(has_event(r.out, EventCode::PoseNonFinite));
  EXPECT_EQ(r.out.state, SupervisorState::Stopping);
  for (const auto& d : r.out.drives) EXPECT_TRUE(std::isfinite(d.position));
}

namespace {

/// A stream straight down at `speed` [m/s] beyond the rods' reach, into the controller
/// until it leaves Running and a little longer; whether a target was reported unreachable.
bool descend_beyond_reach(Rig& r, double speed) {
  CartesianSample s0;
  s0.p = Vec3(0.0, 0.0, -0.7556);
  r.bring_up(joints_at(r.P, s0));
  bool unreachable = false;
  for (std::uint64_t j = 0; j < 1000 && r.out.state == SupervisorState::Running; ++j) {
    PoseMessage m;
    m.counter = static_cast<std::uint16_t>(j % 256);
    m.has_velocity = true;
    m.sample.p = s0.p - Vec3(0, 0, speed * kDt * static_cast<double>(j));
    m.sample.pd = Vec3(0, 0, -speed);
    r.in.pose = m;
    r.in.has_pose = true;
    r.step();
    r.plant_follows();
    unreachable |= has_event(r.out, EventCode::TargetUnreachable) || has_event(r.out, EventCode::TargetSingular);
  }
  for (int k = 0; k < 100 && r.out.state == SupervisorState::Stopping; ++k) {
    r.step();
    r.plant_follows();
  }
  return unreachable;
}

}  // namespace

TEST(Supervisor, UnreachableTargetStops) {
  Rig r;
  r.cfg.limits.workspace.box_min.z() = -3.0;  // let the stream reach beyond the rods
  r.cfg.limits.joint.q_max = Vec4(3.0, 3.0, 3.0, 100.0);
  r.cfg.stop.decel = 200.0;
  r.make();
  // down at 5 m/s: the stop path from the last reachable target runs 62 mm further down
  // (v^2 / 2 decel), so it cannot be followed either: quick stop.
  EXPECT_TRUE(descend_beyond_reach(r, 5.0));
  EXPECT_TRUE(faulted(r.out, EventCode::StopFallback, DriveCommand::QuickStop));
  for (const auto& d : r.out.drives) EXPECT_TRUE(std::isfinite(d.position));
}

TEST(Supervisor, UnreachableTargetAheadStopsAlongThePath) {
  // Drives that interpolate (linear, the default) get targets a period ahead of the pose:
  // at 0.5 m/s the unreachable pose is seen a period (1 mm) before the robot would be
  // there, and the stop from the last reachable target (0.6 mm at 200 m/s^2) stays within
  // reach: a controlled stop, no quick stop.
  Rig r;
  r.cfg.limits.workspace.box_min.z() = -3.0;
  r.cfg.limits.joint.q_max = Vec4(3.0, 3.0, 3.0, 100.0);
  r.cfg.stop.decel = 200.0;
  r.make();
  EXPECT_TRUE(descend_beyond_reach(r, 0.5));
  EXPECT_EQ(r.out.state, SupervisorState::Stopped);
  EXPECT_EQ(r.event_count(EventCode::StopFallback), 0u);
  expect_all_commands(r.out, DriveCommand::Enable);
}

TEST(Supervisor, TargetOutsideJointLimitsStopsBeforeTheLimit) {
  Rig r;
  r.cfg.limits.joint.q_min = Vec4(-0.9, -0.9, -0.9, -100.0);
  r.cfg.limits.joint.q_max = Vec4(0.3, 0.3, 0.3, 100.0);
  r.make();
  CartesianSample s0;
  s0.p = Vec3(0.0, 0.0, -0.7556);
  r.bring_up(joints_at(r.P, s0));
  for (std::uint64_t j = 0; j < 2000 && r.out.state == SupervisorState::Running; ++j) {
    PoseMessage m;
    m.counter = static_cast<std::uint16_t>(j % 256);
    m.sample.p = s0.p - Vec3(0, 0, 0.05 * kDt * static_cast<double>(j));
    r.in.pose = m;
    r.in.has_pose = true;
    r.step();
    r.plant_follows();
  }
  EXPECT_EQ(r.event_count(EventCode::JointLimit), 1u);
  EXPECT_NE(r.out.state, SupervisorState::Running);
  for (const auto& d : r.out.drives) EXPECT_LE(d.position, 0.3);
}

TEST(Supervisor, DriveFaultMidTrajectoryQuickStopsAll) {
  StreamRig r;
  r.run(200);
  r.send_pose(r.src, 200);
  r.in.drives[2].state = State::Fault;
  r.step();
  EXPECT_TRUE(faulted(r.out, EventCode::DriveFault, DriveCommand::QuickStop, 2));
  EXPECT_FALSE(r.out.setpoints_active);
  // Stays in Fault until reset; the reset is sent once, then Idle disables.
  for (int k = 0; k < 5; ++k) {
    r.step();
    EXPECT_EQ(r.out.state, SupervisorState::Fault);
  }
  r.in.drives[2].state = State::SwitchOnDisabled;
  r.in.cmd.reset = true;
  r.step();
  EXPECT_EQ(r.out.state, SupervisorState::Idle);
  expect_all_commands(r.out, DriveCommand::FaultReset);
  r.step();
  expect_all_commands(r.out, DriveCommand::Disable);
}

TEST(Supervisor, DriveDroppingOutOfOperationEnabledQuickStops) {
  StreamRig r;
  r.run(50);
  r.send_pose(r.src, 50);
  r.in.drives[1].state = State::SwitchOnDisabled;
  r.step();
  EXPECT_TRUE(faulted(r.out, EventCode::DriveFault, DriveCommand::QuickStop, 1));
}

TEST(Supervisor, LostHeartbeatQuickStopsAll) {
  StreamRig r;
  r.run(50);
  r.send_pose(r.src, 50);
  r.in.drives[3].heartbeat_ok = false;
  r.step();
  EXPECT_TRUE(faulted(r.out, EventCode::HeartbeatLost, DriveCommand::QuickStop, 3));
}

TEST(Supervisor, LostFeedbackDisables) {
  StreamRig r;
  r.run(50);
  for (std::uint32_t k = 0; k <= r.cfg.feedback_timeout_cycles; ++k) {
    ASSERT_EQ(r.out.state, SupervisorState::Running) << k;
    r.send_pose(r.src, 50 + k);
    r.in.drives[0].fresh = false;
    r.step();
    r.plant_follows();
  }
  EXPECT_TRUE(faulted(r.out, EventCode::FeedbackLost, DriveCommand::Disable, 0));
}

// A drive that sends no TPDO while the bus boots (pre-operational) and its first one a
// cycle after enabling began: the boot's cycles do not count as lost feedback; feedback
// missing for longer than the time-out once enabling runs still disables.
TEST(Supervisor, FeedbackBeforeEnablingIsNotCountedAsLost) {
  for (const std::uint32_t late : {1u, 5u}) {
    Rig r;
    r.make();
    const Vec4 q0 = joints_at(r.P, delta::model::test_trajectory(0.0));
    r.set_actual(q0, Vec4::Zero(), State::SwitchOnDisabled);
    r.in.drives[2].fresh = false;
    r.in.cmd.start = true;
    r.step();
    for (int k = 0; k < 100; ++k) {
      r.in.drives[2].fresh = false;
      r.step();
      ASSERT_EQ(r.out.state, SupervisorState::Booting) << k;
    }
    r.in.bus_ready = true;
    r.in.drives[2].fresh = false;
    r.step();
    ASSERT_EQ(r.out.state, SupervisorState::Enabling);
    for (std::uint32_t k = 0; k < late; ++k) {
      r.in.drives[2].fresh = false;
      r.step();
    }
    if (late <= r.cfg.feedback_timeout_cycles) {
      EXPECT_EQ(r.out.state, SupervisorState::Enabling);
      EXPECT_FALSE(has_event(r.out, EventCode::FeedbackLost));
      r.set_actual(q0, Vec4::Zero(), State::OperationEnabled);
      r.step();
      EXPECT_EQ(r.out.state, SupervisorState::Running);
    } else {
      EXPECT_EQ(r.out.state, SupervisorState::Fault);
      EXPECT_EQ(r.event_count(EventCode::FeedbackLost), 1u);
    }
  }
}

TEST(Supervisor, DriveThatNeverEnablesTimesOut) {
  Rig r;
  r.cfg.enable_timeout_cycles = 100;
  r.make();
  const Vec4 q0 = joints_at(r.P, delta::model::test_trajectory(0.0));
  r.set_actual(q0, Vec4::Zero(), State::SwitchOnDisabled);
  r.in.cmd.start = true;
  r.step();
  r.in.bus_ready = true;
  r.step();
  ASSERT_EQ(r.out.state, SupervisorState::Enabling);
  r.set_actual(q0, Vec4::Zero(), State::OperationEnabled);
  r.in.drives[1].state = State::SwitchedOn;  // drive 1 never gets there
  int k = 0;
  while (r.out.state == SupervisorState::Enabling && k < 1000) {
    r.step();
    ++k;
  }
  EXPECT_EQ(k, 100);
  EXPECT_TRUE(faulted(r.out, EventCode::EnableTimeout, DriveCommand::Disable, 1));
}

TEST(Supervisor, BusThatNeverBecomesReadyTimesOut) {
  Rig r;
  r.cfg.boot_timeout_cycles = 10;
  r.make();
  r.set_actual(Vec4::Zero(), Vec4::Zero(), State::SwitchOnDisabled);
  r.in.cmd.start = true;
  for (int k = 0; k < 20; ++k) r.step();
  EXPECT_EQ(r.out.state, SupervisorState::Fault);
  EXPECT_EQ(r.event_count(EventCode::BootTimeout), 1u);
}

TEST(Supervisor, StopCommandThenShutdown) {
  StreamRig r;
  r.run(100);
  r.in.cmd.shutdown = true;  // as on SIGTERM: controlled stop first, then disable
  std::uint64_t j = 100;
  r.send_pose(r.src, j++);
  r.step();
  EXPECT_EQ(r.out.state, SupervisorState::Stopping);
  int k = 0;
  while (r.out.state != SupervisorState::Idle && k < 2000) {
    r.send_pose(r.src, j++);  // poses keep coming; they are ignored while stopping
    r.step();
    r.plant_follows();
    ++k;
  }
  EXPECT_EQ(r.out.state, SupervisorState::Idle);
  expect_all_commands(r.out, DriveCommand::Disable);
  EXPECT_EQ(r.event_count(EventCode::StopComplete), 1u);
}

TEST(Supervisor, TorqueLimitSaturateOrStop) {
  for (LimitAction act : {LimitAction::Saturate, LimitAction::Stop}) {
    Rig r;
    r.cfg.mode = ControlMode::CspTorque;
    r.cfg.limits.joint.tau_max = Vec4(20.0, 20.0, 20.0, 1.0);  // the trajectory needs ~56 N m
    r.cfg.limits.joint.torque_action = act;
    r.make();
    const TestTrajectorySource src(kDt, 0.0, 3.0);
    r.bring_up_at_start(src);
    bool hit = false;
    std::uint64_t j = 0;
    for (; j < src.size() && r.out.state == SupervisorState::Running; ++j) {
      r.send_pose(src, j);
      r.step();
      r.plant_follows();
      hit |= has_event(r.out, EventCode::TorqueLimit);
      for (const auto& d : r.out.drives) ASSERT_LE(std::abs(d.torque_offset), 20.0);
    }
    EXPECT_TRUE(hit);
    if (act == LimitAction::Saturate) {
      EXPECT_EQ(r.out.state, SupervisorState::Running);
      EXPECT_EQ(j, src.size());
    } else {
      EXPECT_EQ(r.out.state, SupervisorState::Stopping);
    }
  }
}

TEST(Supervisor, VelocityLimitSaturates) {
  Rig r;
  r.cfg.mode = ControlMode::CspVelocity;
  r.cfg.limits.joint.qd_max = Vec4(15.0, 15.0, 15.0, 60.0);
  r.make();
  const TestTrajectorySource src(kDt, 0.0, 2.0);
  r.bring_up_at_start(src);
  bool hit = false;
  for (std::uint64_t j = 0; j < src.size(); ++j) {
    r.send_pose(src, j);
    r.step();
    r.plant_follows();
    hit |= has_event(r.out, EventCode::VelocityLimit);
    for (const auto& d : r.out.drives) ASSERT_LE(std::abs(d.velocity_offset), 60.0);
    for (std::size_t i = 0; i < 3; ++i) ASSERT_LE(std::abs(r.out.drives[i].velocity_offset), 15.0);
  }
  EXPECT_TRUE(hit);
}

// Random inputs of every kind, NaN included: what leaves the cycle is always finite and
// within the limits; between consecutive active cycles the position step is bounded.
TEST(Supervisor, InvariantNothingUnsafeIsEverEmitted) {
  for (ControlMode mode : {ControlMode::CspTorque, ControlMode::CstPd, ControlMode::CstComputedTorque}) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      Rig r;
      r.cfg.mode = mode;
      r.cfg.enable_timeout_cycles = 50;
      r.cfg.boot_timeout_cycles = 50;
      // The stream runs on while the drives enable: accept a start a few samples away.
      r.cfg.start_position_tolerance = 0.05;
      r.make();
      std::mt19937_64 rng(seed * 1000 + static_cast<std::uint64_t>(mode));
      std::uniform_real_distribution<double> u(0.0, 1.0);
      const TestTrajectorySource src(kDt, 0.0, 10.0);
      const auto& L = r.cfg.limits.joint;
      bool prev_active = false;
      Vec4 prev = Vec4::Zero();
      int active_cycles = 0, following = 0;
      std::uint64_t j = 0;
      const State states[] = {State::OperationEnabled, State::OperationEnabled, State::OperationEnabled,
                              State::SwitchedOn, State::Fault, State::SwitchOnDisabled};
      auto weird = [&](double v) {
        const double x = u(rng);
        if (x < 0.002) return std::nan("");
        if (x < 0.003) return std::numeric_limits<double>::infinity();
        if (x < 0.004) return -1e9;
        if (x < 0.008) return v + 0.3 * (u(rng) - 0.5);
        return v;
      };
      for (int k = 0; k < 4000; ++k) {
        // commands
        r.in.cmd.start = u(rng) < 0.05;
        r.in.cmd.stop = u(rng) < 0.005;
        r.in.cmd.shutdown = u(rng) < 0.01;
        r.in.cmd.reset = u(rng) < 0.02;
        r.in.bus_ready = u(rng) < 0.95;
        // feedback: mostly the perfect plant, sometimes garbage or faults
        // While the drives are off, the robot sits where the stream is (so that it can
        // start following); while on, it is where it was commanded.
        PoseMessage here;
        src.sample(j % src.size(), here);
        const Vec4 q_stream = joints_at(r.P, here.sample);
        for (std::size_t i = 0; i < kDrives; ++i) {
          auto& d = r.in.drives[i];
          d.position = weird(r.out.setpoints_active ? r.out.drives[i].position
                                                    : q_stream[static_cast<Eigen::Index>(i)]);
          d.velocity = weird(r.out.diag.target.qd[static_cast<Eigen::Index>(i)]);
          d.fresh = u(rng) < 0.995;
          d.heartbeat_ok = u(rng) < 0.9995;
          d.state = u(rng) < 0.998 ? State::OperationEnabled : states[rng() % 6];
        }
        // poses: the trajectory, sometimes missing, jumping, NaN, repeated
        if (u(rng) < 0.9) {
          PoseMessage m;
          if (!src.sample(j % src.size(), m)) src.sample(0, m);
          m.counter = static_cast<std::uint16_t>(j % 256);
          m.sample.p.x() = weird(m.sample.p.x());
          m.sample.pd.z() = weird(m.sample.pd.z());
          m.sample.pdd.y() = weird(m.sample.pdd.y());
          m.sample.phidd = weird(m.sample.phidd);
          r.in.pose = m;
          r.in.has_pose = true;
          if (u(rng) < 0.97) ++j;
        } else {
          r.in.has_pose = false;
          ++j;
        }
        r.c->step(r.in, r.out);
        bool active = r.out.setpoints_active;
        for (std::size_t i = 0; i < kDrives; ++i) {
          const auto ii = static_cast<Eigen::Index>(i);
          const auto& d = r.out.drives[i];
          ASSERT_TRUE(std::isfinite(d.position) && std::isfinite(d.velocity_offset) &&
                      std::isfinite(d.torque_offset) && std::isfinite(d.torque))
              << mode_name(mode) << " seed " << seed << " k " << k;
          ASSERT_GE(d.position, L.q_min[ii]);
          ASSERT_LE(d.position, L.q_max[ii]);
          ASSERT_LE(std::abs(d.velocity_offset), L.qd_max[ii]);
          ASSERT_LE(std::abs(d.torque_offset), L.tau_max[ii]);
          ASSERT_LE(std::abs(d.torque), L.tau_max[ii]);
          if (active && prev_active) {
            ASSERT_LE(std::abs(d.position - prev[ii]), L.qd_max[ii] * kDt * (1 + 1e-12));
          }
          if (!active) {
            ASSERT_EQ(d.velocity_offset, 0.0);
            // Enabling holds at rest: the gravity feedforward (within the limits, above);
            // every other inactive state sends no torque at all.
            if (r.out.state != SupervisorState::Enabling) {
              ASSERT_EQ(d.torque_offset, 0.0);
              ASSERT_EQ(d.torque, 0.0);
            }
          }
          prev[ii] = d.position;
        }
        if (r.out.state == SupervisorState::Fault) {
          const DriveCommand c = r.out.drives[0].command;
          ASSERT_TRUE(c == DriveCommand::QuickStop || c == DriveCommand::Disable);
        }
        prev_active = active;
        active_cycles += active ? 1 : 0;
        following += (r.out.state == SupervisorState::Running && r.out.diag.desired.pd.norm() > 0.0) ? 1 : 0;
      }
      // The random walk must exercise the motion states, not only Idle and Fault.
      EXPECT_GT(active_cycles, 200) << mode_name(mode) << " seed " << seed;
      EXPECT_GT(following, 50) << mode_name(mode) << " seed " << seed;
    }
  }
}
