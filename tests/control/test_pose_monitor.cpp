// Pose stream monitor: each condition on its own, on a stream of the test trajectory.
#include <gtest/gtest.h>

#include <cmath>

#include "delta/control/pose_monitor.hpp"
#include "delta/control/pose_source.hpp"

using namespace delta::control;

namespace {

constexpr double kDt = 2e-3;

PoseMonitorConfig cfg() {
  PoseMonitorConfig c;
  c.period = kDt;
  return c;
}

PoseMessage traj(std::uint64_t j) {
  TestTrajectorySource src(kDt, 1.0);
  PoseMessage m;
  EXPECT_TRUE(src.sample(j, m));
  m.counter = static_cast<std::uint16_t>(j % 256);
  return m;
}

}  // namespace

TEST(PoseMonitor, CleanStreamHasNoFlags) {
  PoseMonitor mon(cfg());
  for (std::uint64_t j = 0; j < 3000; ++j) {
    const PoseMessage m = traj(j);
    const PoseCheck c = mon.check(&m, 0, 0);
    ASSERT_TRUE(c.usable()) << j << " flags " << c.flags;
    if (j > 0) {
      ASSERT_EQ(c.flags, 0) << j;
    }
  }
  EXPECT_EQ(mon.counters().usable, 3000u);
  EXPECT_EQ(mon.counters().jumps, 0u);
}

TEST(PoseMonitor, Missing) {
  PoseMonitor mon(cfg());
  const PoseMessage m = traj(0);
  mon.check(&m, 0, 0);
  const PoseCheck c = mon.check(nullptr, 0, 0);
  EXPECT_EQ(c.flags, kPoseMissing);
  EXPECT_FALSE(c.usable());
  mon.check(nullptr, 0, 0);
  EXPECT_EQ(mon.counters().consecutive_unusable, 2u);
  EXPECT_EQ(mon.counters().missing, 2u);
  // The stream resumes two cycles later: counter skip of 2, still usable.
  const PoseMessage m3 = traj(3);
  const PoseCheck c3 = mon.check(&m3, 0, 0);
  EXPECT_TRUE(c3.usable());
  EXPECT_EQ(c3.flags, kPoseSkipped);
  EXPECT_EQ(c3.skipped, 2u);
  EXPECT_EQ(mon.counters().consecutive_unusable, 0u);
}

TEST(PoseMonitor, LateIsUsableButFlagged) {
  PoseMonitor mon(cfg());
  const PoseMessage m = traj(0);
  const std::uint64_t sync = 1'000'000'000;
  EXPECT_EQ(mon.check(&m, sync + 100'000, sync).flags & kPoseLate, 0);
  const PoseMessage m1 = traj(1);
  const PoseCheck c = mon.check(&m1, sync + 600'000, sync);
  EXPECT_TRUE(c.flags & kPoseLate);
  EXPECT_TRUE(c.usable());
  EXPECT_NEAR(c.delay_s, 6e-4, 1e-12);
}

TEST(PoseMonitor, RepeatedAndOutOfOrder) {
  PoseMonitor mon(cfg());
  const PoseMessage m5 = traj(5), m6 = traj(6);
  mon.check(&m5, 0, 0);
  mon.check(&m6, 0, 0);
  const PoseCheck r = mon.check(&m6, 0, 0);
  EXPECT_TRUE(r.flags & kPoseRepeated);
  EXPECT_FALSE(r.usable());
  const PoseCheck o = mon.check(&m5, 0, 0);
  EXPECT_TRUE(o.flags & kPoseOutOfOrder);
  EXPECT_FALSE(o.usable());
  EXPECT_EQ(mon.last_good().counter, 6);
}

TEST(PoseMonitor, CounterWraps) {
  PoseMonitor mon(cfg());
  for (std::uint64_t j = 250; j < 262; ++j) {
    const PoseMessage m = traj(j);
    const PoseCheck c = mon.check(&m, 0, 0);
    EXPECT_TRUE(c.usable());
    EXPECT_EQ(c.flags & ~kPoseFirst, 0) << j;
  }
}

TEST(PoseMonitor, PositionJump) {
  PoseMonitor mon(cfg());
  const PoseMessage m0 = traj(0);
  mon.check(&m0, 0, 0);
  PoseMessage m1 = traj(1);
  m1.sample.p.x() += 0.005;  // 5 mm extra in 2 ms: 2.5 m/s beyond what 300 m/s^2 allows
  const PoseCheck c = mon.check(&m1, 0, 0);
  EXPECT_TRUE(c.flags & kPoseJump);
  EXPECT_TRUE(c.bad());
  // The reference stays at the last good pose: the next true pose is fine (skip of 0:
  // the bad set advanced the counter) and compared over two periods.
  const PoseMessage m2 = traj(2);
  const PoseCheck c2 = mon.check(&m2, 0, 0);
  EXPECT_TRUE(c2.usable()) << c2.flags;
  EXPECT_EQ(c2.flags, 0);
}

TEST(PoseMonitor, JumpWithoutVelocityUsesSpeedBound) {
  PoseMonitor mon(cfg());
  PoseMessage m0 = traj(0);
  m0.has_velocity = m0.has_acceleration = false;
  mon.check(&m0, 0, 0);
  PoseMessage m1 = m0;
  m1.counter = 1;
  m1.sample.p.z() += 10.0 * kDt * 0.99;  // just under v_max
  EXPECT_TRUE(mon.check(&m1, 0, 0).usable());
  PoseMessage m2 = m1;
  m2.counter = 2;
  m2.sample.p.z() += 10.0 * kDt * 1.01;  // just over
  EXPECT_TRUE(mon.check(&m2, 0, 0).flags & kPoseJump);
}

TEST(PoseMonitor, VelocityAndAccelerationBeyondBounds) {
  PoseMonitor mon(cfg());
  PoseMessage m = traj(0);
  m.sample.pd = delta::model::Vec3(0.0, 10.5, 0.0);
  EXPECT_TRUE(mon.check(&m, 0, 0).flags & kPoseJump);
  mon.reset();
  m = traj(0);
  m.sample.pdd = delta::model::Vec3(0.0, 0.0, 301.0);
  EXPECT_TRUE(mon.check(&m, 0, 0).flags & kPoseJump);
}

TEST(PoseMonitor, NonFiniteAndWorkspace) {
  PoseMonitor mon(cfg());
  PoseMessage m = traj(0);
  m.sample.p.y() = std::nan("");
  PoseCheck c = mon.check(&m, 0, 0);
  EXPECT_TRUE(c.flags & kPoseNonFinite);
  EXPECT_FALSE(c.usable());
  m = traj(1);
  m.sample.phid = INFINITY;
  EXPECT_TRUE(mon.check(&m, 0, 0).flags & kPoseNonFinite);
  m = traj(2);
  m.sample.p = delta::model::Vec3(0.0, 0.0, -0.3);  // above the workspace box
  mon.reset();
  c = mon.check(&m, 0, 0);
  EXPECT_TRUE(c.flags & kPoseOutOfWorkspace);
  EXPECT_FALSE(c.usable());
  m.sample.p = delta::model::Vec3(0.3, 0.3, -0.8);  // inside the box, outside the cylinder
  EXPECT_TRUE(mon.check(&m, 0, 0).flags & kPoseOutOfWorkspace);
  EXPECT_EQ(mon.counters().non_finite, 2u);
  EXPECT_EQ(mon.counters().out_of_workspace, 2u);
}
