// delta-replay's stream: timing and counters, the ramps (rest, continuity, the path's own
// positions), CSV interpolation, and each fault option against the undisturbed stream.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "delta/model/trajectory.hpp"
#include "stream.hpp"

namespace rp = delta::replay;
namespace dm = delta::model;
namespace ctl = delta::control;

namespace {

rp::TrajectorySource test_source(double duration = 1.0) {
  rp::TrajectorySource s;
  s.test_trajectory = true;
  s.duration = duration;
  return s;
}

rp::StreamOptions opts(double rate = 250.0) {
  rp::StreamOptions o;
  o.rate_hz = rate;
  o.with_derivatives = true;
  return o;
}

}  // namespace

TEST(ReplayStream, SetKIsForTheNextCycleWithCounterKPlusLead) {
  rp::PoseStream s(test_source(1.0), opts(250.0));
  ASSERT_EQ(s.size(), 250u);  // tau = 1/250 .. 1 s
  ctl::PoseMessage m;
  for (std::uint64_t k = 0; k < 300; ++k) {
    const auto a = s.next(m);
    if (k >= 250) {
      EXPECT_EQ(a, rp::PoseStream::Answer::Done);
      continue;
    }
    ASSERT_EQ(a, rp::PoseStream::Answer::Send);
    EXPECT_EQ(m.counter, (k + 1) % 256);
    const dm::CartesianSample r = dm::test_trajectory(static_cast<double>(k + 1) / 250.0);
    EXPECT_LT((m.sample.p - r.p).norm(), 1e-12);
    EXPECT_LT((m.sample.pd - r.pd).norm(), 1e-9);
    EXPECT_LT((m.sample.pdd - r.pdd).norm(), 1e-7);
    EXPECT_EQ(s.finished(), k == 249);
  }
  rp::StreamOptions o = opts(250.0);
  o.lead = 3;
  rp::PoseStream l(test_source(1.0), o);
  ASSERT_EQ(l.next(m), rp::PoseStream::Answer::Send);
  EXPECT_EQ(m.counter, 3);
  EXPECT_LT((m.sample.p - dm::test_trajectory(3 / 250.0).p).norm(), 1e-12);
}

TEST(ReplayStream, FdCounterWrapsAt65536AndClassicAt256) {
  rp::StreamOptions o = opts(4000.0);
  o.format = ctl::PoseFrameFormat::Fd;
  rp::PoseStream fd(test_source(20.0), o);
  EXPECT_EQ(fd.set(65534).counter, 65535);
  EXPECT_EQ(fd.set(65535).counter, 0);
  rp::PoseStream cl(test_source(2.0), opts(250.0));
  EXPECT_EQ(cl.set(254).counter, 255);
  EXPECT_EQ(cl.set(255).counter, 0);
}

// The ramp starts at rest at the first pose, is continuous in position, velocity and
// acceleration, ends in the trajectory (delayed by R/2) and stops at rest at the last pose.
TEST(ReplayStream, RampInStartsAtRestAndJoinsTheTrajectorySmoothly) {
  const double R = 0.5, rate = 1000.0;
  rp::StreamOptions o = opts(rate);
  o.ramp_in = R;
  o.hold = 0.2;
  rp::PoseStream s(test_source(2.0), o);
  EXPECT_NEAR(s.duration(), 2.0 + R + 0.2, 1e-12);
  const dm::CartesianSample start = dm::test_trajectory(0.0), end = dm::test_trajectory(2.0);
  const auto& first = s.set(0).sample;
  EXPECT_LT((first.p - start.p).norm(), 1e-6);  // one ms after rest
  EXPECT_LT(first.pd.norm(), 1e-3);
  double max_dv = 0.0, max_da = 0.0, max_speed_ramp = 0.0;
  for (std::size_t j = 1; j < s.size(); ++j) {
    const auto& a = s.set(j - 1).sample;
    const auto& b = s.set(j).sample;
    // velocity is the derivative of position, acceleration of velocity (to O(dt^2))
    max_dv = std::fmax(max_dv, ((b.p - a.p) * rate - 0.5 * (a.pd + b.pd)).norm());
    max_da = std::fmax(max_da, ((b.pd - a.pd) * rate - 0.5 * (a.pdd + b.pdd)).norm());
    if (s.tau(j) < R) max_speed_ramp = std::fmax(max_speed_ramp, b.pd.norm());
  }
  EXPECT_LT(max_dv, 1e-3);
  EXPECT_LT(max_da, 0.5);
  EXPECT_LT(max_speed_ramp, start.pd.norm() * 1.2 + 0.5);
  // after the ramp: the trajectory, R/2 later
  for (const double tau : {0.6, 1.0, 1.7}) {
    const auto j = static_cast<std::size_t>(std::lround(tau * rate)) - 1;
    const dm::CartesianSample r = dm::test_trajectory(tau - R / 2);
    EXPECT_LT((s.set(j).sample.p - r.p).norm(), 1e-12) << tau;
    EXPECT_LT((s.set(j).sample.pd - r.pd).norm(), 1e-9) << tau;
  }
  // the end: rest at the last pose, held
  const auto& last = s.set(s.size() - 1).sample;
  EXPECT_LT((last.p - end.p).norm(), 1e-12);
  EXPECT_EQ(last.pd.norm(), 0.0);
  EXPECT_EQ(last.pdd.norm(), 0.0);
  const auto& ramp_end = s.set(static_cast<std::size_t>(std::lround((2.0 + R) * rate)) - 1).sample;
  EXPECT_LT((ramp_end.p - end.p).norm(), 1e-12);
}

TEST(ReplayStream, TimeWarpIsContinuous) {
  const double R = 0.3, L = 1.0;
  for (const double tau : {R, L, L + R}) {
    const rp::TimeWarp a = rp::time_warp(tau - 1e-9, 0.0, L, R);
    const rp::TimeWarp b = rp::time_warp(tau + 1e-9, 0.0, L, R);
    EXPECT_NEAR(a.sigma, b.sigma, 1e-8) << tau;
    EXPECT_NEAR(a.sigma_d, b.sigma_d, 1e-7) << tau;
    EXPECT_NEAR(a.sigma_dd, b.sigma_dd, 1e-6) << tau;
  }
  EXPECT_EQ(rp::time_warp(0.0, 0.0, L, R).sigma_d, 0.0);
  EXPECT_NEAR(rp::time_warp(R, 0.0, L, R).sigma, R / 2, 1e-15);
  EXPECT_NEAR(rp::time_warp(L + R, 0.0, L, R).sigma, L, 1e-15);
}

TEST(ReplayStream, CsvIsInterpolatedAndDerivativesNeedTheColumns) {
  rp::TrajectorySource src;
  src.test_trajectory = false;
  src.has_derivatives = false;
  for (int i = 0; i <= 10; ++i) {
    dm::CartesianSample s;
    s.t = 0.1 * i;
    s.p = dm::Vec3(0.01 * i, -0.02 * i, -0.8);
    s.phi = 0.1 * i;
    src.samples.push_back(s);
  }
  rp::StreamOptions o;
  o.rate_hz = 40.0;  // 25 ms: between the 100 ms samples
  rp::PoseStream s(src, o);
  ASSERT_EQ(s.size(), 40u);
  EXPECT_NEAR(s.set(0).sample.p.x(), 0.0025, 1e-15);
  EXPECT_NEAR(s.set(0).sample.phi, 0.025, 1e-15);
  EXPECT_FALSE(s.set(0).has_velocity);
  o.with_derivatives = true;
  EXPECT_THROW(rp::PoseStream(src, o), std::invalid_argument);
  o.with_derivatives = false;
  o.ramp_in = 2.0;  // longer than the 1 s trajectory
  EXPECT_THROW(rp::PoseStream(src, o), std::invalid_argument);
}

TEST(ReplayStream, OutOfRangePoseIsRefusedUpFront) {
  rp::TrajectorySource src;
  src.test_trajectory = false;
  for (int i = 0; i < 3; ++i) {
    dm::CartesianSample s;
    s.t = i;
    s.p = dm::Vec3(0.0, 0.0, -1.0 - i);  // -3 m is beyond the 32-bit nanometre field
    src.samples.push_back(s);
  }
  rp::StreamOptions o;
  o.rate_hz = 10.0;
  EXPECT_THROW(rp::PoseStream(src, o), std::invalid_argument);
}

// Each fault against the undisturbed stream.
TEST(ReplayStream, Faults) {
  const auto run = [](rp::StreamOptions o, std::vector<int>& counters, std::vector<double>& xs) {
    rp::PoseStream s(test_source(0.2), o);
    ctl::PoseMessage m;
    counters.clear();
    xs.clear();
    for (int k = 0; k < 40; ++k) {
      const auto a = s.next(m);
      counters.push_back(a == rp::PoseStream::Answer::Send ? m.counter : (a == rp::PoseStream::Answer::Done ? -2 : -1));
      xs.push_back(a == rp::PoseStream::Answer::Send ? m.sample.p.x() : 0.0);
    }
  };
  std::vector<int> c0, c;
  std::vector<double> x0, x;
  run(opts(100.0), c0, x0);  // 20 sets: counters 1..20, then Done
  ASSERT_EQ(c0[0], 1);
  ASSERT_EQ(c0[19], 20);
  ASSERT_EQ(c0[20], -2);

  rp::StreamOptions o = opts(100.0);
  o.nan_at = {5};
  run(o, c, x);
  EXPECT_TRUE(std::isnan(x[5]));
  EXPECT_EQ(c, c0);
  EXPECT_EQ(x[6], x0[6]);

  o = opts(100.0);
  o.stop_at = {7};
  run(o, c, x);
  EXPECT_EQ(c[6], 7);
  for (int k = 7; k < 20; ++k) EXPECT_EQ(c[static_cast<std::size_t>(k)], -1);
  EXPECT_EQ(c[20], -2);

  o = opts(100.0);
  o.drop_at = {4};
  run(o, c, x);
  EXPECT_EQ(c[4], -1);
  EXPECT_EQ(c[5], 6);

  o = opts(100.0);
  o.jump_at = {{3, 0.01}};
  run(o, c, x);
  EXPECT_EQ(x[2], x0[2]);
  for (std::size_t k = 3; k < 20; ++k) EXPECT_NEAR(x[k] - x0[k], 0.01, 1e-15);

  o = opts(100.0);
  o.repeat_at = {6};
  run(o, c, x);
  EXPECT_EQ(c[6], c[5]);
  EXPECT_EQ(x[6], x[5]);
  EXPECT_EQ(c[7], 8);

  o = opts(100.0);
  o.skip_at = {6};
  run(o, c, x);
  EXPECT_EQ(c[5], 6);
  EXPECT_EQ(c[6], 8);
  EXPECT_EQ(x[6], x0[7]);
  EXPECT_EQ(c[18], 20);
  EXPECT_EQ(c[19], -2);  // one set shorter

  o = opts(100.0);
  o.backwards_at = {8};
  run(o, c, x);
  EXPECT_EQ(c[8], c0[6]);
  EXPECT_EQ(x[8], x0[6]);
  EXPECT_EQ(c[9], c0[9]);
}
