// Pose sources: loaded trajectories read by index, the built-in test trajectory, and
// configuration validation.
#include <gtest/gtest.h>

#include "delta/control/controller.hpp"
#include "delta/control/pose_source.hpp"

using namespace delta::control;

TEST(PoseSource, TrajectoryByIndex) {
  const auto v = sample_test_trajectory(1e-3, 0.5, 0.01);
  ASSERT_EQ(v.size(), 11u);
  TrajectoryPoseSource src(v, true, false);
  EXPECT_EQ(src.size(), 11u);
  PoseMessage m;
  ASSERT_TRUE(src.sample(4, m));
  const auto ref = delta::model::test_trajectory(0.5 + 4e-3);
  EXPECT_EQ(m.counter, 4);
  EXPECT_TRUE(m.has_velocity);
  EXPECT_FALSE(m.has_acceleration);
  EXPECT_EQ(m.sample.p, ref.p);
  EXPECT_EQ(m.sample.pd, ref.pd);
  EXPECT_EQ(m.sample.pdd, delta::model::Vec3::Zero());  // not given by the file
  EXPECT_FALSE(src.sample(11, m));
}

TEST(PoseSource, BuiltInTestTrajectory) {
  const TestTrajectorySource src(2e-3);
  EXPECT_EQ(src.size(), 5001u);  // 0 .. 10 s inclusive
  PoseMessage m;
  ASSERT_TRUE(src.sample(5000, m));
  const auto ref = delta::model::test_trajectory(10.0);
  EXPECT_NEAR(m.sample.p.x(), ref.p.x(), 1e-15);
  EXPECT_EQ(m.counter, 5000 % 65536);
  EXPECT_FALSE(src.sample(5001, m));
}

TEST(ControllerConfig, ValidationNamesTheProblem) {
  ControllerConfig c;
  EXPECT_EQ(validate(c), nullptr);
  c.period = 0.0;
  EXPECT_NE(validate(c), nullptr);
  c = ControllerConfig{};
  c.limits.joint.q_min[1] = 2.0;
  EXPECT_NE(validate(c), nullptr);
  c = ControllerConfig{};
  c.limits.joint.tau_max[3] = std::nan("");
  EXPECT_NE(validate(c), nullptr);
  c = ControllerConfig{};
  c.stop.decel = -1.0;
  EXPECT_NE(validate(c), nullptr);
  c = ControllerConfig{};
  c.monitor.counter_modulus = 100;
  EXPECT_NE(validate(c), nullptr);
}
