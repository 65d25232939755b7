#pragma once
// The closed-loop bench's rig, shared by delta-closedloop and delta-soak: the simulated
// drives set up as the bench sets them, and the robot behind holding brakes.
#include <array>
#include <cstddef>

#include "delta/model/kinematics.hpp"
#include "delta/node/config.hpp"
#include "delta/sim/drives/drive_params.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/mujoco/delta_plant.hpp"

namespace delta::closedloop {

/// The four drives as the bench sets them up (the same gains in every run; delta-simdrive
/// --plant delta --node-config sets them up the same way): units and rated torque from the node's
/// configuration, internal loop rate `rate_hz`, the velocity loop gain scaled to each
/// axis' inertia at the start pose (kv = bandwidth J / G^2, motor side; J the diagonal of
/// the model's mass matrix with `payload` for the cranks, J_phi for the fourth axis),
/// the rest the defaults. Throws std::runtime_error when p0 has no joint-space model.
std::array<sim::drives::DriveParams, 4> bench_drives(const node::NodeConfig& cfg, double rate_hz, double payload,
                                                    const model::Vec3& p0, double J_phi, double bandwidth = 1000.0);
/// The same with the inertia the drives' loops are set for taken from `P` (the
/// simulated robot's parameters) instead of the node's configuration.
std::array<sim::drives::DriveParams, 4> bench_drives(const node::NodeConfig& cfg, const model::Params& P,
                                                    double rate_hz, double payload, const model::Vec3& p0, double J_phi,
                                                    double bandwidth = 1000.0);

/// The rigid MuJoCo plant's options for a robot: its joint friction (robot.friction:
/// viscous, Coulomb, smoothing) acting in the plant; the rest the defaults.
sim::mujoco::DeltaPlantOptions plant_options(const model::Params& robot);

/// The plant behind a holding brake of the whole robot: it does not move while hold(true)
/// (as a robot with motor brakes; hold it while any drive is neither enabled nor
/// quick-stopping). Per-axis brakes (DriveParams::brake) go through to the plant.
class BrakedPlant final : public sim::drives::Plant {
 public:
  explicit BrakedPlant(sim::drives::Plant& p) : p_(p) {}
  [[nodiscard]] std::size_t axes() const noexcept override { return p_.axes(); }
  void step(double dt, const double* tau) noexcept override {
    if (!brake_) p_.step(dt, tau);
  }
  [[nodiscard]] sim::drives::JointState joint(std::size_t a) const noexcept override { return p_.joint(a); }
  bool set_brake(std::size_t axis, bool engaged) noexcept override { return p_.set_brake(axis, engaged); }
  void hold(bool on) noexcept { brake_ = on; }

 private:
  sim::drives::Plant& p_;
  bool brake_ = true;
};

/// Every drive of the set in operation enabled or quick stop active (torque on).
bool drives_powered(sim::drives::DriveSet& set);

}  // namespace delta::closedloop
