#include "delta/model/trajectory.hpp"

#include <cmath>
#include <numbers>

namespace delta::model {

CartesianSample test_trajectory(double t) {
  constexpr double pi = std::numbers::pi;
  // x: 0.25 sin(a1 t^2 + w1 t), y: 0.25 sin(a2 t^2 + w2 t), z: 0.1 sin(w3 t + pi/2) - 0.7556
  constexpr double a1 = 0.5 * (5.0 - 0.1) * 2.0 * pi / 10.0, w1 = 0.1 * 2.0 * pi;
  constexpr double a2 = 0.5 * (0.1 - 5.0) * 2.0 * pi / 10.0, w2 = 5.0 * 2.0 * pi;
  constexpr double w3 = 5.0 * 2.0 * pi;
  const double ph1 = a1 * t * t + w1 * t, ph1d = 2.0 * a1 * t + w1, ph1dd = 2.0 * a1;
  const double ph2 = a2 * t * t + w2 * t, ph2d = 2.0 * a2 * t + w2, ph2dd = 2.0 * a2;
  const double ph3 = w3 * t + pi / 2.0;
  CartesianSample s;
  s.t = t;
  s.p = Vec3(0.25 * std::sin(ph1), 0.25 * std::sin(ph2), 0.1 * std::sin(ph3) - 0.7556);
  s.pd = Vec3(0.25 * std::cos(ph1) * ph1d, 0.25 * std::cos(ph2) * ph2d, 0.1 * w3 * std::cos(ph3));
  s.pdd = Vec3(0.25 * (-std::sin(ph1) * ph1d * ph1d + std::cos(ph1) * ph1dd),
               0.25 * (-std::sin(ph2) * ph2d * ph2d + std::cos(ph2) * ph2dd),
               -0.1 * w3 * w3 * std::sin(ph3));
  return s;
}

namespace {

/// p, p', p'' at tau of the quintic with p0, v0, a0 at 0 and p1, v1, a1 at h.
template <typename V>
void quintic(const V& p0, const V& v0, const V& a0, const V& p1, const V& v1, const V& a1, double h, double tau,
             V& p, V& v, V& a) {
  const double h2 = h * h, h3 = h2 * h;
  const V d = p1 - p0;
  const V c3 = (20.0 * d - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h2) / (2.0 * h3);
  const V c4 = (-30.0 * d + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h2) / (2.0 * h3 * h);
  const V c5 = (12.0 * d - 6.0 * (v1 + v0) * h - (a0 - a1) * h2) / (2.0 * h3 * h2);
  const double t2 = tau * tau, t3 = t2 * tau;
  p = p0 + v0 * tau + 0.5 * a0 * t2 + c3 * t3 + c4 * (t3 * tau) + c5 * (t3 * t2);
  v = v0 + a0 * tau + 3.0 * c3 * t2 + 4.0 * c4 * t3 + 5.0 * c5 * (t2 * t2);
  a = a0 + 6.0 * c3 * tau + 12.0 * c4 * t2 + 20.0 * c5 * t3;
}

}  // namespace

CartesianSample hermite5(const CartesianSample& a, const CartesianSample& b, double h, double u) noexcept {
  const double uc = u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
  const double tau = uc * h;
  CartesianSample o;
  o.t = a.t + tau;
  if (!(h > 0.0)) return a;
  quintic<Vec3>(a.p, a.pd, a.pdd, b.p, b.pd, b.pdd, h, tau, o.p, o.pd, o.pdd);
  quintic<double>(a.phi, a.phid, a.phidd, b.phi, b.phid, b.phidd, h, tau, o.phi, o.phid, o.phidd);
  return o;
}

}  // namespace delta::model
