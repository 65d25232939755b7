// The quintic Hermite between two trajectory samples (model::hermite5): exact for
// polynomials of degree 5, and within its error bound for a smooth path.
#include <gtest/gtest.h>

#include <cmath>

#include "delta/model/trajectory.hpp"

using delta::model::CartesianSample;
using delta::model::Vec3;

namespace {

/// p(t) = sum c_i t^i (degree 5) on every axis (scaled per axis) and on phi.
CartesianSample quintic_poly(double t) {
  const double c[6] = {0.1, -0.4, 3.0, -20.0, 150.0, -700.0};
  double p = 0, v = 0, a = 0;
  for (int i = 5; i >= 0; --i) p = p * t + c[i];
  for (int i = 5; i >= 1; --i) v = v * t + i * c[i];
  for (int i = 5; i >= 2; --i) a = a * t + i * (i - 1) * c[i];
  CartesianSample s;
  s.t = t;
  s.p = Vec3(p, -2.0 * p, 0.5 * p);
  s.pd = Vec3(v, -2.0 * v, 0.5 * v);
  s.pdd = Vec3(a, -2.0 * a, 0.5 * a);
  s.phi = 3.0 * p;
  s.phid = 3.0 * v;
  s.phidd = 3.0 * a;
  return s;
}

}  // namespace

TEST(Hermite5, ExactForQuinticPolynomials) {
  const double h = 0.004;
  for (double t0 : {0.0, 0.013, 0.1}) {
    const CartesianSample a = quintic_poly(t0), b = quintic_poly(t0 + h);
    for (int i = 0; i <= 10; ++i) {
      const double u = i / 10.0;
      const CartesianSample x = delta::model::hermite5(a, b, h, u), want = quintic_poly(t0 + u * h);
      EXPECT_NEAR(x.t, want.t, 1e-15);
      EXPECT_NEAR((x.p - want.p).norm(), 0.0, 1e-13) << u;
      EXPECT_NEAR((x.pd - want.pd).norm(), 0.0, 1e-10) << u;
      EXPECT_NEAR((x.pdd - want.pdd).norm(), 0.0, 1e-7) << u;
      EXPECT_NEAR(x.phi, want.phi, 1e-13);
      EXPECT_NEAR(x.phid, want.phid, 1e-10);
      EXPECT_NEAR(x.phidd, want.phidd, 1e-7);
    }
  }
}

TEST(Hermite5, ErrorWithinTheBoundForASine) {
  // f = A sin(w t): |f - H| <= max|f^(6)| tau^3 (h - tau)^3 / 720, largest in the middle,
  // A w^6 h^6 / 46080; the position error is seen there and within that bound
  const double A = 0.05, w = 2.0 * M_PI * 11.0, h = 0.004;
  auto f = [&](double t) {
    CartesianSample s;
    s.t = t;
    s.p = Vec3(A * std::sin(w * t), 0.0, 0.0);
    s.pd = Vec3(A * w * std::cos(w * t), 0.0, 0.0);
    s.pdd = Vec3(-A * w * w * std::sin(w * t), 0.0, 0.0);
    return s;
  };
  const double bound = A * std::pow(w, 6) * std::pow(h, 6) / 46080.0;
  double worst = 0.0;
  for (int k = 0; k < 50; ++k) {
    const double t0 = 0.0037 * k;
    const CartesianSample x = delta::model::hermite5(f(t0), f(t0 + h), h, 0.5);
    worst = std::max(worst, std::abs(x.p.x() - f(t0 + 0.5 * h).p.x()));
  }
  EXPECT_LE(worst, bound);
  EXPECT_GT(worst, 0.5 * bound) << "the bound is tight: the comparison sees the error";
}

TEST(Hermite5, ClampsAndDegenerates) {
  const CartesianSample a = quintic_poly(0.0), b = quintic_poly(0.002);
  EXPECT_NEAR((delta::model::hermite5(a, b, 0.002, 1.7).p - b.p).norm(), 0.0, 1e-13);
  EXPECT_NEAR((delta::model::hermite5(a, b, 0.002, -1.0).p - a.p).norm(), 0.0, 1e-15);
  EXPECT_EQ(delta::model::hermite5(a, b, 0.0, 0.5).p, a.p);
}
