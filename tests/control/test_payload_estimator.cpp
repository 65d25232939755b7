// The online payload estimate (payload_estimator.hpp): the recursive estimate on its own
// (convergence, forgetting, bounds, observability) and inside the controller, where the
// measured torque of an instant must meet the model of that same instant.
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>

#include "control_rig.hpp"
#include "delta/control/payload_estimator.hpp"
#include "delta/model/trajectory.hpp"

using namespace delta::control;
using namespace delta::control::test;
using delta::model::Vec3;

namespace {

PayloadEstimator make(double period = 1e-3, double max = 2.0, const delta::model::Friction& f = {}) {
  PayloadEstimatorConfig c;
  c.mode = PayloadEstimation::Report;
  c.time_constant = 0.1;
  PayloadEstimator e;
  e.configure(c, period, max, f);
  return e;
}

}  // namespace

TEST(PayloadEstimator, ConvergesForgetsAndIsBounded) {
  PayloadEstimator e = make();
  e.reset(0.0);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, 0.5);  // N m
  const Vec3 qd(1.0, -1.0, 2.0);
  auto feed = [&](double truth, int n) {
    for (int k = 0; k < n; ++k) {
      const double a = std::sin(0.01 * (k + 1));
      const Vec3 y(5.0 + 20.0 * a, 5.0 - 15.0 * a, 6.0 + 10.0 * a);  // N m / kg
      const Vec3 r = truth * y + Vec3(noise(rng), noise(rng), noise(rng));
      EXPECT_TRUE(e.update(y, r, qd));
    }
  };
  feed(0.5, 500);  // 0.5 s at 1 kHz: e^-5 of the start is left
  EXPECT_NEAR(e.estimate(), 0.5, 0.025);
  feed(0.0, 500);  // released
  EXPECT_LT(e.estimate(), 0.025);
  EXPECT_GE(e.estimate(), 0.0);
  feed(5.0, 500);  // beyond max_payload: held at the bound
  EXPECT_EQ(e.estimate(), 2.0);
  EXPECT_EQ(e.updates(), 1500u);
  // non-finite input is ignored, the estimate stays
  EXPECT_FALSE(e.update(Vec3(NAN, 1, 1), Vec3::Ones(), qd));
  EXPECT_FALSE(e.update(Vec3::Ones(), Vec3(1, INFINITY, 1), qd));
  EXPECT_EQ(e.estimate(), 2.0);
  e.reset(0.7);
  EXPECT_EQ(e.estimate(), 0.7);
  EXPECT_EQ(e.information(), 0.0);
}

// Unobservable instants change nothing: too little information (no load on the rows
// taken), and at standstill with Coulomb friction a crank's row is left out.
TEST(PayloadEstimator, UpdatesOnlyWhenObservable) {
  delta::model::Friction f;
  f.coulomb = {1.0, 0.0, 1.0, 0.0};
  f.smoothing = 0.05;
  PayloadEstimator e = make(1e-3, 2.0, f);
  EXPECT_DOUBLE_EQ(e.min_speed(), 0.15);  // 3 x smoothing
  e.reset(0.3);
  const Vec3 y(5.0, 5.0, 5.0);
  // cranks 1 and 3 at rest (they have Coulomb friction), crank 2 moves: only its row counts
  EXPECT_TRUE(e.update(y, Vec3(100.0, 5.0 * 0.6, -100.0), Vec3(0.0, 0.0, 0.1)));
  EXPECT_NEAR(e.estimate(), 0.6, 1e-12);
  // all at rest with a friction-free crank 2 without load: too little information
  EXPECT_FALSE(e.update(Vec3(5.0, 0.5, 5.0), Vec3(100.0, 0.0, -100.0), Vec3::Zero()));
  EXPECT_NEAR(e.estimate(), 0.6, 1e-12);
  EXPECT_EQ(e.updates(), 1u);
  // moving: all three rows
  EXPECT_TRUE(e.update(y, 0.6 * y, Vec3(0.2, -0.2, 0.3)));
}

namespace {

/// The controller on the test trajectory (file source) with a perfect plant whose
/// measured torque is the model's with the true payload `truth`, for the instant the
/// feedback stands for: the target of `back` cycles earlier (feedback age 1 + setpoint
/// lead 1 by default). Returns the estimate after `cycles`.
double run_controller(PayloadEstimation mode, double belief, double truth, int back, int cycles,
                      double* belief_after = nullptr) {
  Rig r;
  r.cfg.period = 1e-3;
  r.cfg.payload = belief;
  r.cfg.payload_estimation.mode = mode;
  r.make();
  const TestTrajectorySource src(1e-3, 0.0, 3.0);
  r.c->set_pose_source(&src);
  r.bring_up_at_start(src);
  std::deque<delta::model::CartesianSample> desired;
  for (int k = 0; k < cycles; ++k) {
    // feedback of the instant `back` cycles before this one
    if (static_cast<int>(desired.size()) >= back) {
      const delta::model::CartesianSample& s = desired[desired.size() - static_cast<std::size_t>(back)];
      delta::model::KinData kd;
      JointTarget jt;
      EXPECT_TRUE(joint_target(r.P, Reduction::Full, truth, s, kd, jt).ok());
      for (std::size_t j = 0; j < 4; ++j) r.in.drives[j].torque = jt.tau_ff[static_cast<Eigen::Index>(j)];
    }
    r.step();
    r.plant_follows();
    desired.push_back(r.out.diag.desired);
    EXPECT_EQ(r.out.diag.payload_belief, r.c->payload());
  }
  if (belief_after != nullptr) *belief_after = r.c->payload();
  return r.out.diag.payload_est;
}

}  // namespace

// In the cycle: with the measured torque of the right instant the estimate is the truth
// (to the model's rounding); one cycle early or late it is off by a thousand times more
// (the alignment matters at the test trajectory's accelerations). Report leaves the belief alone; off estimates
// nothing.
TEST(PayloadEstimatorInController, EstimatesThePayloadAtTheFeedbacksInstant) {
  const double right = run_controller(PayloadEstimation::Report, 0.0, 0.5, 2, 1500);
  EXPECT_NEAR(right, 0.5, 1e-6);
  const double early = run_controller(PayloadEstimation::Report, 0.0, 0.5, 1, 1500);
  const double late = run_controller(PayloadEstimation::Report, 0.0, 0.5, 3, 1500);
  EXPECT_GT(std::abs(early - 0.5), 1e-3);  // 0.7 % here: a thousand times the aligned error
  EXPECT_GT(std::abs(late - 0.5), 1e-3);
  double belief = -1.0;
  run_controller(PayloadEstimation::Report, 0.2, 0.5, 2, 300, &belief);
  EXPECT_EQ(belief, 0.2);
  EXPECT_TRUE(std::isnan(run_controller(PayloadEstimation::Off, 0.0, 0.5, 2, 300)));
}
