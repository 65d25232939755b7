#pragma once
// Supervisor building blocks, pure and allocation-free: the states of the node, the
// controlled stop along the path and the output guard that every setpoint passes
// last. The state machine itself runs in Controller::step (controller.hpp).
#include <cstdint>

#include "delta/control/control_law.hpp"
#include "delta/control/limits.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::control {

enum class SupervisorState : std::uint8_t {
  Idle,      ///< drives disabled, nothing commanded
  Booting,   ///< the CANopen master boots and configures the drives
  Enabling,  ///< drives commanded to operation enabled (timeout -> Fault)
  Running,   ///< following the pose stream (holding until the first valid pose)
  Stopping,  ///< controlled stop along the path
  Stopped,   ///< holding position, drives enabled
  Fault,     ///< drives quick-stopped or disabled; leave with a reset command
};
const char* state_name(SupervisorState s);

/// High-level command per drive; the CANopen master turns it into controlwords.
enum class DriveCommand : std::uint8_t {
  None,        ///< keep the drive's state
  Disable,     ///< shutdown: leave operation enabled, power stage off
  Enable,      ///< bring the drive to operation enabled
  QuickStop,   ///< CiA 402 quick stop (the drive's own ramp)
  FaultReset,  ///< rising edge of controlword bit 7
};
const char* command_name(DriveCommand c);

/// Controlled stop: decelerate along the last direction of motion with `decel` to
/// zero speed, then hold; the fourth axis independently with `phi_decel`.
struct StopConfig {
  double decel = 250.0;       ///< [m/s^2] along the path (the test trajectory peaks at 244)
  double phi_decel = 500.0;   ///< [rad/s^2]
  std::uint32_t stale_cycles = 3;  ///< cycles without a usable pose before stopping
};

/// The stop path from `s0` (its position, velocity; its acceleration is ignored) at
/// time `t` >= 0 after the stop began. Returns true once both speeds are zero.
bool stop_sample(const model::CartesianSample& s0, const StopConfig& c, double t,
                 model::CartesianSample& out);

/// Bits per joint (bit j = joint j) of what the guard changed.
struct GuardReport {
  std::uint8_t non_finite = 0;  ///< a value was NaN/inf and replaced
  std::uint8_t position = 0;    ///< position clamped into [q_min, q_max]
  std::uint8_t step = 0;        ///< position step clamped to qd_max * period
  std::uint8_t velocity = 0;    ///< velocity offset clamped to qd_max
  std::uint8_t torque = 0;      ///< torque or torque offset clamped to tau_max
  [[nodiscard]] bool any() const { return (non_finite | position | step | velocity | torque) != 0; }
};

/// The last stage before the bus: makes every value finite and within the limits.
/// A non-finite position is replaced by `prev_position` (the last emitted one, or the
/// centre of the range if that is not finite either); non-finite offsets and torques
/// by 0. Position steps are limited to qd_max * period from `prev_position`, then
/// everything is clamped to its range. After it, out is finite and within limits.
GuardReport guard_setpoints(const JointLimits& L, double period, const Vec4& prev_position,
                            LawOutput& out);

}  // namespace delta::control
