#pragma once
// Unit scaling per drive: SI at the joint (crank) <-> CiA 402 device units at the motor.
//
// Conventions
//   gear_ratio  G = motor revolutions per joint revolution (> 0); the gear is ideal, so
//               motor torque = joint torque / G (no efficiency).
//   direction   d = +1 or -1: sign between the joint angle (model convention: q positive =
//               crank pointing down) and the motor encoder count direction.
//   zero_offset q0 [rad] = joint angle at which the encoder reads 0 counts.
//   counts_per_rev c = encoder counts per MOTOR revolution.
//
//   counts      = d * (q - q0) * G * c / (2 pi)          (rounded to nearest)
//   counts/s    = d * qd * G * c / (2 pi) * velocity_units_per_count_s
//   per mille   = d * (tau / G) [N m] / (reference [mN m] / 1e6)
//                 reference = rated_torque_mNm (0x6076) for 0x6071/0x6077, and
//                 torque_offset_reference_mNm (default: the rated torque) for 0x60B2.
//
// Torque commands are limited to +-torque_limit_Nm (joint side) and to the INT16 range;
// positions and velocities to the INT32 range. Saturation is reported with a flag.
#include <cstdint>

namespace delta::canopen {

struct DriveScaling {
  double gear_ratio = 1.0;              ///< motor rev per joint rev
  double counts_per_rev = 131072.0;     ///< encoder counts per motor rev
  int direction = 1;                    ///< +1 or -1
  double zero_offset_rad = 0.0;         ///< joint angle at 0 counts
  double rated_torque_mNm = 0.0;        ///< 0x6076 at the motor; 0 = read from the drive at boot
  double torque_offset_reference_mNm = 0.0;  ///< reference of 0x60B2; 0 = rated torque
  double torque_limit_Nm = 0.0;         ///< joint-side limit on commanded torque; 0 = rated * G
  /// Drive velocity units per (count/s); 1 when the drive reports counts/s.
  double velocity_units_per_count_s = 1.0;
};

enum class ScalingStatus : std::uint8_t {
  Ok,
  BadGear,        ///< gear ratio not finite and > 0
  BadCounts,      ///< counts per revolution not finite and > 0
  BadDirection,   ///< direction not +1 / -1
  NoRatedTorque,  ///< rated torque 0 or negative (not configured and not read yet)
  BadLimit,       ///< torque limit negative or not finite
  BadVelocityUnit,
};
const char* scaling_status_text(ScalingStatus s);

/// Validation; `need_rated` = false accepts a rated torque still to be read from the drive.
ScalingStatus validate(const DriveScaling& s, bool need_rated = true);

template <typename T>
struct Scaled {
  T value{};
  bool saturated = false;
};

/// Precomputed factors for one drive. Built once at configuration; all conversions are
/// a few multiplications, no allocation.
class Scaler {
 public:
  Scaler() = default;
  explicit Scaler(const DriveScaling& s) { set(s); }
  void set(const DriveScaling& s);
  [[nodiscard]] const DriveScaling& params() const { return p_; }

  [[nodiscard]] Scaled<std::int32_t> position_to_counts(double q_rad) const;
  [[nodiscard]] double counts_to_position(std::int32_t counts) const;
  [[nodiscard]] Scaled<std::int32_t> velocity_to_device(double qd_rad_s) const;
  [[nodiscard]] double device_to_velocity(std::int32_t v) const;
  /// A position rate in counts/s (e.g. from two position samples) -> joint speed [rad/s].
  [[nodiscard]] double counts_rate_to_velocity(double counts_per_s) const { return counts_per_s / counts_per_rad_; }
  /// Joint torque [N m] -> per mille of the rated motor torque (0x6071 / 0x6077).
  [[nodiscard]] Scaled<std::int16_t> torque_to_permille(double tau_Nm) const;
  [[nodiscard]] double permille_to_torque(std::int16_t pm) const;
  /// Joint torque [N m] -> per mille of the torque-offset reference (0x60B2).
  [[nodiscard]] Scaled<std::int16_t> torque_offset_to_permille(double tau_Nm) const;
  [[nodiscard]] double torque_limit_Nm() const { return limit_Nm_; }

 private:
  DriveScaling p_{};
  double counts_per_rad_ = 1.0;    ///< d * G * c / 2pi
  double vel_per_rad_s_ = 1.0;     ///< counts_per_rad_ * velocity unit factor
  double pm_per_Nm_ = 0.0;         ///< d / G * 1e6 / rated
  double off_pm_per_Nm_ = 0.0;     ///< d / G * 1e6 / offset reference
  double limit_Nm_ = 0.0;
};

}  // namespace delta::canopen
