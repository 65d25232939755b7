#pragma once
// The mechanics behind the simulated drives. One Plant serves several drives: each
// drive owns one axis of it. The drive set calls, every substep (internal loop rate):
//   1. each drive reads its axis (joint(axis)) and computes its joint torque,
//   2. plant.step(dt, torques) once, with the torques of all axes.
// So a coupled multibody plant (the delta robot in MuJoCo) can take all joint torques
// together and return all joint positions and velocities each substep.
//
// Units: joint side, SI. q [rad], qd [rad/s], torque [N m] as applied by the drive at
// the joint (after the gear; see drive_params.hpp for the sign convention).
#include <array>
#include <cstddef>

namespace delta::sim::drives {

struct JointState {
  double q = 0.0;   ///< [rad]
  double qd = 0.0;  ///< [rad/s]
};

class Plant {
 public:
  virtual ~Plant() = default;
  /// Number of axes (drives that may attach to it).
  [[nodiscard]] virtual std::size_t axes() const noexcept = 0;
  /// Advance by dt [s] with joint torques [N m], one per axis (axes() values),
  /// held constant over the step. Must not allocate.
  virtual void step(double dt, const double* joint_torque_Nm) noexcept = 0;
  /// State of one axis after the last step.
  [[nodiscard]] virtual JointState joint(std::size_t axis) const noexcept = 0;
  /// Engage (true) or release the holding brake of one axis: an engaged axis does not move
  /// (at zero speed where it is, whatever the torques), the others do. Returns false if the
  /// plant has no brakes (the default). Must not allocate.
  virtual bool set_brake(std::size_t axis, bool engaged) noexcept {
    (void)axis;
    (void)engaged;
    return false;
  }
};

/// Parameters of one independent axis: J qdd = tau - b qd + tau_g(q).
struct InertiaAxis {
  double inertia = 0.05;        ///< J, joint side, reflected motor inertia included [kg m^2]
  double viscous = 0.0;         ///< b [N m s/rad], >= 0
  double gravity_torque = 0.0;  ///< G [N m]: tau_g(q) = G cos(q) (crank horizontal at q = 0,
                                ///< q > 0 down, so gravity pulls with +G there)
  double q0 = 0.0;              ///< initial position [rad]
  double qd0 = 0.0;             ///< initial velocity [rad/s]
};

/// Per-axis rigid inertia with optional viscous friction and gravity torque, no
/// coupling. Integration: exact for constant torque over the step (the linear ODE
/// J qdd + b qd = u has a closed-form solution); the gravity torque is sampled at the
/// start of each step, which is the only approximation (first order in dt).
class InertiaPlant final : public Plant {
 public:
  static constexpr std::size_t kMaxAxes = 8;

  /// `n` axes (clamped to kMaxAxes); invalid inertias (<= 0) are replaced by 1e-6.
  InertiaPlant(const InertiaAxis* axes, std::size_t n) noexcept;

  [[nodiscard]] std::size_t axes() const noexcept override { return n_; }
  void step(double dt, const double* joint_torque_Nm) noexcept override;
  [[nodiscard]] JointState joint(std::size_t axis) const noexcept override;
  /// A braked axis keeps its position at zero speed.
  bool set_brake(std::size_t axis, bool engaged) noexcept override;

  /// Overwrite one axis' state (tests, initial poses).
  void set_state(std::size_t axis, JointState s) noexcept;
  /// Last torque applied to an axis, gravity and friction excluded [N m].
  [[nodiscard]] double applied_torque(std::size_t axis) const noexcept;

 private:
  std::size_t n_ = 0;
  std::array<InertiaAxis, kMaxAxes> par_{};
  std::array<JointState, kMaxAxes> x_{};
  std::array<double, kMaxAxes> tau_{};
  std::array<bool, kMaxAxes> braked_{};
};

}  // namespace delta::sim::drives
