// Delay compensation at the pure level: the model's state prediction against a fine
// integration, the gain rule's phase margin from its transfer function, and the CST laws
// in closed loop against a plant simulated here with the node's timing (the feedback read
// in cycle k is the state at t(k-1); the torque computed in cycle k is held from t(k+1)
// to t(k+2)), with and without compensation.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>
#include <vector>

#include "control_rig.hpp"
#include "delta/control/ramp_in.hpp"

using namespace delta::control;
using namespace delta::control::test;

namespace {

constexpr double kPayload = 0.5;  ///< the plant's true payload [kg]

/// The controller's joint-space model as a plant: classical Runge-Kutta (4th order) at
/// `substeps` per period with the torque held over the period, the fourth axis a pure
/// inertia. Written here, independent of predict_state().
struct ModelPlant {
  const delta::model::Params& P;
  double payload;
  double theta_phi;
  JointState x;
  KinData kd{};
  bool ok = true;

  ModelPlant(const delta::model::Params& p, double m, const Vec4& q0) : P(p), payload(m) {
    theta_phi = delta::model::mass_model(P, Reduction::Full, m, Vec3(0, 0, -0.7556)).Theta_Tphi;
    x.q = q0;
    x.qd.setZero();
  }
  Vec4 accel(const JointState& s, const Vec4& tau) {
    Mat3 M;
    Vec3 h;
    Vec4 a = Vec4::Zero();
    if (!actual_joint_model(P, Reduction::Full, payload, s, kd, M, h).ok()) {
      ok = false;
      return a;
    }
    a.head<3>() = M.ldlt().solve(tau.head<3>() - h);
    a[3] = tau[3] / theta_phi;
    return a;
  }
  void advance(const Vec4& tau, double period, int substeps = 4) {
    const double dt = period / substeps;
    for (int i = 0; i < substeps && ok; ++i) {
      const JointState s1 = x;
      const Vec4 a1 = accel(s1, tau);
      JointState s2;
      s2.q = x.q + 0.5 * dt * s1.qd;
      s2.qd = x.qd + 0.5 * dt * a1;
      const Vec4 a2 = accel(s2, tau);
      JointState s3;
      s3.q = x.q + 0.5 * dt * s2.qd;
      s3.qd = x.qd + 0.5 * dt * a2;
      const Vec4 a3 = accel(s3, tau);
      JointState s4;
      s4.q = x.q + dt * s3.qd;
      s4.qd = x.qd + dt * a3;
      const Vec4 a4 = accel(s4, tau);
      x.q += dt / 6.0 * (s1.qd + 2.0 * s2.qd + 2.0 * s3.qd + s4.qd);
      x.qd += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    }
  }
};

/// The report's test trajectory entered from rest over `ramp` [s] (ramp_in.hpp), sampled
/// at `period` over [0, duration].
std::vector<CartesianSample> gentle_trajectory(double period, double duration, double ramp = 1.0) {
  std::vector<CartesianSample> v;
  const CartesianSample s0 = delta::model::test_trajectory(0.0);
  for (int k = 0; k * period <= duration + 1e-12; ++k) {
    const double t = k * period;
    v.push_back(ramp_in(delta::model::test_trajectory(t), s0, t, ramp));
  }
  return v;
}

struct LoopRun {
  double rms_m = 0.0;  ///< Cartesian path error: desired pose of cycle k vs the plant at t(k+1)
  double max_m = 0.0;
  double peak_tau = 0.0;  ///< largest commanded crank torque [N m]
  std::size_t n = 0;
  bool completed = false;  ///< ran to the end of the trajectory in Running
};

struct LoopCase {
  ControlMode mode = ControlMode::CstComputedTorque;
  double period = 4e-3;
  bool compensate = true;
  double belief = kPayload;  ///< the controller's payload belief [kg]
  const CtGains* ct = nullptr;  ///< nullptr: the derived gains
  double duration = 2.0;
};

/// The controller in closed loop with the node's timing against the model plant.
LoopRun run_loop(const LoopCase& c) {
  Rig r;
  r.cfg.period = c.period;
  r.cfg.mode = c.mode;
  r.cfg.payload = c.belief;
  r.cfg.delay_compensation = c.compensate;
  if (c.ct != nullptr) r.cfg.ct = *c.ct;
  r.make();
  const TrajectoryPoseSource src(gentle_trajectory(c.period, c.duration));
  r.c->set_pose_source(&src);
  const Vec4 q0 = joints_at(r.P, src.samples().front());
  r.bring_up(q0);
  ModelPlant plant(r.P, kPayload, q0);
  JointState fb = plant.x;  // the state at t(k-1), read in cycle k
  Vec4 held = drive_values(r.out, &DriveSetpoint::torque);  // the torque of cycle k-1, held over [t(k), t(k+1)]
  LoopRun out;
  double s2 = 0.0;
  for (std::uint64_t k = 0; k < src.size(); ++k) {
    r.set_actual(fb.q, fb.qd);
    r.step();
    if (r.out.state != SupervisorState::Running) return out;
    const Vec4 tau = drive_values(r.out, &DriveSetpoint::torque);
    out.peak_tau = std::max(out.peak_tau, tau.head<3>().cwiseAbs().maxCoeff());
    fb = plant.x;  // t(k)
    plant.advance(held, c.period);
    held = tau;
    if (!plant.ok) return out;
    if (k < 5) continue;  // the first poses
    Vec3 p;
    if (!delta::model::forward_kinematics(r.P, plant.x.q.head<3>(), p).ok()) return out;
    const double e = (p - r.out.diag.desired.p).norm();  // the plant at t(k+1) vs the pose for t(k+1)
    s2 += e * e;
    out.max_m = std::max(out.max_m, e);
    ++out.n;
  }
  out.rms_m = std::sqrt(s2 / static_cast<double>(out.n));
  out.completed = true;
  return out;
}

void print(const char* what, const LoopRun& r) {
  std::printf("%-58s path error RMS %.3e m, max %.3e m, peak torque %.1f N m (%zu cycles)\n", what, r.rms_m,
              r.max_m, r.peak_tau, r.n);
}

}  // namespace

// One midpoint step of predict_state() against the plant integrated finely (RK4): local error
// O(dt^3), so halving dt divides it by about 8 (between 6 and 10 allows for the
// higher-order terms); and the fourth axis (a pure inertia) exactly.
TEST(DelayCompensation, PredictStateIsSecondOrderAccurate) {
  const auto P = delta::model::default_params();
  const CartesianSample s = delta::model::test_trajectory(0.3);
  KinData kd;
  JointTarget jt;
  ASSERT_TRUE(joint_target(P, Reduction::Full, kPayload, s, kd, jt).ok());
  const double theta = delta::model::mass_model(P, Reduction::Full, kPayload, s.p).Theta_Tphi;
  // A torque that does not keep to the trajectory: 20 % more than the feedforward.
  const Vec4 tau = 1.2 * jt.tau_ff + Vec4(0, 0, 0, 0.5);
  JointState a;
  a.q = jt.q;
  a.qd = jt.qd;
  double err[2] = {0, 0};
  const double dts[2] = {4e-3, 2e-3};
  for (int i = 0; i < 2; ++i) {
    JointState pred;
    ASSERT_TRUE(predict_state(P, Reduction::Full, kPayload, theta, a, tau, dts[i], kd, pred).ok());
    ModelPlant fine(P, kPayload, a.q);
    fine.x = a;
    fine.theta_phi = theta;
    fine.advance(tau, dts[i], 64);
    ASSERT_TRUE(fine.ok);
    err[i] = (pred.q - fine.x.q).head<3>().cwiseAbs().maxCoeff();
    const double phi = a.q[3] + a.qd[3] * dts[i] + 0.5 * tau[3] / theta * dts[i] * dts[i];
    EXPECT_NEAR(pred.q[3], phi, 1e-15) << "phi: a constant acceleration, exact";
    // The state did move: the step is not trivially right.
    EXPECT_GT((pred.q - a.q).head<3>().cwiseAbs().maxCoeff(), 1e3 * err[i]);
  }
  std::printf("prediction error over 4 ms %.3e rad, over 2 ms %.3e rad (ratio %.2f)\n", err[0], err[1],
              err[0] / err[1]);
  EXPECT_GT(err[0] / err[1], 6.0);
  EXPECT_LT(err[0] / err[1], 10.0);
}

// The rule's figures from the open loop L(jw) = (Kd jw + Kp) e^{-jw tau_d} / (jw)^2:
// crossover where |L| = 1, phase margin 180 deg + arg L there.
TEST(DelayCompensation, GainRuleLeavesTheDocumentedPhaseMargin) {
  for (double tau_d : {0.5e-3, 2e-3, 10e-3}) {
    const CtGains g = ct_gains_for_delay(tau_d);
    const double w = gain_bandwidth(tau_d);
    EXPECT_DOUBLE_EQ(g.kp[0], w * w);
    EXPECT_DOUBLE_EQ(g.kd[3], 2.0 * w);
    auto L = [&](double x) {
      const std::complex<double> s(0.0, x);
      return (g.kd[0] * s + g.kp[0]) * std::exp(-s * tau_d) / (s * s);
    };
    double lo = 0.1 * w, hi = 10.0 * w;  // |L| falls monotonically here
    for (int i = 0; i < 200; ++i) {
      const double mid = std::sqrt(lo * hi);
      (std::abs(L(mid)) > 1.0 ? lo : hi) = mid;
    }
    const double pm = 180.0 + std::arg(L(lo)) * 180.0 / std::numbers::pi;
    EXPECT_NEAR(lo / w, 2.058, 1e-3);
    EXPECT_NEAR(pm, 56.7, 0.1) << tau_d;
  }
  // PD gains scale with the inertia each joint sees.
  Mat3 M;
  M << 2.0, 0.1, 0.1, 0.1, 3.0, 0.1, 0.1, 0.1, 4.0;
  const PdGains pd = pd_gains_for_delay(2e-3, M, 0.01);
  const CtGains ct = ct_gains_for_delay(2e-3);
  const double lmin = Eigen::SelfAdjointEigenSolver<Mat3>(M).eigenvalues().minCoeff();
  EXPECT_LT(lmin, 2.0);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(pd.kp[j], lmin * ct.kp[j], 1e-9 * ct.kp[j]) << j;
  EXPECT_DOUBLE_EQ(pd.kd[3], 0.01 * ct.kd[3]);
}

// Entries left < 0 are derived from the loop delay; given entries are kept.
TEST(DelayCompensation, DefaultGainsFollowTheLoopDelay) {
  for (bool comp : {true, false}) {
    Rig r;
    r.cfg.period = 4e-3;
    r.cfg.delay_compensation = comp;
    r.cfg.ct.kp[2] = 123.0;
    r.make();
    const double tau_d = comp ? 2e-3 : 10e-3;  // T/2, or (1 + 1 + 1/2) T
    EXPECT_DOUBLE_EQ(r.c->loop_delay(), tau_d);
    const CtGains g = ct_gains_for_delay(tau_d);
    const auto& c = r.c->config();
    EXPECT_DOUBLE_EQ(c.ct.kp[0], g.kp[0]);
    EXPECT_DOUBLE_EQ(c.ct.kd[1], g.kd[1]);
    EXPECT_DOUBLE_EQ(c.ct.kp[2], 123.0);
    for (int j = 0; j < 4; ++j) {
      EXPECT_GT(c.pd.kp[j], 0.0) << j;
      EXPECT_NEAR(c.pd.kd[j] * c.pd.kd[j] / c.pd.kp[j], 4.0 * c.pd.kp[j] / (g.kp[0]), 1e-9 * c.pd.kp[j])
          << "kd^2 / kp = 4 m: critically damped at the rule's w";
    }
  }
  ControllerConfig bad;
  bad.feedback_age_cycles = 5;
  bad.setpoint_lead_cycles = 4;
  EXPECT_NE(validate(bad), nullptr);
}

// CSP: the target position is for the act time (the pose), the offsets for the middle of
// the hold interval: the pose advanced by T/2 at constant jerk.
TEST(DelayCompensation, CspOffsetsAtTheMiddleOfTheHold) {
  // Drives that hold (no interpolation), the pose advanced at constant jerk (no look-ahead:
  // as for poses from the bus): target and offsets for the middle of the period they hold.
  Rig r;
  r.cfg.mode = ControlMode::CspTorque;
  r.cfg.payload = kPayload;
  r.cfg.interpolation.fill(CspInterpolation::Hold);
  r.cfg.pose_lookahead = false;
  r.make();
  const double T = r.cfg.period;
  const TestTrajectorySource src(T, 1.0, 1.0);
  r.c->set_pose_source(&src);
  r.bring_up_at_start(src);
  PoseMessage m;
  KinData kd;
  for (std::uint64_t j = 0; j < 20; ++j) {
    src.sample(j, m);
    JointTarget at, mid;
    ASSERT_TRUE(joint_target(r.P, r.cfg.reduction, kPayload, m.sample, kd, at).ok());
    // constant jerk from the last two poses once the stream has given two (j >= 2; the
    // first pose is the start check's)
    Vec3 jerk = Vec3::Zero();
    if (j >= 2) {
      PoseMessage prev;
      src.sample(j - 1, prev);
      jerk = (m.sample.pdd - prev.sample.pdd) / T;
    }
    const double h = 0.5 * T;
    CartesianSample s = m.sample;
    s.p += h * s.pd + h * h / 2 * s.pdd + h * h * h / 6 * jerk;
    s.pd += h * s.pdd + h * h / 2 * jerk;
    s.pdd += h * jerk;
    s.phi += h * s.phid + h * h / 2 * s.phidd;  // the test trajectory keeps phi still
    s.phid += h * s.phidd;
    ASSERT_TRUE(joint_target(r.P, r.cfg.reduction, kPayload, s, kd, mid).ok());
    r.set_actual(at.q, at.qd);
    r.step();
    ASSERT_EQ(r.out.state, SupervisorState::Running);
    for (std::size_t i = 0; i < kDrives; ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      EXPECT_NEAR(r.out.drives[i].position, mid.q[ii], 1e-12) << j;
      EXPECT_NEAR(r.out.drives[i].velocity_offset, mid.qd[ii], 1e-12) << j;
      EXPECT_NEAR(r.out.drives[i].torque_offset, mid.tau_ff[ii], 1e-9) << j;
    }
    // the offsets did move over half a period (the test is not blind to the shift)
    EXPECT_GT((mid.qd - at.qd).cwiseAbs().maxCoeff(), 1e-3) << j;
  }
}

// Computed torque against the delayed plant at 250 Hz, the gains of the node's closed-loop
// test (1600 / 80) for both: the prediction removes the delay error, so the compensated
// law tracks much better; with the exact model it is close to the prediction's own error.
TEST(DelayCompensation, ComputedTorqueTracksDespiteTheDelay) {
  CtGains g;
  g.kp = Vec4::Constant(1600.0);
  g.kd = Vec4::Constant(80.0);
  LoopCase c;
  c.ct = &g;
  c.compensate = false;
  const LoopRun off = run_loop(c);
  c.compensate = true;
  const LoopRun on = run_loop(c);
  print("CST computed torque 250 Hz, Kp 1600 Kd 80, uncompensated:", off);
  print("CST computed torque 250 Hz, Kp 1600 Kd 80, compensated:", on);
  ASSERT_TRUE(off.completed);
  ASSERT_TRUE(on.completed);
  EXPECT_GT(off.rms_m, 1e-3) << "the delay costs millimetres uncompensated";
  EXPECT_LT(on.rms_m, 0.05 * off.rms_m);
  EXPECT_LT(on.max_m, 0.05 * off.max_m);
}

// With the derived gains (both variants) and with the payload belief 10 % low, the
// compensated laws stay stable and ahead; PD plus feedforward likewise.
TEST(DelayCompensation, DerivedGainsAndModelErrorAt250Hz) {
  for (ControlMode mode : {ControlMode::CstComputedTorque, ControlMode::CstPd}) {
    LoopCase c;
    c.mode = mode;
    c.compensate = false;
    const LoopRun off = run_loop(c);
    c.compensate = true;
    const LoopRun on = run_loop(c);
    c.belief = 0.9 * kPayload;
    const LoopRun low = run_loop(c);
    std::printf("%s, derived gains:\n", mode_name(mode));
    print("  uncompensated", off);
    print("  compensated", on);
    print("  compensated, payload belief -10 %", low);
    ASSERT_TRUE(off.completed && on.completed && low.completed) << mode_name(mode);
    EXPECT_LT(on.rms_m, 0.1 * off.rms_m) << mode_name(mode);
    EXPECT_LT(low.rms_m, 0.5 * off.rms_m) << mode_name(mode);
    // No oscillation into the torque limit (150 N m; a Nyquist-rate oscillation of the
    // symmetric crank mode saturated it with gains from M's diagonal).
    const double tau_max = ControllerConfig{}.limits.joint.tau_max[0];
    EXPECT_LT(on.peak_tau, 0.8 * tau_max) << mode_name(mode);
    EXPECT_LT(low.peak_tau, 0.8 * tau_max) << mode_name(mode);
  }
}
