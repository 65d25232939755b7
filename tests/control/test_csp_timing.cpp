// The instants the CSP setpoints of a cycle belong to (controller.hpp, "Timing").
//
// Notation: t(k) is the instant of SYNC k; cycle k receives the pose for t(k+1) (the
// interpolator's contract, kPoseLeadCycles) and its RPDOs are latched at SYNC
// k + setpoint_lead_cycles (default k+1).
//   csp_interpolation: cubic   the drives reach a latched knot one period later, so the
//                              target 0x607A, the velocity offset 0x60B1 and the torque
//                              offset 0x60B2 of cycle k all belong to t(k + lead + 1),
//                              t(k+2) by default;
//   csp_interpolation: hold    target for t(k + lead), offsets for the middle of the hold
//                              interval, t(k + lead + 1/2);
//   delay_compensation: false  everything for the pose's own instant t(k+1).
//
// The pose stream here is a polynomial of degree three in time (constant jerk) on all four
// axes, so the controller's constant-jerk advance of a pose is exact once the stream has
// given the jerk, and each setpoint can be compared with the model's IK, qd and inverse
// dynamics of the trajectory evaluated directly at the instant it belongs to. Each check
// also makes sure the neighbouring instants (one period, or half a period, either side)
// are far outside its tolerance, so an off-by-one period would fail it.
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
JointTarget model_at(const delta::model::Params& P, double t) {
  KinData kd;
  JointTarget jt;
  EXPECT_TRUE(joint_target(P, Reduction::Full, kPayload, cubic_pose(t), kd, jt).ok()) << t;
  return jt;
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
};

/// The controller fed the constant-jerk stream from its pose source; the drives report
/// the model's state at the pose's instant (what they follow has no influence on the CSP
/// setpoints, which depend on the poses only).
StreamRun run_stream(const Setting& st) {
  Rig r;
  r.cfg.period = kPeriod;
  r.cfg.mode = st.mode;
  r.cfg.csp_interpolation = st.interp;
  r.cfg.delay_compensation = st.compensate;
  r.cfg.setpoint_lead_cycles = st.lead;
  r.cfg.payload = kPayload;
  r.make();
  std::vector<CartesianSample> v;
  for (int j = 0; j < kSamples; ++j) v.push_back(cubic_pose(j * kPeriod));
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
               Vec4 JointTarget::*field, const delta::model::Params& P) {
  const Vec4 want = model_at(P, t).*field;
  EXPECT_LT(maxdiff(got, want), tol) << what << " of sample " << j << " at t = " << t;
  for (const double s : {-dt, dt}) {
    if (t + s < 0.0) continue;
    EXPECT_GT(maxdiff(model_at(P, t + s).*field, want), kSeparation * tol)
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

// The old setting (hold): the target for the act time t(k+1), the offsets for the middle
// of the hold interval t(k+1) .. t(k+2). The half-period neighbours are told apart.
TEST(CspTiming, HoldTargetAtTheActTimeOffsetsAtTheMiddleOfTheHold) {
  const auto P = delta::model::default_params();
  Setting s;
  s.interp = CspInterpolation::Hold;
  const StreamRun r = run_stream(s);
  ASSERT_TRUE(r.running);
  for (int j = 2; j < kSamples; ++j) {
    const Written& w = r.w[static_cast<std::size_t>(j)];
    const double t_act = j * kPeriod, t_mid = t_act + 0.5 * kPeriod;
    expect_at("target", j, w.target, t_act, kPeriod, kTolQ, &JointTarget::q, P);
    expect_at("velocity offset", j, w.vel_offset, t_mid, 0.5 * kPeriod, kTolQd, &JointTarget::qd, P);
    expect_at("torque offset", j, w.tau_offset, t_mid, 0.5 * kPeriod, kTolTau, &JointTarget::tau_ff, P);
  }
}

// Without delay compensation the setting does not matter: target and offsets for the
// pose's own instant t(k+1).
TEST(CspTiming, UncompensatedSetpointsAtThePoseInstant) {
  const auto P = delta::model::default_params();
  for (CspInterpolation in : {CspInterpolation::Cubic, CspInterpolation::Hold}) {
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

// CST modes ignore csp_interpolation: the same torques bit for bit, and the stream is
// not advanced by the extra period (which would change them).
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
