#pragma once
// Cartesian trajectory samples and the report's test trajectory, eqs. (50)-(52).
#include "delta/model/kinematics.hpp"

namespace delta::model {

/// A Cartesian sample: platform position and fourth-axis angle with derivatives.
struct CartesianSample {
  double t = 0.0;
  Vec3 p{Vec3::Zero()}, pd{Vec3::Zero()}, pdd{Vec3::Zero()};
  double phi = 0.0, phid = 0.0, phidd = 0.0;
};

/// The report's test trajectory (eqs. 50-52) with exact derivatives; phi = 0.
/// Two chirps in x and y (0.1 -> 5 Hz and 5 -> 0.1 Hz over 10 s) and 5 Hz in z.
CartesianSample test_trajectory(double t);

/// The quintic Hermite between two samples a (at a.t) and b (at a.t + h): positions,
/// velocities and accelerations of both met exactly, evaluated u h after a (u in [0, 1],
/// clamped), with its first and second derivatives; t = a.t + u h. Exact for polynomials
/// of degree 5; for a smooth path the error is O(h^6). Pure, no allocation.
CartesianSample hermite5(const CartesianSample& a, const CartesianSample& b, double h, double u) noexcept;

/// Duration of the test trajectory as the report shows it [s].
inline constexpr double kTestTrajectoryDuration = 10.0;

}  // namespace delta::model
