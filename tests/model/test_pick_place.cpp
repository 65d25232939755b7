// The pick-and-place cycle (model/pick_place.hpp): its points, rests, derivatives and peaks.
#include <gtest/gtest.h>

#include <cmath>

#include "delta/model/pick_place.hpp"

using delta::model::CartesianSample;
using delta::model::PickPlaceShape;
using delta::model::Vec3;

namespace {

void expect_rest_at(const PickPlaceShape& s, double t, const Vec3& p) {
  const CartesianSample x = delta::model::pick_place(s, t);
  EXPECT_NEAR((x.p - p).norm(), 0.0, 1e-12) << t;
  EXPECT_NEAR(x.pd.norm(), 0.0, 1e-12) << t;
  EXPECT_NEAR(x.pdd.norm(), 0.0, 1e-9) << t;
}

}  // namespace

TEST(PickPlace, RestsAtPickAndPlaceAndRepeats) {
  const PickPlaceShape s;  // the defaults: 305 mm across, 25 mm up, 0.4 s cycle
  const Vec3 pick = s.center - Vec3(0.1525, 0.0, 0.0), place = s.center + Vec3(0.1525, 0.0, 0.0);
  const double tm = s.lift_time + s.across_time;
  EXPECT_DOUBLE_EQ(delta::model::pick_place_half_cycle(s), 0.2);
  expect_rest_at(s, 0.0, pick);
  expect_rest_at(s, -1.0, pick);
  expect_rest_at(s, tm, place);
  expect_rest_at(s, tm + 0.5 * s.dwell, place);
  expect_rest_at(s, 0.2, place);
  expect_rest_at(s, 0.2 + tm, pick);
  expect_rest_at(s, 0.4, pick);
  expect_rest_at(s, 4.0 + 0.5 * s.dwell + tm, place);  // ten cycles on
  // the top of the lift is reached, and the across move runs there
  const CartesianSample mid = delta::model::pick_place(s, 0.5 * tm);
  EXPECT_NEAR(mid.p.z(), s.center.z() + s.height, 1e-12);
  EXPECT_NEAR(mid.p.x(), s.center.x(), 1e-12);
  EXPECT_NEAR(mid.p.y(), s.center.y(), 1e-12);
  // the way back is the mirror image of the way out
  for (double t : {0.01, 0.03, 0.06, 0.11, 0.14}) {
    const CartesianSample a = delta::model::pick_place(s, t), b = delta::model::pick_place(s, 0.2 + t);
    EXPECT_NEAR(a.p.x() - s.center.x(), -(b.p.x() - s.center.x()), 1e-12) << t;
    EXPECT_NEAR(a.p.z(), b.p.z(), 1e-12) << t;
    EXPECT_NEAR(a.pd.x(), -b.pd.x(), 1e-12) << t;
  }
}

TEST(PickPlace, DerivativesAreThoseOfThePositions) {
  PickPlaceShape s;
  s.direction_deg = 30.0;  // a diagonal move, both x and y
  s.center = Vec3(0.02, -0.01, -0.8);
  const double h = 1e-6;
  double worst_v = 0.0, worst_a = 0.0;
  for (int i = 1; i < 800; ++i) {
    const double t = 0.4 * i / 800.0;
    const CartesianSample a = delta::model::pick_place(s, t - h), b = delta::model::pick_place(s, t),
                          c = delta::model::pick_place(s, t + h);
    worst_v = std::max(worst_v, ((c.p - a.p) / (2.0 * h) - b.pd).norm());
    worst_a = std::max(worst_a, ((c.pd - a.pd) / (2.0 * h) - b.pdd).norm());
    EXPECT_NEAR(b.pd.y() * std::cos(M_PI / 6.0), b.pd.x() * std::sin(M_PI / 6.0), 1e-12) << t;  // along e
  }
  EXPECT_LT(worst_v, 1e-6);  // [m/s] against a speed of 6.7 m/s
  EXPECT_LT(worst_a, 1e-3);  // [m/s^2] against 229 m/s^2
}

TEST(PickPlace, JerkIsContinuous) {
  // the acceleration has no kink: its finite-difference slope (the jerk) changes by
  // O(h) across every start and end of a motion, as inside them
  const PickPlaceShape s;
  const double h = 1e-7;
  for (double t : {0.0, 0.025, 0.05, 0.1, 0.125, 0.15, 0.2, 0.225, 0.25, 0.3, 0.35}) {
    auto acc = [&](double x) { return delta::model::pick_place(s, x).pdd; };
    const Vec3 j_before = (acc(t) - acc(t - h)) / h, j_after = (acc(t + h) - acc(t)) / h;
    EXPECT_LT((j_after - j_before).norm(), 1.0) << t;  // [m/s^3]; the peak jerk is about 2e4
  }
}

TEST(PickPlace, PeaksAreTheDocumentedOnes) {
  const PickPlaceShape s;
  const auto pk = delta::model::pick_place_peaks(s);
  EXPECT_NEAR(pk.speed, 35.0 / 16.0 * 0.305 / 0.1, 1e-4);
  EXPECT_NEAR(pk.acceleration, 229.15, 0.05);
}

TEST(PickPlace, ValidateNamesTheProblem) {
  PickPlaceShape s;
  EXPECT_EQ(delta::model::validate(s), nullptr);
  s.lift_time = 0.0;
  EXPECT_STREQ(delta::model::validate(s), "lift_time and across_time must be finite and > 0");
  s = PickPlaceShape{};
  s.across_time = 0.04;
  EXPECT_NE(delta::model::validate(s), nullptr);
  s = PickPlaceShape{};
  s.width = -0.1;
  EXPECT_NE(delta::model::validate(s), nullptr);
  s = PickPlaceShape{};
  s.center.x() = NAN;
  EXPECT_NE(delta::model::validate(s), nullptr);
  s = PickPlaceShape{};
  s.dwell = -1.0;
  EXPECT_NE(delta::model::validate(s), nullptr);
}
