#pragma once
// The coupled delta-robot plant behind the simulated drives: a forward simulation of
// the RIGID MuJoCo model (mjcf.hpp, BodyModel::Rigid: cranks, two rods per
// parallelogram, telescopic shaft and platform as rigid bodies) driven by the three
// crank torques, plus the fourth axis as a rigid inertia about the shaft.
//
// Axes (drives::Plant): 0..2 the cranks, q_i [rad] (q > 0 crank down, as the model),
// torque [N m] at the crank, positive turns it down; 3 the fourth axis phi [rad],
// torque [N m] about the shaft, positive increases phi.
//
// The fourth axis: J_phi phidd = tau_4 - b_4 phid - c_4 tanh(phid / v_s) with J_phi =
// Theta_Tphi + payload inertia + armature (Annex A of the report: tau_4 = Theta_Tphi
// phidd). It is not coupled to the cranks (the platform does not rotate; the shaft's spin
// is the report's Theta_Tphi). Integrated exactly for a torque held over the step.
//
// Joint friction (the model's law, model::friction_torque): viscous b_j qd_j as MuJoCo
// joint damping (in every RK4 stage), smoothed Coulomb c_j tanh(qd_j / v_s) as an applied
// joint torque per MuJoCo step, evaluated at the speed expected in the middle of the
// step (qd + qdd h / 2 with the last step's acceleration).
//
// Integration (platform notes): MuJoCo RK4, `substeps` MuJoCo steps of dt / substeps
// per step(dt) call, the torques held over the call; stiff equality constraints: solimp
// "0.9999 0.9999 0.001 0.5 2" as the MJCF is written, solref time constant twice the
// MuJoCo step (DeltaPlantOptions::constraint_timeconst) instead of the MJCF's 0.002 s.
// The closed chains are soft constraints in MuJoCo: they drift by a small amount,
// reported as constraint_drift() (largest |efc_pos| of the equality rows seen at the
// start of any MuJoCo step) and constraint_violation() (now).
// Measured at 1/8000 s (tests/mujoco/test_delta_plant.cpp): static hold with the
// model's gravity torques 8e-9 m in 0.5 s; open loop with the rigid model's exact
// inverse-dynamics torques on the test trajectory (from 7.85 m/s) 8.3e-6 m (9.7e-6 m
// with 0.5 kg) after 0.3 s, drift 6e-6 m; energy without torque constant to 6e-7 J of
// 3.6 J over 0.12 s of fall; power balance to 4e-7 relative. One step costs 50-120 us
// of CPU here (four MuJoCo forward passes of 29 dofs and 22 constraint rows).
//
// The robot starts assembled: the MJCF is generated at the initial pose (platform
// position -> IK -> crank angles, rods and shaft oriented accordingly), so all bodies
// are consistent at rest; set_state() puts it at any consistent state of a platform
// motion (position and velocity).
//
// Payload: the TRUE payload of the simulated robot, independent of what the
// controller believes (the controller's robot.inertia.payload / control.payload).
// Motor inertia: reflected to the joint side, as MuJoCo hinge armature per crank.
//
// step() does not allocate, lock, log or throw. If MuJoCo meets a non-finite or
// diverging state it would silently reset the robot to its initial pose; instead the
// plant stops moving and status() says why.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "delta/model/params.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/mujoco/inverse.hpp"
#include "delta/sim/mujoco/mjcf.hpp"

namespace delta::sim::mujoco {

struct DeltaPlantOptions {
  double payload = 0.0;              ///< true payload on the platform [kg], >= 0
  double payload_inertia_phi = 0.0;  ///< payload inertia about the shaft axis [kg m^2], >= 0
  /// Reflected motor inertia of each crank, joint side [kg m^2]; < 0: the robot
  /// parameters' Theta_motor (which the MJCF writes as armature).
  std::array<double, 3> crank_armature{-1.0, -1.0, -1.0};
  double phi_armature = 0.0;              ///< reflected motor inertia of the fourth axis [kg m^2]
  std::array<double, 4> viscous{};        ///< joint viscous friction per axis [N m s/rad], >= 0
  std::array<double, 4> coulomb{};        ///< joint Coulomb friction per axis [N m], >= 0
  double smoothing = 0.05;                ///< v_s of c tanh(qd / v_s) [rad/s], > 0
  model::Vec3 initial_pose{0.0, 0.0, -0.7556};  ///< platform position at start [m]
  double initial_phi = 0.0;               ///< fourth axis at start [rad]
  int substeps = 1;                       ///< MuJoCo steps per step() call, >= 1
  /// Time constant of the closing constraints (solref[0]) [s]; 0: twice the MuJoCo step
  /// (the stiffest MuJoCo accepts). The drift scales with its square: 0.002 s (the MJCF's
  /// value, fine for the inverse) lets a falling robot's rods drift by 2e-5 m in 0.1 s,
  /// 2.5e-4 s (2 steps at 8 kHz) by 4e-7 m.
  double constraint_timeconst = 0.0;
  /// Mass of the bodies the rigid model has none for: the telescope slider (a point
  /// moving with the platform joint) and the shaft's base body (at the fixed ball
  /// centre) [kg]. MuJoCo's 1e-10 leaves the slider's constraints ill-conditioned in
  /// forward simulation (5 mm drift in 0.1 s of free fall). The slider's mass is taken
  /// off the platform, so the dynamics do not change with it.
  double tiny_mass = 1e-3;
  double tiny_inertia = kTinyInertia;     ///< [kg m^2], see ModelSpec::tiny_inertia
  RigidOptions rigid;                     ///< assumptions of the rigid-body model
};

/// Why the plant stopped (or not).
enum class PlantStatus : std::uint8_t {
  Ok = 0,
  NonFiniteTorque,  ///< a torque given to step() was NaN or infinite (applied as 0)
  Diverged,         ///< MuJoCo found a bad position, velocity or acceleration: frozen
};
const char* describe(PlantStatus s);

class DeltaPlant final : public drives::Plant {
 public:
  static constexpr std::size_t kAxes = 4;

  /// Builds the rigid MJCF for robot `P` (its own payload field is ignored: the plant
  /// uses o.payload), assembled at o.initial_pose. nullptr and a reason in `err` if the
  /// options are invalid or the pose is unreachable. Load time: allocates.
  static std::unique_ptr<DeltaPlant> create(const model::Params& P, const DeltaPlantOptions& o,
                                            std::string& err);
  ~DeltaPlant() override;
  DeltaPlant(const DeltaPlant&) = delete;
  DeltaPlant& operator=(const DeltaPlant&) = delete;

  [[nodiscard]] std::size_t axes() const noexcept override { return kAxes; }
  /// Advance by dt [s] with torques [N m] for axes 0..3. No allocation.
  void step(double dt, const double* joint_torque_Nm) noexcept override;
  [[nodiscard]] drives::JointState joint(std::size_t axis) const noexcept override;
  /// Holding brakes: a braked crank is held by a dry friction of kBrakeTorque on its hinge
  /// (MuJoCo's friction loss, as stiff as the closing constraints) for the next steps; a
  /// braked fourth axis keeps its angle at zero speed. With all four braked the robot stands
  /// still without a MuJoCo step.
  bool set_brake(std::size_t axis, bool engaged) noexcept override;
  static constexpr double kBrakeTorque = 1e4;  ///< [N m], far above any torque of the robot

  /// Puts the robot at the state of a platform motion: position s.p, velocity s.pd
  /// (s.pdd is not a state), fourth axis s.phi, s.phid; resets time, drift and status.
  /// Not for the real-time path (kinematics and a MuJoCo forward pass; no allocation).
  SolveStatus set_state(const model::CartesianSample& s) noexcept;

  [[nodiscard]] model::Vec3 platform_position() const noexcept;  ///< [m]
  [[nodiscard]] model::Vec3 platform_velocity() const noexcept;  ///< [m/s]
  [[nodiscard]] double time() const noexcept { return time_; }   ///< simulated since start [s]

  /// Changes the true payload on the platform (a pick or a release) [kg], effective from
  /// the next step; false (nothing changed) if not finite or < 0. No allocation.
  bool set_payload(double kg) noexcept;
  [[nodiscard]] double payload() const noexcept { return payload_; }

  /// Largest |efc_pos| of the closing constraints at the start of any MuJoCo step since
  /// start or set_state() [m].
  [[nodiscard]] double constraint_drift() const noexcept { return drift_; }
  /// |efc_pos| of the closing constraints at the current state [m] (runs MuJoCo's
  /// position stage; not for the real-time path).
  [[nodiscard]] double constraint_violation() noexcept;
  /// Total mechanical energy at the current state [J]: MuJoCo's kinetic (armature
  /// included) and gravitational potential of the rigid model, plus the fourth axis'
  /// kinetic energy. Runs MuJoCo's position and velocity stages (not real time).
  [[nodiscard]] double energy() noexcept;
  /// Torque last applied to an axis [N m].
  [[nodiscard]] double applied_torque(std::size_t axis) const noexcept;

  [[nodiscard]] PlantStatus status() const noexcept { return status_; }
  /// Inertia of the fourth axis J_phi [kg m^2].
  [[nodiscard]] double phi_inertia() const noexcept { return J_phi_; }
  /// MuJoCo steps run since start.
  [[nodiscard]] std::uint64_t mujoco_steps() const noexcept { return steps_; }
  [[nodiscard]] const DeltaPlantOptions& options() const noexcept { return opt_; }
  [[nodiscard]] const mjModel_* model() const noexcept;

 private:
  DeltaPlant() = default;
  bool init(const model::Params& P, std::string& err);
  int bad_state_warnings() const noexcept;

  DeltaPlantOptions opt_;
  std::unique_ptr<ConstrainedInverse> ci_;  ///< owns the model; its data sets states
  mjData_* d_ = nullptr;                    ///< the simulation's own data
  int crank_qpos_[3]{}, crank_dof_[3]{};
  int plat_qpos_[3]{}, plat_dof_[3]{};
  int warn0_ = 0;
  double h_ = 0.0;  ///< MuJoCo step the constraint time constants were set for [s]
  double J_phi_ = 0.0;
  double payload_ = 0.0;
  int platform_body_ = -1;
  double phi_ = 0.0, phid_ = 0.0;
  std::array<double, kAxes> tau_{};
  std::array<bool, kAxes> braked_{};
  double time_ = 0.0;
  double drift_ = 0.0;
  std::uint64_t steps_ = 0;
  PlantStatus status_ = PlantStatus::Ok;
};

}  // namespace delta::sim::mujoco
