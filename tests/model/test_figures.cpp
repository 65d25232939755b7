// The errata's check figures on the report's test trajectory (50)-(52), full model,
// default parameters: cranks -40.4 .. 56.5 deg, cond(J) <= 2.7, peak speed 7.86 m/s,
// peak acceleration 244 m/s^2, peak crank torque 56.3 N m (107.6 N m with 0.5 kg payload),
// RMS 16.8 N m (over the three cranks and time, no payload).
//
// The quoted figures have three significant digits (+-0.05 in the last one). A peak taken
// from samples at spacing Delta lies below the true peak by at most max|tau''| Delta^2 / 8
// (a parabola through the maximum); the errata's torque peaks are such sampled peaks: they
// are reproduced by sampling at 200 Hz, while the continuous peaks are 56.37 and 107.96 N m.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "delta/model/dynamics.hpp"
#include "delta/model/trajectory.hpp"

namespace dm = delta::model;
using dm::Vec3;

namespace {

struct Figures {
  double q_min = 1e9, q_max = -1e9, cond_max = 0.0, v_max = 0.0, a_max = 0.0;
  double tau_peak = 0.0, tau_rms = 0.0, tau_dd_max = 0.0;
};

Figures figures(double dt, double payload) {
  const dm::Params P = dm::default_params();
  const long n = std::lround(dm::kTestTrajectoryDuration / dt);
  Figures f;
  double sum2 = 0.0;
  Vec3 prev2 = Vec3::Zero(), prev1 = Vec3::Zero();
  for (long k = 0; k <= n; ++k) {
    const dm::CartesianSample s = dm::test_trajectory(static_cast<double>(k) * dt);
    dm::KinData kd;
    EXPECT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
    EXPECT_TRUE(dm::differential_kinematics(P, s.pd, s.pdd, kd).ok());
    dm::Vec4 tau;
    EXPECT_TRUE(
        dm::inverse_dynamics(P, dm::mass_model(P, dm::Reduction::Full, payload, s.p), kd, 0.0, 0.0, tau).ok());
    const Vec3 t3 = tau.head<3>();
    f.q_min = std::min(f.q_min, kd.q.minCoeff());
    f.q_max = std::max(f.q_max, kd.q.maxCoeff());
    f.cond_max = std::max(f.cond_max, dm::condition_number(kd.J));
    f.v_max = std::max(f.v_max, s.pd.norm());
    f.a_max = std::max(f.a_max, s.pdd.norm());
    f.tau_peak = std::max(f.tau_peak, t3.cwiseAbs().maxCoeff());
    sum2 += t3.squaredNorm();
    if (k >= 2)
      f.tau_dd_max = std::max(f.tau_dd_max, ((t3 - 2.0 * prev1 + prev2) / (dt * dt)).cwiseAbs().maxCoeff());
    prev2 = prev1;
    prev1 = t3;
  }
  f.tau_rms = std::sqrt(sum2 / (3.0 * static_cast<double>(n + 1)));
  return f;
}

constexpr double kDeg = 180.0 / M_PI;
constexpr double kRound = 0.05;  // half a unit of the quoted figures' last digit

}  // namespace

TEST(ModelFigures, TestTrajectoryWithoutPayload) {
  const Figures dense = figures(1e-4, 0.0);
  const Figures at200 = figures(5e-3, 0.0);
  std::cout.precision(6);
  std::cout << "test trajectory, dt = 0.1 ms: cranks " << dense.q_min * kDeg << " .. " << dense.q_max * kDeg
            << " deg, cond(J) <= " << dense.cond_max << ", |v| <= " << dense.v_max << " m/s, |a| <= "
            << dense.a_max << " m/s^2, peak |tau| " << dense.tau_peak << " N m (at 200 Hz: " << at200.tau_peak
            << "), RMS " << dense.tau_rms << " N m, max |tau''| " << dense.tau_dd_max << " N m/s^2\n";
  EXPECT_NEAR(dense.q_min * kDeg, -40.4, kRound);
  EXPECT_NEAR(dense.q_max * kDeg, 56.5, kRound);
  EXPECT_LE(dense.cond_max, 2.7);
  EXPECT_GT(dense.cond_max, 2.6);  // and it is a sharp bound, not a loose one
  EXPECT_NEAR(dense.v_max, 7.86, 0.005);
  EXPECT_NEAR(dense.a_max, 244.0, 0.5);
  EXPECT_NEAR(dense.tau_rms, 16.8, kRound);
  // The sampled peak reproduces the quoted one; the continuous peak is within the
  // sampling bound of it.
  EXPECT_NEAR(at200.tau_peak, 56.3, kRound);
  const double delta = 5e-3;
  EXPECT_LE(dense.tau_peak - at200.tau_peak, dense.tau_dd_max * delta * delta / 8.0);
  EXPECT_GE(dense.tau_peak, at200.tau_peak);
}

TEST(ModelFigures, TestTrajectoryWithHalfAKilogramPayload) {
  const Figures dense = figures(1e-4, 0.5);
  const Figures at200 = figures(5e-3, 0.5);
  std::cout << "with 0.5 kg payload: peak |tau| " << dense.tau_peak << " N m (at 200 Hz: " << at200.tau_peak
            << "), RMS " << dense.tau_rms << " N m\n";
  EXPECT_NEAR(at200.tau_peak, 107.6, kRound);
  const double delta = 5e-3;
  EXPECT_LE(dense.tau_peak - at200.tau_peak, dense.tau_dd_max * delta * delta / 8.0);
  EXPECT_GE(dense.tau_peak, at200.tau_peak);
}
