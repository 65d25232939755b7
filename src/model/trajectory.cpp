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

}  // namespace delta::model
