#pragma once
// Limits the supervisor enforces. SI units; joint index 0..2 = cranks (q positive =
// crank pointing down), 3 = fourth axis phi.
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>

#include "delta/model/kinematics.hpp"

namespace delta::control {

using model::Mat3;
using model::Vec3;
using model::Vec4;

/// Cartesian workspace of the platform point: an axis-aligned box intersected with a
/// vertical cylinder about the base z axis.
struct Workspace {
  Vec3 box_min{-0.40, -0.40, -1.10};  ///< [m]
  Vec3 box_max{0.40, 0.40, -0.45};    ///< [m]
  double radius = 0.40;               ///< cylinder radius sqrt(x^2 + y^2) <= radius [m]
  double phi_min = -100.0;            ///< fourth axis [rad]
  double phi_max = 100.0;             ///< fourth axis [rad]
};

/// True if p (and phi) are finite and inside the workspace.
inline bool in_workspace(const Workspace& w, const Vec3& p, double phi) {
  if (!p.allFinite() || !std::isfinite(phi)) return false;
  for (int i = 0; i < 3; ++i)
    if (!(p[i] >= w.box_min[i] && p[i] <= w.box_max[i])) return false;
  if (!(p.x() * p.x() + p.y() * p.y() <= w.radius * w.radius)) return false;
  return phi >= w.phi_min && phi <= w.phi_max;
}

/// What to do when a velocity or torque limit is exceeded.
enum class LimitAction : std::uint8_t {
  Saturate,  ///< clamp the value, report, keep running
  Stop,      ///< clamp the value, report, start a controlled stop
};

struct JointLimits {
  Vec4 q_min{-0.90, -0.90, -0.90, -100.0};  ///< [rad]
  Vec4 q_max{1.40, 1.40, 1.40, 100.0};      ///< [rad]
  Vec4 qd_max{40.0, 40.0, 40.0, 60.0};      ///< |qd| [rad/s]
  Vec4 tau_max{150.0, 150.0, 150.0, 5.0};   ///< |tau| [N m]
  LimitAction velocity_action = LimitAction::Saturate;
  LimitAction torque_action = LimitAction::Saturate;
};

struct Limits {
  Workspace workspace;
  JointLimits joint;
};

}  // namespace delta::control
