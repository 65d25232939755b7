// The node's CSP timing per drive interpolation (control/controller.hpp, "CSP timing"),
// measured where it matters: the controller's setpoints written to simulated CiA 402
// drives of each kind (sim/drives: 0x60C0 linear 0, cubic -1, hold -3), SYNC by SYNC, and
// the drives' position demand read at every substep of their 8 kHz loop, against the
// model's joint trajectory q(t) at that instant. Per type the test measures
//   lag    the time shift that best explains the demand, -sum (d - q) q' / sum q'^2 [s]
//   error  the RMS of d - q, against the one derived in controller.hpp:
//            cubic   T^4 max|q''''| / 384 at most (here: below a count of the encoder)
//            linear  the chord, d - q = q'' s (T - s) / 2 at s into the period
//            hold    the centred staircase, d - q = q' (T/2 - s)
// The trajectory is no polynomial (sines, entered from rest), at T = 4 ms: the node's
// look-ahead gives exact instants, so what is left is the interpolation itself.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "control_rig.hpp"
#include "delta/canopen/cia301.hpp"
#include "delta/control/ramp_in.hpp"
#include "delta/sim/drives/sim_drive.hpp"
#include "sim_drive_util.hpp"

namespace sd = delta::sim::drives;
using namespace delta::control;
using namespace delta::control::test;

namespace {

constexpr double kT = 0.004;          ///< SYNC period [s]
constexpr int kSub = 32;              ///< drive substeps per period (8 kHz)
constexpr double kGear = 10.0, kCpr = 131072.0;
constexpr double kCountsPerRad = kGear * kCpr / (2.0 * std::numbers::pi);
constexpr int kSamples = 250;         ///< 1 s of poses
constexpr double kRamp = 0.2;         ///< [s] from rest

CartesianSample wave(double t) {
  const Vec3 a(0.06, 0.05, 0.03), w(2 * M_PI * 3.0, 2 * M_PI * 4.0, 2 * M_PI * 5.0);
  CartesianSample s;
  s.t = t;
  for (int i = 0; i < 3; ++i) {
    s.p[i] = a[i] * std::sin(w[i] * t);
    s.pd[i] = a[i] * w[i] * std::cos(w[i] * t);
    s.pdd[i] = -a[i] * w[i] * w[i] * std::sin(w[i] * t);
  }
  s.p.z() -= 0.78;
  return s;
}

CartesianSample path(double t) { return ramp_in(wave(t), wave(0.0), t, kRamp); }

using sd::test::map_velocity_offset;
using sd::test::Sink;

struct Measured {
  double lag_s = 0.0;     ///< best-fitting shift of the demand against q(t)
  double rms = 0.0;       ///< RMS of d - q [rad], cranks 1..3
  double predicted = 0.0; ///< RMS of the derived d - q [rad]
  double max = 0.0;       ///< largest |d - q| [rad]
  std::size_t n = 0;
};

std::int32_t counts(double rad) { return static_cast<std::int32_t>(std::lround(rad * kCountsPerRad)); }
std::uint32_t u32(std::int32_t v) { return static_cast<std::uint32_t>(v); }

/// Runs the controller with four drives of kind `drive` and its timing for `node`;
/// `offsets`: 0x60B1 mapped in the drives and known so to the node (`node_offsets`).
Measured run(sd::CspInterpolation drive, CspInterpolation node, bool offsets = true, bool node_offsets = true) {
  Rig r;
  r.cfg.period = kT;
  r.cfg.mode = ControlMode::CspVelocity;
  r.cfg.interpolation.fill(node);
  r.cfg.velocity_offset_mapped.fill(node_offsets);
  r.make();
  std::vector<CartesianSample> v;
  for (int j = 0; j < kSamples; ++j) v.push_back(path(j * kT));
  const TrajectoryPoseSource src(v);
  r.c->set_pose_source(&src);
  const Vec4 q0 = joints_at(r.P, v.front());
  r.bring_up(q0);  // the cycle that entered Running holds q0

  sd::DriveParams p;
  p.cycle_period_s = kT;
  p.internal_rate_hz = kSub / kT;
  p.gear_ratio = kGear;
  p.counts_per_rev = kCpr;
  p.following_error_window = 0xFFFFFFFFu;
  p.interpolation = drive;
  std::vector<sd::SimDrive> drives(4, sd::SimDrive(p));
  Sink sink;
  for (std::size_t i = 0; i < 4; ++i) {
    auto& d = drives[i];
    d.start(0, sink);
    if (offsets) map_velocity_offset(d, sink);
    d.sense({q0[static_cast<Eigen::Index>(i)], 0.0});
    EXPECT_EQ(d.write_object(0x6060, 0, 8, 1, 0, sink), 0u);
    EXPECT_EQ(d.write_object(0x607A, 0, u32(counts(q0[static_cast<Eigen::Index>(i)])), 4, 0, sink), 0u);
    for (std::uint32_t cw : {0x06u, 0x07u, 0x0Fu}) EXPECT_EQ(d.write_object(0x6040, 0, cw, 2, 0, sink), 0u);
  }
  KinData kd;
  JointTarget jt;
  double s_dq = 0.0, s_qd2 = 0.0, s_e2 = 0.0, s_p2 = 0.0;
  Measured m;
  for (int j = 0; j < kSamples - 3; ++j) {
    r.step();  // pose sample j, the pose for the SYNC that follows
    EXPECT_EQ(r.out.state, SupervisorState::Running) << j;
    for (std::size_t i = 0; i < 4; ++i) {
      EXPECT_EQ(drives[i].write_object(0x607A, 0, u32(counts(r.out.drives[i].position)), 4, 0, sink), 0u);
      EXPECT_EQ(drives[i].write_object(0x60B1, 0, u32(counts(r.out.drives[i].velocity_offset)), 4, 0, sink), 0u);
      drives[i].handle(delta::canopen::make_sync(), 0, sink);
    }
    // the period after this SYNC: trajectory time j T .. (j + 1) T
    for (int k = 0; k < kSub; ++k) {
      const double s = k * kT / kSub, t = j * kT + s;
      Vec4 q_dem;
      for (std::size_t i = 0; i < 4; ++i) {
        (void)drives[i].substep(kT / kSub, sink);
        q_dem[static_cast<Eigen::Index>(i)] = drives[i].position_demand_counts() / kCountsPerRad;
        drives[i].sense({q_dem[static_cast<Eigen::Index>(i)], 0.0});  // a drive that follows its demand
      }
      if (t < kRamp + 0.05) continue;  // from rest first: the window starts on the motion
      EXPECT_TRUE(joint_target(r.P, Reduction::Full, 0.0, path(t), kd, jt).ok());
      for (int i = 0; i < 3; ++i) {
        const double e = q_dem[i] - jt.q[i];
        double pred = 0.0;
        if (drive == sd::CspInterpolation::Linear) pred = 0.5 * jt.qdd[i] * s * (kT - s);
        if (drive == sd::CspInterpolation::Hold) pred = jt.qd[i] * (0.5 * kT - s);
        s_dq += e * jt.qd[i];
        s_qd2 += jt.qd[i] * jt.qd[i];
        s_e2 += e * e;
        s_p2 += pred * pred;
        m.max = std::max(m.max, std::abs(e));
        ++m.n;
      }
    }
    for (std::size_t i = 0; i < 4; ++i) {
      const auto k = static_cast<Eigen::Index>(i);
      r.in.drives[i].position = drives[i].position_demand_counts() / kCountsPerRad;
      r.in.drives[i].velocity = r.out.diag.target.qd[k];
    }
  }
  m.lag_s = -s_dq / s_qd2;
  m.rms = std::sqrt(s_e2 / static_cast<double>(m.n));
  m.predicted = std::sqrt(s_p2 / static_cast<double>(m.n));
  return m;
}

std::string fmt_e(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3e", v);
  return b;
}

void print(const char* what, const Measured& m) {
  std::printf("%-36s lag %+8.2f us, RMS d-q %.3e rad (derived %s), max %.3e rad, %zu samples\n", what,
              1e6 * m.lag_s, m.rms, m.predicted > 0.0 ? fmt_e(m.predicted).c_str() : "-", m.max, m.n);
}

}  // namespace

TEST(InterpolationTiming, CubicDrivesFollowThePathWithoutLag) {
  const Measured m = run(sd::CspInterpolation::Cubic, CspInterpolation::Cubic);
  print("cubic drives, cubic timing", m);
  EXPECT_LT(std::abs(m.lag_s), 0.002 * kT);
  // the cubic's own error here is far below a count (T^4 q'''' / 384 about 2e-9 rad): the
  // knots' rounding to whole counts is what is left
  EXPECT_LT(m.max, 1.0 / kCountsPerRad);
}

TEST(InterpolationTiming, LinearDrivesFollowTheChordWithoutLag) {
  const Measured m = run(sd::CspInterpolation::Linear, CspInterpolation::Linear);
  print("linear drives, linear timing", m);
  EXPECT_LT(std::abs(m.lag_s), 0.01 * kT);
  EXPECT_NEAR(m.rms, m.predicted, 0.05 * m.predicted);
  // the node's cubic timing for a linear drive is the same instant for the target
  const Measured c = run(sd::CspInterpolation::Linear, CspInterpolation::Cubic);
  EXPECT_NEAR(c.rms, m.rms, 0.05 * m.rms);
}

TEST(InterpolationTiming, HoldDrivesGetACentredStaircase) {
  // The drive's loop reads its demand at the start of each substep, s = 0 .. T - dt: the
  // staircase centred on T/2 is seen centred on T/2 - dt/2, half a substep (62.5 us at
  // 8 kHz) early: the measured lag is -dt/2, a property of the drive's own loop rate.
  const double dt = kT / kSub;
  const Measured m = run(sd::CspInterpolation::Hold, CspInterpolation::Hold);
  print("hold drives, hold timing", m);
  EXPECT_NEAR(m.lag_s, -0.5 * dt, 0.01 * kT);
  EXPECT_NEAR(m.rms, m.predicted, 0.05 * m.predicted);
  // timed as if they interpolated (target one period on), hold drives run half a period
  // ahead of the path; timed for the act time they would lag half a period
  const Measured early = run(sd::CspInterpolation::Hold, CspInterpolation::Linear);
  print("hold drives, linear timing", early);
  EXPECT_NEAR(early.lag_s, -0.5 * kT - 0.5 * dt, 0.02 * kT);
  EXPECT_GT(early.rms, 1.5 * m.rms);
}

TEST(InterpolationTiming, InterpolatingDrivesTimedAsHoldLagHalfAPeriod) {
  const Measured m = run(sd::CspInterpolation::Cubic, CspInterpolation::Hold);
  print("cubic drives, hold timing", m);
  EXPECT_NEAR(m.lag_s, 0.5 * kT, 0.02 * kT);
}

TEST(InterpolationTiming, CubicDrivesWithoutVelocityOffsetsTimedTwoPeriodsAhead) {
  // Without 0x60B1 the cubic's slopes are the targets' central differences, and it runs a
  // period later: the node's targets for t_L + 2T. Left is the slope error q''' T^2 / 6,
  // a position error of about 0.016 q''' T^3 (here 1e-6 rad, against 7e-3 rad of lag).
  const Measured m = run(sd::CspInterpolation::Cubic, CspInterpolation::Cubic, false, false);
  print("cubic drives from the targets", m);
  EXPECT_LT(std::abs(m.lag_s), 0.002 * kT);
  EXPECT_LT(m.max, 2.0 / kCountsPerRad);
  // timed as if the drives had the offsets: a period late
  const Measured late = run(sd::CspInterpolation::Cubic, CspInterpolation::Cubic, false, true);
  print("... timed as with 0x60B1", late);
  EXPECT_NEAR(late.lag_s, kT, 0.02 * kT);
}
