// The looping pose source of long runs: the cycle's pieces (home at rest, ramp-in, the
// exact test trajectory, the quintic back to rest, the dwell), continuity across every
// joint, and the repetition of the poses bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "delta/control/loop_source.hpp"
#include "delta/model/trajectory.hpp"

namespace {

using namespace delta;
using control::LoopShape;
using control::LoopingPoseSource;
using control::test_trajectory_cycle;

constexpr double kT = 0.004;

bool same_bits(const model::CartesianSample& a, const model::CartesianSample& b) {
  return std::memcmp(a.p.data(), b.p.data(), sizeof(double) * 3) == 0 &&
         std::memcmp(a.pd.data(), b.pd.data(), sizeof(double) * 3) == 0 &&
         std::memcmp(a.pdd.data(), b.pdd.data(), sizeof(double) * 3) == 0 && a.phi == b.phi &&
         a.phid == b.phid && a.phidd == b.phidd;
}

void expect_home_at_rest(const model::CartesianSample& s, const model::CartesianSample& f0) {
  EXPECT_EQ(s.p, f0.p);
  EXPECT_EQ(s.phi, f0.phi);
  EXPECT_EQ(s.pd.norm(), 0.0);
  EXPECT_EQ(s.pdd.norm(), 0.0);
  EXPECT_EQ(s.phid, 0.0);
  EXPECT_EQ(s.phidd, 0.0);
}

TEST(QuinticToRest, BoundaryConditions) {
  const double x0 = 0.3, v0 = -1.7, a0 = 42.0, x1 = -0.1, T = 0.5;
  const auto a = control::quintic_to_rest(x0, v0, a0, x1, T, 0.0);
  EXPECT_DOUBLE_EQ(a.x, x0);
  EXPECT_DOUBLE_EQ(a.v, v0);
  EXPECT_DOUBLE_EQ(a.a, a0);
  const auto b = control::quintic_to_rest(x0, v0, a0, x1, T, T);
  // At T the terms cancel: rounding of terms of size up to about 10 scale (position),
  // 30 scale / T (velocity), 60 scale / T^2 (acceleration); a few ulp of those.
  const double scale = std::abs(x0) + std::abs(x1) + std::abs(v0) * T + std::abs(a0) * T * T;
  const double ulp4 = 4.0 * std::numeric_limits<double>::epsilon() * scale;
  EXPECT_NEAR(b.x, x1, 10.0 * ulp4);
  EXPECT_NEAR(b.v, 0.0, 30.0 * ulp4 / T);
  EXPECT_NEAR(b.a, 0.0, 60.0 * ulp4 / (T * T));
  // The derivatives are those of the position (central differences).
  const double h = 1e-6, tau = 0.17;
  const auto m = control::quintic_to_rest(x0, v0, a0, x1, T, tau - h);
  const auto c = control::quintic_to_rest(x0, v0, a0, x1, T, tau);
  const auto p = control::quintic_to_rest(x0, v0, a0, x1, T, tau + h);
  EXPECT_NEAR((p.x - m.x) / (2 * h), c.v, 1e-6);
  EXPECT_NEAR((p.v - m.v) / (2 * h), c.a, 1e-5);
}

TEST(TestTrajectoryCycle, Pieces) {
  const LoopShape sh{0.5, 2.0, 0.5, 0.3};
  const auto c = test_trajectory_cycle(kT, sh);
  const std::size_t n_traj = 501, n_out = 125, n_dwell = 75;
  ASSERT_EQ(c.size(), n_traj + n_out + n_dwell);
  const model::CartesianSample f0 = model::test_trajectory(0.0);
  expect_home_at_rest(c.front(), f0);
  // Past the ramp-in the stretch is the report's trajectory exactly.
  for (std::size_t k = 125; k < n_traj; ++k) {
    const auto f = model::test_trajectory(static_cast<double>(k) * kT);
    ASSERT_EQ(c[k].p, f.p) << k;
    ASSERT_EQ(c[k].pd, f.pd) << k;
    ASSERT_EQ(c[k].pdd, f.pdd) << k;
  }
  // Inside the ramp-in it is not (the blend is active), and it leaves home.
  EXPECT_NE(c[60].p, model::test_trajectory(60 * kT).p);
  EXPECT_GT((c[60].p - f0.p).norm(), 0.0);
  // The last ramp-out sample and the dwell: home at rest.
  for (std::size_t k = n_traj + n_out - 1; k < c.size(); ++k) expect_home_at_rest(c[k], f0);
  // Cycle-local times.
  for (std::size_t k = 0; k < c.size(); ++k) ASSERT_DOUBLE_EQ(c[k].t, static_cast<double>(k) * kT);
}

TEST(TestTrajectoryCycle, ContinuousEverywhereIncludingTheWrap) {
  const LoopShape sh{0.5, 2.0, 0.5, 0.3};
  const auto c = test_trajectory_cycle(kT, sh);
  ASSERT_FALSE(c.empty());
  // Along the whole cycle and across the wrap to the next repetition, each step of the
  // position agrees with the trapezoid of the velocities, and each step of the velocity
  // with that of the accelerations, to second order in the period (no jump anywhere:
  // a jump of a position, velocity or acceleration breaks this at once).
  // The trapezoid's error per step is T^3/12 p'''(xi) per axis; the jerk is bounded by
  // J = max |p''(k+1) - p''(k)| / T over the cycle. A velocity jump dv at a seam adds
  // T dv / 2, an acceleration jump da about T^2 da / 4 (while raising J only to da / T,
  // which allows T^2 da / 12): either breaks the bound. J is the largest MEAN jerk over a
  // step; the peak inside a step exceeds it by about T max|p''''| / 2, which the factor
  // 1.25 covers (inside the ramp-in the worst step needs 1.0003). With it, a velocity
  // jump above about 5 mm/s at a seam fails.
  model::Vec3 J = model::Vec3::Zero();
  double max_a = 0.0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto& a = c[k];
    const auto& b = c[(k + 1) % c.size()];
    J = J.cwiseMax((b.pdd - a.pdd).cwiseAbs() / kT);
    max_a = std::max(max_a, a.pdd.norm());
  }
  std::size_t bad = 0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const auto& a = c[k];
    const auto& b = c[(k + 1) % c.size()];
    const model::Vec3 ep = ((b.p - a.p) - 0.5 * kT * (a.pd + b.pd)).cwiseAbs();
    for (Eigen::Index i = 0; i < 3; ++i)
      if (ep[i] > 1.25 * kT * kT * kT / 12.0 * J[i] + 1e-12) {
        ++bad;
        ADD_FAILURE() << "step " << k << " axis " << i << ": " << ep[i] << " > " << 1.25 * kT * kT * kT / 12.0 * J[i];
      }
  }
  EXPECT_EQ(bad, 0u);
  EXPECT_GT(max_a, 10.0);  // it does move
}

TEST(TestTrajectoryCycle, DefaultShapeStaysInsideTheTrajectorysBox) {
  const auto c = test_trajectory_cycle(kT, LoopShape{});
  ASSERT_EQ(c.size(), 651u + 75u + 125u);
  // The box the test trajectory spans over its 10 s, and its peak acceleration.
  model::Vec3 lo = model::Vec3::Constant(1e9), hi = model::Vec3::Constant(-1e9);
  double a_traj = 0.0;
  for (int k = 0; k <= 2500; ++k) {
    const auto f = model::test_trajectory(k * kT);
    lo = lo.cwiseMin(f.p);
    hi = hi.cwiseMax(f.p);
    a_traj = std::max(a_traj, f.pdd.norm());
  }
  double a_out = 0.0;
  for (const auto& s : c) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      EXPECT_GE(s.p[i], lo[i]) << s.t;
      EXPECT_LE(s.p[i], hi[i]) << s.t;
    }
    if (s.t > 2.6) a_out = std::max(a_out, s.pdd.norm());
  }
  EXPECT_LT(a_out, a_traj);
  EXPECT_GT(a_out, 0.0);
}

TEST(TestTrajectoryCycle, DwellFirstIsTheSameCycleRotated) {
  LoopShape sh{0.5, 2.6, 0.3, 0.5};
  const auto a = test_trajectory_cycle(kT, sh);
  sh.dwell_first = true;
  const auto b = test_trajectory_cycle(kT, sh);
  ASSERT_EQ(a.size(), b.size());
  const std::size_t n_dwell = 125;
  const model::CartesianSample f0 = model::test_trajectory(0.0);
  for (std::size_t k = 0; k <= n_dwell; ++k) expect_home_at_rest(b[k], f0);
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_TRUE(same_bits(b[(k + n_dwell) % b.size()], a[k])) << k;
    ASSERT_DOUBLE_EQ(b[k].t, static_cast<double>(k) * kT);
  }
}

TEST(TestTrajectoryCycle, InvalidShapes) {
  EXPECT_TRUE(test_trajectory_cycle(0.0, LoopShape{}).empty());
  EXPECT_TRUE(test_trajectory_cycle(kT, LoopShape{1.0, 0.5, 0.5, 0.5}).empty());
  EXPECT_TRUE(test_trajectory_cycle(kT, LoopShape{0.5, 2.0, 0.0, 0.5}).empty());
  EXPECT_TRUE(test_trajectory_cycle(kT, LoopShape{0.5, 2.0, 0.5, -1.0}).empty());
}

TEST(LoopingPoseSource, RepeatsBitForBitWithoutEnd) {
  const auto c = test_trajectory_cycle(kT, LoopShape{0.5, 1.0, 0.4, 0.2});
  const LoopingPoseSource src(c);
  const std::uint64_t n = src.cycle_length();
  ASSERT_EQ(n, c.size());
  EXPECT_EQ(src.size(), std::numeric_limits<std::uint64_t>::max());
  control::PoseMessage a, b;
  for (std::uint64_t j = 0; j < n; ++j) {
    ASSERT_TRUE(src.sample(j, a));
    ASSERT_TRUE(src.sample(j + 1000 * n, b));
    ASSERT_TRUE(same_bits(a.sample, b.sample)) << j;
    ASSERT_TRUE(same_bits(a.sample, c[j])) << j;
    EXPECT_TRUE(a.has_velocity && a.has_acceleration);
  }
  // The counter runs on across repetitions, modulo 65536.
  ASSERT_TRUE(src.sample(65535, a));
  ASSERT_TRUE(src.sample(65536, b));
  EXPECT_EQ(a.counter, 65535);
  EXPECT_EQ(b.counter, 0);
  ASSERT_TRUE(src.sample(n, a));
  EXPECT_EQ(a.counter, static_cast<std::uint16_t>(n));
  // An empty cycle has nothing to give.
  const LoopingPoseSource empty({});
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_FALSE(empty.sample(0, a));
}

}  // namespace
