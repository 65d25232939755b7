#pragma once
// Geometry shared by the MJCF writer and the state computation of the constrained
// inverse: crank, rod and shaft frames of the delta robot (world frame: z up).
// Internal to delta_sim_mujoco.
#include <Eigen/Geometry>

#include "delta/model/params.hpp"

namespace delta::sim::mujoco::detail {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

/// Unit vector u_i from the base centre towards drive i (in the base plane).
inline Vec3 radial(const model::Params& P, int i) { return {P.cos_theta[i], P.sin_theta[i], 0.0}; }

/// Drive axis a_i = z x u_i: a positive rotation about it turns the crank down (q > 0).
inline Vec3 drive_axis(const model::Params& P, int i) {
  return {-P.sin_theta[i], P.cos_theta[i], 0.0};
}

/// Drive axis point A_i = r_a u_i [m].
inline Vec3 axis_point(const model::Params& P, int i) { return P.raw.geometry.r_a * radial(P, i); }

/// Crank frame at angle q: x along the crank (A to B), y the drive axis, z = x cross y.
inline Mat3 crank_frame(const model::Params& P, int i, double q) {
  Mat3 R;
  const Vec3 x = std::cos(q) * radial(P, i) - std::sin(q) * Vec3::UnitZ();
  R.col(0) = x;
  R.col(1) = drive_axis(P, i);
  R.col(2) = x.cross(drive_axis(P, i));
  return R;
}

/// A right-handed frame whose z axis is `z` (unit); x = normalise(hint x z). The spin
/// about z is arbitrary: the bodies placed in such frames are axisymmetric about z.
inline Mat3 frame_from_z(const Vec3& z, const Vec3& hint) {
  Mat3 R;
  const Vec3 x = hint.cross(z).normalized();
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

/// Hint for rod frames: the drive axis (never parallel to a rod of a hanging robot).
inline Mat3 rod_frame(const model::Params& P, int i, const Vec3& dir) {
  return frame_from_z(dir, drive_axis(P, i));
}

/// Hint for the shaft frame: world y (the shaft hangs roughly along -z).
inline Mat3 shaft_frame(const Vec3& dir) { return frame_from_z(dir, Vec3::UnitY()); }

}  // namespace delta::sim::mujoco::detail
