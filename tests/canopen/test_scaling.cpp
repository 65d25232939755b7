// Unit scaling: joint SI <-> drive units, round trips, direction, limits and saturation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "delta/canopen/scaling.hpp"

using namespace delta::canopen;

namespace {
DriveScaling typical() {
  DriveScaling s;
  s.gear_ratio = 10.0;
  s.counts_per_rev = 131072.0;  // 17-bit encoder
  s.direction = -1;
  s.zero_offset_rad = 0.0640;
  s.rated_torque_mNm = 1270.0;  // 1.27 N m motor
  s.torque_limit_Nm = 30.0;
  return s;
}
}  // namespace

TEST(Scaling, PositionFormulaAndRoundTrip) {
  const Scaler sc(typical());
  // One joint revolution from the zero offset = G * c counts, sign by direction.
  const auto one = sc.position_to_counts(0.0640 + 2.0 * std::numbers::pi);
  EXPECT_FALSE(one.saturated);
  EXPECT_EQ(one.value, -1310720);
  EXPECT_EQ(sc.position_to_counts(0.0640).value, 0);
  const double quantum = 2.0 * std::numbers::pi / (10.0 * 131072.0);
  for (double q : {-0.7, -0.1, 0.0, 0.0640, 0.33, 0.98}) {
    const auto c = sc.position_to_counts(q);
    EXPECT_NEAR(sc.counts_to_position(c.value), q, 0.5 * quantum + 1e-15) << q;
  }
  // Counts -> rad -> counts is exact.
  for (std::int32_t c : {-1000000, -1, 0, 1, 123457, 2000000})
    EXPECT_EQ(sc.position_to_counts(sc.counts_to_position(c)).value, c);
}

TEST(Scaling, VelocityUnitsAndRoundTrip) {
  DriveScaling p = typical();
  const Scaler sc(p);
  // 1 rad/s at the joint = G * c / 2pi counts/s at the motor, negated.
  EXPECT_EQ(sc.velocity_to_device(1.0).value, static_cast<std::int32_t>(std::lround(-10.0 * 131072.0 / (2.0 * std::numbers::pi))));
  for (std::int32_t v : {-5000000, -3, 0, 7, 250000}) EXPECT_EQ(sc.velocity_to_device(sc.device_to_velocity(v)).value, v);
  // A drive whose velocity unit is 0.1 counts/s reports ten times the number.
  p.velocity_units_per_count_s = 10.0;
  const Scaler fine(p);
  EXPECT_NEAR(static_cast<double>(fine.velocity_to_device(2.0).value),
              10.0 * static_cast<double>(sc.velocity_to_device(2.0).value), 10.0);
  EXPECT_NEAR(fine.device_to_velocity(fine.velocity_to_device(2.0).value), 2.0, 1e-5);
}

TEST(Scaling, TorquePerMilleOfRatedMotorTorque) {
  const Scaler sc(typical());
  // 12.7 N m at the crank = 1.27 N m at the motor = 1000 per mille, direction -1.
  const auto t = sc.torque_to_permille(12.7);
  EXPECT_FALSE(t.saturated);
  EXPECT_EQ(t.value, -1000);
  EXPECT_NEAR(sc.permille_to_torque(-1000), 12.7, 1e-12);
  EXPECT_NEAR(sc.permille_to_torque(sc.torque_to_permille(-5.0).value), -5.0, 0.5 * 12.7 / 1000.0);
  // Torque offset with its own reference (e.g. a vendor using peak torque 3.81 N m).
  DriveScaling p = typical();
  p.torque_offset_reference_mNm = 3810.0;
  const Scaler off(p);
  EXPECT_EQ(off.torque_offset_to_permille(12.7).value, std::lround(-1000.0 / 3.0));
  EXPECT_EQ(off.torque_to_permille(12.7).value, -1000);  // 0x6071 still uses the rated torque
}

TEST(Scaling, TorqueLimitSaturatesWithFlag) {
  const Scaler sc(typical());
  const auto hi = sc.torque_to_permille(45.0);
  EXPECT_TRUE(hi.saturated);
  EXPECT_EQ(hi.value, static_cast<std::int16_t>(std::lround(-30.0 / 10.0 * 1e6 / 1270.0)));
  const auto lo = sc.torque_to_permille(-45.0);
  EXPECT_TRUE(lo.saturated);
  EXPECT_EQ(lo.value, -hi.value);
  EXPECT_FALSE(sc.torque_to_permille(29.99).saturated);
  EXPECT_TRUE(sc.torque_offset_to_permille(31.0).saturated);
  EXPECT_TRUE(sc.torque_to_permille(std::nan("")).saturated);
  // Without a configured limit, the INT16 range still saturates.
  DriveScaling p = typical();
  p.torque_limit_Nm = 1e9;
  const Scaler wide(p);
  const auto big = wide.torque_to_permille(1e6);
  EXPECT_TRUE(big.saturated);
  EXPECT_EQ(big.value, std::numeric_limits<std::int16_t>::min());  // direction -1
  // Default limit = rated torque at the joint.
  p.torque_limit_Nm = 0.0;
  EXPECT_NEAR(Scaler(p).torque_limit_Nm(), 12.7, 1e-12);
}

TEST(Scaling, PositionSaturatesInt32) {
  const Scaler sc(typical());
  const auto r = sc.position_to_counts(1e6);
  EXPECT_TRUE(r.saturated);
  EXPECT_EQ(r.value, std::numeric_limits<std::int32_t>::min());  // direction -1
  EXPECT_TRUE(sc.velocity_to_device(-1e9).saturated);
}

TEST(Scaling, Validation) {
  DriveScaling s = typical();
  EXPECT_EQ(validate(s), ScalingStatus::Ok);
  s.gear_ratio = 0.0;
  EXPECT_EQ(validate(s), ScalingStatus::BadGear);
  s = typical();
  s.counts_per_rev = -1.0;
  EXPECT_EQ(validate(s), ScalingStatus::BadCounts);
  s = typical();
  s.direction = 0;
  EXPECT_EQ(validate(s), ScalingStatus::BadDirection);
  s = typical();
  s.rated_torque_mNm = 0.0;
  EXPECT_EQ(validate(s), ScalingStatus::NoRatedTorque);
  EXPECT_EQ(validate(s, false), ScalingStatus::Ok);  // to be read from 0x6076
  s = typical();
  s.torque_limit_Nm = -1.0;
  EXPECT_EQ(validate(s), ScalingStatus::BadLimit);
  // No rated torque yet: torque commands are refused (flagged), not garbage.
  s = typical();
  s.rated_torque_mNm = 0.0;
  const auto t = Scaler(s).torque_to_permille(1.0);
  EXPECT_TRUE(t.saturated);
  EXPECT_EQ(t.value, 0);
}
