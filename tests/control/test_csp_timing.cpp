// The instants the CSP setpoints of a cycle belong to (controller.hpp, "CSP timing").
//
// Notation: t(k) is the instant of SYNC k; cycle k receives the pose for t(k+1) (the
// interpolator's contract, kPoseLeadCycles) and its RPDOs are latched at SYNC
// k + setpoint_lead_cycles, t_L (default t(k+1)). Per drive interpolation:
//   cubic    target 0x607A, velocity offset 0x60B1 and torque offset 0x60B2 of cycle k
//            all belong to t_L + T, t(k+2) by default;
//   linear   target for t_L + T, velocity offset the slope of the line from the target
//            sent before, torque offset for the middle t_L + T/2;
//   hold     target and offsets for the middle t_L + T/2;
//   delay_compensation: false  everything for the pose's own instant t(k+1).
//
// Two ways to those instants: from the source itself (pose_lookahead, the default, for a
// file or built-in source: exact, the half period by a quintic Hermite of two samples),
// or by advancing the pose at constant jerk (poses from the bus). The constant-jerk
// stream here is a polynomial of degree three in time on all four axes, so the advance is
// exact once the stream has given the jerk; the look-ahead is checked on a trajectory
// that is no polynomial (the advance is visibly off there). Each check also makes sure
// the neighbouring instants (one period, or half a period, either side) are far outside
// its tolerance, so an off-by-one period would fail it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "control_rig.hpp"

using namespace delta::control;
using namespace delta::control::test;

namespace {

constexpr double kPayload = 0.5;  ///< the controller's payload belief [kg]
constexpr double kPeriod = 2e-3;  ///< [s]
constexpr int kSamples = 40;      ///< poses streamed (80 ms)

// Tolerances against the model at the exact instant: rounding only (the advance is exact
// for this trajectory). The steps between neighbouring instants are asserted to be at
// least kSeparation times larger.
constexpr double kTolQ = 1e-11;    ///< [rad]
constexpr double kTolQd = 1e-9;    ///< [rad/s]
constexpr double kTolTau = 1e-8;   ///< [N m]
constexpr double kSeparation = 100.0;

/// Constant-jerk trajectory: p(t) = p0 + v0 t + a0 t^2 / 2 + j t^3 / 6 (SI), the fourth
/// axis likewise. Inside the workspace, starting slowly (the start check's 10 m/s of the rig).
CartesianSample cubic_pose(double t) {
  const Vec3 p0(0.02, -0.015, -0.74), v0(0.3, -0.2, 0.1), a0(2.0, 1.0, -1.5), j(60.0, -40.0, 30.0);
  const double phi0 = 0.1, w0 = 0.5, al0 = 3.0, jphi = 50.0;
  CartesianSample s;
  s.t = t;
  s.p = p0 + v0 * t + a0 * (t * t / 2) + j * (t * t * t / 6);
  s.pd = v0 + a0 * t + j * (t * t / 2);
  s.pdd = a0 + j * t;
  s.phi = phi0 + w0 * t + al0 * (t * t / 2) + jphi * (t * t * t / 6);
  s.phid = w0 + al0 * t + jphi * (t * t / 2);
  s.phidd = al0 + jphi * t;
  return s;
}

/// The model's desired joint motion and feedforward at trajectory time t.
JointTarget model_at(const delta::model::Params& P, double t, CartesianSample (*pose)(double) = cubic_pose) {
  KinData kd;
  JointTarget jt;
  EXPECT_TRUE(joint_target(P, Reduction::Full, kPayload, pose(t), kd, jt).ok()) << t;
  return jt;
}

/// A trajectory that is no polynomial: sines of 6 to 11 Hz on all four axes, inside the
/// workspace, with jerk and snap of the order of a fast pick-and-place motion (about
/// 1e4 m/s^3 and 5e5 m/s^4).
CartesianSample wavy_pose(double t) {
  const Vec3 a(0.05, 0.04, 0.03), w(2 * M_PI * 7.0, 2 * M_PI * 11.0, 2 * M_PI * 9.0);
  CartesianSample s;
  s.t = t;
  for (int i = 0; i < 3; ++i) {
    s.p[i] = a[i] * std::sin(w[i] * t + 0.3 * i);
    s.pd[i] = a[i] * w[i] * std::cos(w[i] * t + 0.3 * i);
    s.pdd[i] = -a[i] * w[i] * w[i] * std::sin(w[i] * t + 0.3 * i);
  }
  s.p.z() -= 0.78;
  const double wp = 2 * M_PI * 6.0;
  s.phi = 0.2 * std::sin(wp * t);
  s.phid = 0.2 * wp * std::cos(wp * t);
  s.phidd = -0.2 * wp * wp * std::sin(wp * t);
  return s;
}

/// The same for a sample advanced by dt at constant acceleration (what the controller
/// does while the stream has not yet given a jerk).
JointTarget model_const_accel(const delta::model::Params& P, const CartesianSample& s0, double dt) {
  CartesianSample s = s0;
  s.p = s0.p + s0.pd * dt + s0.pdd * (dt * dt / 2);
  s.pd = s0.pd + s0.pdd * dt;
  s.phi = s0.phi + s0.phid * dt + s0.phidd * (dt * dt / 2);
  s.phid = s0.phid + s0.phidd * dt;
  KinData kd;
  JointTarget jt;
  EXPECT_TRUE(joint_target(P, Reduction::Full, kPayload, s, kd, jt).ok());
  return jt;
}

/// One cycle's written setpoints, per drive.
struct Written {
  Vec4 target{Vec4::Zero()};      ///< 0x607A [rad]
  Vec4 vel_offset{Vec4::Zero()};  ///< 0x60B1 [rad/s]
  Vec4 tau_offset{Vec4::Zero()};  ///< 0x60B2 [N m]
  Vec4 torque{Vec4::Zero()};      ///< 0x6071 [N m] (CST)
};

struct StreamRun {
  std::vector<Written> w;  ///< w[j]: the cycle that received pose sample j (t_j = j T)
  bool running = true;
};

struct Setting {
  ControlMode mode = ControlMode::CspTorque;
  CspInterpolation interp = CspInterpolation::Cubic;
  bool compensate = true;
  std::uint32_t lead = 1;
  bool lookahead = false;  ///< the constant-jerk advance unless a test asks for the look-ahead
  bool ramp_correction = false;  ///< cubic torque knots at tau(t), unless a test asks for the correction
  CartesianSample (*pose)(double) = cubic_pose;
};

/// The controller fed the stream st.pose from its pose source; the drives report
/// the model's state at the pose's instant (what they follow has no influence on the CSP
/// setpoints, which depend on the poses only).
StreamRun run_stream(const Setting& st) {
  Rig r;
  r.cfg.period = kPeriod;
  r.cfg.mode = st.mode;
  r.cfg.interpolation.fill(st.interp);
  r.cfg.pose_lookahead = st.lookahead;
  r.cfg.torque_ramp_correction = st.ramp_correction;
  r.cfg.delay_compensation = st.compensate;
  r.cfg.setpoint_lead_cycles = st.lead;
  r.cfg.payload = kPayload;
  r.make();
  std::vector<CartesianSample> v;
  for (int j = 0; j < kSamples; ++j) v.push_back(st.pose(j * kPeriod));
  const TrajectoryPoseSource src(v);
  r.c->set_pose_source(&src);
  r.bring_up(joints_at(r.P, v.front()));
  StreamRun out;
  for (int j = 0; j < kSamples; ++j) {
    const JointTarget at = model_at(r.P, j * kPeriod);
    r.set_actual(at.q, at.qd);
    r.step();
    if (r.out.state != SupervisorState::Running) {
      out.running = false;
      return out;
    }
    out.w.push_back({drive_values(r.out, &DriveSetpoint::position),
                     drive_values(r.out, &DriveSetpoint::velocity_offset),
                     drive_values(r.out, &DriveSetpoint::torque_offset), drive_values(r.out, &DriveSetpoint::torque)});
  }
  return out;
}

double maxdiff(const Vec4& a, const Vec4& b) { return (a - b).cwiseAbs().maxCoeff(); }

/// Expects `got` within `tol` of the model at trajectory time t, and the model at t -/+ dt
/// at least kSeparation * tol away from it (the check would see a shift by dt).
void expect_at(const char* what, int j, const Vec4& got, double t, double dt, double tol,
               Vec4 JointTarget::*field, const delta::model::Params& P,
               CartesianSample (*pose)(double) = cubic_pose) {
  const Vec4 want = model_at(P, t, pose).*field;
  EXPECT_LT(maxdiff(got, want), tol) << what << " of sample " << j << " at t = " << t;
  for (const double s : {-dt, dt}) {
    if (t + s < 0.0) continue;
    EXPECT_GT(maxdiff(model_at(P, t + s, pose).*field, want), kSeparation * tol)
        << what << ": the instants " << t << " and " << t + s << " are not told apart";
  }
}

}  // namespace

// Cubic knots, default lead: the cycle that receives the pose for t(k+1) writes target,
// velocity offset and torque offset of t(k+2), on all four axes. The first two poses
// precede the stream's jerk: there the advance is at constant acceleration (checked as
// such, and shown to differ from the exact value).
TEST(CspTiming, CubicKnotsAreOnePeriodAheadOfThePose) {
  const auto P = delta::model::default_params();
  const StreamRun r = run_stream({});
  ASSERT_TRUE(r.running);
  ASSERT_EQ(r.w.size(), static_cast<std::size_t>(kSamples));
  double res_q = 0.0, res_qd = 0.0, res_tau = 0.0;  // largest residuals against t(k+2)
  for (int j = 0; j < kSamples; ++j) {
    const Written& w = r.w[static_cast<std::size_t>(j)];
    const double t_pose = j * kPeriod;  // t(k+1)
    const double t_knot = t_pose + kPeriod;  // t(k+2)
    if (j < 2) {
      const JointTarget ca = model_const_accel(P, cubic_pose(t_pose), kPeriod);
      EXPECT_LT(maxdiff(w.target, ca.q), kTolQ) << j;
      EXPECT_LT(maxdiff(w.vel_offset, ca.qd), kTolQd) << j;
      EXPECT_LT(maxdiff(w.tau_offset, ca.tau_ff), kTolTau) << j;
      // without the jerk the knot is off the trajectory (the fallback is visible)
      EXPECT_GT(maxdiff(ca.qd, model_at(P, t_knot).qd), kSeparation * kTolQd) << j;
      continue;
    }
    expect_at("0x607A target", j, w.target, t_knot, kPeriod, kTolQ, &JointTarget::q, P);
    expect_at("0x60B1 velocity offset", j, w.vel_offset, t_knot, kPeriod, kTolQd, &JointTarget::qd, P);
    expect_at("0x60B2 torque offset", j, w.tau_offset, t_knot, kPeriod, kTolTau, &JointTarget::tau_ff, P);
    EXPECT_EQ(w.torque, Vec4::Zero()) << "no CST torque in CSP";
    const JointTarget k2 = model_at(P, t_knot);
    res_q = std::max(res_q, maxdiff(w.target, k2.q));
    res_qd = std::max(res_qd, maxdiff(w.vel_offset, k2.qd));
    res_tau = std::max(res_tau, maxdiff(w.tau_offset, k2.tau_ff));
  }
  std::printf("setpoints against the model at t(k+2): target %.3e rad, velocity offset %.3e rad/s, "
              "torque offset %.3e N m\n", res_q, res_qd, res_tau);
}

// The offsets a mode does not send stay zero; the target is still the knot's.
TEST(CspTiming, CubicKnotsInTheOtherCspModes) {
  const auto P = delta::model::default_params();
  for (ControlMode m : {ControlMode::CspPosition, ControlMode::CspVelocity}) {
    Setting s;
    s.mode = m;
    const StreamRun r = run_stream(s);
    ASSERT_TRUE(r.running) << mode_name(m);
    for (int j = 2; j < kSamples; ++j) {
      const Written& w = r.w[static_cast<std::size_t>(j)];
      const double t_knot = (j + 1) * kPeriod;
      expect_at("target", j, w.target, t_knot, kPeriod, kTolQ, &JointTarget::q, P);
      if (m == ControlMode::CspVelocity)
        expect_at("velocity offset", j, w.vel_offset, t_knot, kPeriod, kTolQd, &JointTarget::qd, P);
      else
        EXPECT_EQ(w.vel_offset, Vec4::Zero()) << j;
      EXPECT_EQ(w.tau_offset, Vec4::Zero()) << mode_name(m) << " sends no torque offset";
    }
  }
}

// The knot is latched setpoint_lead_cycles after the cycle and reached a period later:
// with lead 2 the setpoints belong to t(k+3).
TEST(CspTiming, CubicKnotsFollowTheSetpointLead) {
  const auto P = delta::model::default_params();
  Setting s;
  s.lead = 2;
  const StreamRun r = run_stream(s);
  ASSERT_TRUE(r.running);
  for (int j = 2; j < kSamples; ++j) {
    const Written& w = r.w[static_cast<std::size_t>(j)];
    const double t = (j + 2) * kPeriod;
    expect_at("target", j, w.target, t, kPeriod, kTolQ, &JointTarget::q, P);
    expect_at("velocity offset", j, w.vel_offset, t, kPeriod, kTolQd, &JointTarget::qd, P);
    expect_at("torque offset", j, w.tau_offset, t, kPeriod, kTolTau, &JointTarget::tau_ff, P);
  }
}

// Hold (no interpolation in the drive): target and offsets for the middle of the period
// the drive holds them, t(k+1) .. t(k+2). The half-period neighbours are told apart.
TEST(CspTiming, HoldTargetAndOffsetsAtTheMiddleOfTheHold) {
  const auto P = delta::model::default_params();
  Setting s;
  s.interp = CspInterpolation::Hold;
  const StreamRun r = run_stream(s);
  ASSERT_TRUE(r.running);
  for (int j = 2; j < kSamples; ++j) {
    const Written& w = r.w[static_cast<std::size_t>(j)];
    const double t_mid = j * kPeriod + 0.5 * kPeriod;
    expect_at("target", j, w.target, t_mid, 0.5 * kPeriod, kTolQ, &JointTarget::q, P);
    expect_at("velocity offset", j, w.vel_offset, t_mid, 0.5 * kPeriod, kTolQd, &JointTarget::qd, P);
    expect_at("torque offset", j, w.tau_offset, t_mid, 0.5 * kPeriod, kTolTau, &JointTarget::tau_ff, P);
  }
}

// Linear (0x60C0 = 0): the target for the end of the line, t(k+2); the held velocity
// offset is the line's slope from the previous target; the held torque offset is the
// middle's, t(k+3/2).
TEST(CspTiming, LinearTargetAtTheEndOfTheLineSlopeAndMiddleTorque) {
  const auto P = delta::model::default_params();
  Setting s;
  s.interp = CspInterpolation::Linear;
  const StreamRun r = run_stream(s);
  ASSERT_TRUE(r.running);
  for (int j = 3; j < kSamples; ++j) {
    const Written& w = r.w[static_cast<std::size_t>(j)];
    const Written& before = r.w[static_cast<std::size_t>(j - 1)];
    const double t_knot = (j + 1) * kPeriod, t_mid = t_knot - 0.5 * kPeriod;
    expect_at("target", j, w.target, t_knot, kPeriod, kTolQ, &JointTarget::q, P);
    const Vec4 slope = (w.target - before.target) / kPeriod;
    EXPECT_LT(maxdiff(w.vel_offset, slope), 1e-9) << "the line's own slope, sample " << j;
    // ... which is the mean velocity over the line: q'(mid) + q'''(mid) T^2 / 24 + O(T^4),
    // the joint jerk q''' by a central difference of the model's accelerations
    const double h = 1e-5;
    const Vec4 jerk = (model_at(P, t_mid + h).qdd - model_at(P, t_mid - h).qdd) / (2.0 * h);
    const Vec4 mean = model_at(P, t_mid).qd + jerk * (kPeriod * kPeriod / 24.0);
    EXPECT_LT(maxdiff(w.vel_offset, mean), 1e-8) << j;
    EXPECT_GT(maxdiff(w.vel_offset, model_at(P, t_mid).qd), 1e-6) << "the T^2 term is seen, sample " << j;
    EXPECT_GT(maxdiff(w.vel_offset, model_at(P, t_knot).qd), 1e-3) << "not the knot's velocity, sample " << j;
    expect_at("torque offset", j, w.tau_offset, t_mid, 0.5 * kPeriod, kTolTau, &JointTarget::tau_ff, P);
  }
}

// Without delay compensation the setting does not matter: target and offsets for the
// pose's own instant t(k+1).
TEST(CspTiming, UncompensatedSetpointsAtThePoseInstant) {
  const auto P = delta::model::default_params();
  for (CspInterpolation in : {CspInterpolation::Cubic, CspInterpolation::Linear, CspInterpolation::Hold}) {
    Setting s;
    s.interp = in;
    s.compensate = false;
    const StreamRun r = run_stream(s);
    ASSERT_TRUE(r.running);
    for (int j = 0; j < kSamples; ++j) {
      const Written& w = r.w[static_cast<std::size_t>(j)];
      const double t = j * kPeriod;
      expect_at("target", j, w.target, t, kPeriod, kTolQ, &JointTarget::q, P);
      expect_at("velocity offset", j, w.vel_offset, t, kPeriod, kTolQd, &JointTarget::qd, P);
      expect_at("torque offset", j, w.tau_offset, t, kPeriod, kTolTau, &JointTarget::tau_ff, P);
    }
  }
}

// CST modes ignore the drives' CSP interpolation: the same torques bit for bit, and the
// stream is not advanced by the extra period (which would change them).
TEST(CspTiming, CstIgnoresTheCspInterpolation) {
  for (ControlMode m : {ControlMode::CstPd, ControlMode::CstComputedTorque}) {
    Setting a;
    a.mode = m;
    a.interp = CspInterpolation::Cubic;
    Setting b = a;
    b.interp = CspInterpolation::Hold;
    const StreamRun ra = run_stream(a), rb = run_stream(b);
    ASSERT_TRUE(ra.running && rb.running) << mode_name(m);
    double moved = 0.0;
    for (std::size_t j = 0; j < ra.w.size(); ++j) {
      EXPECT_EQ(ra.w[j].torque, rb.w[j].torque) << mode_name(m) << " cycle " << j;
      EXPECT_EQ(ra.w[j].target, rb.w[j].target) << mode_name(m) << " cycle " << j;
      if (j > 0) moved = std::max(moved, maxdiff(ra.w[j].torque, ra.w[j - 1].torque));
    }
    EXPECT_GT(moved, 0.0) << "the torques change along the trajectory";
  }
}

// The look-ahead: the source's own samples for the later instants, on a trajectory where
// the constant-jerk advance is visibly off. Whole periods on: the sample itself (exact);
// half a period on: the quintic Hermite of the two samples around it (model::hermite5,
// whose own accuracy tests/model checks), computed here independently. Every type, lead 1
// and 2.
TEST(CspTiming, LookAheadReadsTheInstantsFromTheSource) {
  const auto P = delta::model::default_params();
  // the model at trajectory time t as the look-ahead must give it
  auto want_at = [&](double t) {
    const double m = t / kPeriod;
    const double whole = std::floor(m + 1e-9);
    CartesianSample x = wavy_pose(whole * kPeriod);
    if (m - whole > 1e-9) x = delta::model::hermite5(x, wavy_pose((whole + 1.0) * kPeriod), kPeriod, m - whole);
    KinData kd;
    JointTarget jt;
    EXPECT_TRUE(joint_target(P, Reduction::Full, kPayload, x, kd, jt).ok()) << t;
    return jt;
  };
  for (const std::uint32_t lead : {1u, 2u}) {
    for (CspInterpolation in : {CspInterpolation::Cubic, CspInterpolation::Linear, CspInterpolation::Hold}) {
      Setting s;
      s.interp = in;
      s.lead = lead;
      s.pose = wavy_pose;
      s.lookahead = true;
      const StreamRun ahead = run_stream(s);
      s.lookahead = false;
      const StreamRun advanced = run_stream(s);
      ASSERT_TRUE(ahead.running && advanced.running) << interpolation_name(in);
      double worst_ahead = 0.0, worst_advanced = 0.0;
      for (int j = 1; j + static_cast<int>(lead) + 1 < kSamples; ++j) {
        const std::size_t k = static_cast<std::size_t>(j);
        const double t_act = (j + static_cast<int>(lead) - 1) * kPeriod;
        const double t_q = t_act + (in == CspInterpolation::Hold ? 0.5 : 1.0) * kPeriod;
        const double t_tau = t_act + (in == CspInterpolation::Cubic ? 1.0 : 0.5) * kPeriod;
        const Vec4 want_q = want_at(t_q).q, want_tau = want_at(t_tau).tau_ff;
        EXPECT_LT(maxdiff(ahead.w[k].target, want_q), kTolQ) << interpolation_name(in) << " sample " << j;
        EXPECT_LT(maxdiff(ahead.w[k].tau_offset, want_tau), kTolTau) << interpolation_name(in) << " sample " << j;
        // and those are the trajectory's own instants (to the quintic's accuracy)
        EXPECT_LT(maxdiff(want_q, model_at(P, t_q, wavy_pose).q), 1e-10) << j;
        EXPECT_GT(maxdiff(model_at(P, t_q + 0.5 * kPeriod, wavy_pose).q, want_q), 1e-5) << "instants told apart";
        worst_ahead = std::max(worst_ahead, maxdiff(ahead.w[k].target, model_at(P, t_q, wavy_pose).q));
        if (j >= 3) worst_advanced = std::max(worst_advanced, maxdiff(advanced.w[k].target, model_at(P, t_q, wavy_pose).q));
      }
      std::printf("%s, lead %u: target error with the look-ahead %.2e rad, advanced at constant jerk %.2e rad\n",
                  interpolation_name(in), lead, worst_ahead, worst_advanced);
      EXPECT_GT(worst_advanced, 100.0 * std::max(worst_ahead, 1e-12)) << "the look-ahead made a difference";
    }
  }
}

// Cubic drives ramp the torque offset linearly between knots; with the correction each
// knot is tau(t) - tau''(t) T^2 / 12, tau'' the second difference of this knot's, the
// last's and the next's feedforward (the look-ahead's exact instants here): the ramp's
// mean over a period is then that of tau (to O(T^4)). The first knot (no last) is tau(t).
TEST(CspTiming, CubicTorqueKnotsCorrectedForTheRamp) {
  const auto P = delta::model::default_params();
  Setting s;
  s.pose = wavy_pose;
  s.lookahead = true;
  s.ramp_correction = true;
  const StreamRun r = run_stream(s);
  ASSERT_TRUE(r.running);
  double worst_chord = 0.0, worst_corrected = 0.0;
  for (int j = 0; j + 3 < kSamples; ++j) {
    const Written& w = r.w[static_cast<std::size_t>(j)];
    const double t = (j + 1) * kPeriod;  // the knot
    const Vec4 tau = model_at(P, t, wavy_pose).tau_ff;
    if (j == 0) {
      EXPECT_LT(maxdiff(w.tau_offset, tau), kTolTau) << "no knot before the first";
      continue;
    }
    const Vec4 second = model_at(P, t + kPeriod, wavy_pose).tau_ff - 2.0 * tau + model_at(P, t - kPeriod, wavy_pose).tau_ff;
    EXPECT_LT(maxdiff(w.tau_offset, tau - second / 12.0), kTolTau) << j;
    EXPECT_LT(maxdiff(w.target, model_at(P, t, wavy_pose).q), kTolQ) << "positions are not corrected, sample " << j;
    // the ramp's mean over the period before this knot against the mean of tau over it
    // (Simpson's rule on the model, exact to O(T^4) here): the correction is what makes them agree
    const Written& before = r.w[static_cast<std::size_t>(j - 1)];
    const Vec4 mean = (model_at(P, t - kPeriod, wavy_pose).tau_ff + 4.0 * model_at(P, t - 0.5 * kPeriod, wavy_pose).tau_ff +
                       tau) / 6.0;
    if (j >= 2) {
      worst_corrected = std::max(worst_corrected, maxdiff(0.5 * (w.tau_offset + before.tau_offset), mean));
      worst_chord = std::max(worst_chord, maxdiff(0.5 * (tau + model_at(P, t - kPeriod, wavy_pose).tau_ff), mean));
    }
  }
  std::printf("torque ramp's mean against tau's over a period: %.2e N m uncorrected, %.2e N m corrected\n",
              worst_chord, worst_corrected);
  EXPECT_LT(worst_corrected, 0.05 * worst_chord);
}
