#include "delta/canopen/scaling.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace delta::canopen {

namespace {

template <typename T>
Scaled<T> round_saturate(double x) {
  constexpr double lo = static_cast<double>(std::numeric_limits<T>::min());
  constexpr double hi = static_cast<double>(std::numeric_limits<T>::max());
  if (std::isnan(x)) return {T{0}, true};
  const double r = std::nearbyint(x);
  if (r < lo) return {std::numeric_limits<T>::min(), true};
  if (r > hi) return {std::numeric_limits<T>::max(), true};
  return {static_cast<T>(r), false};
}

bool finite_positive(double x) { return std::isfinite(x) && x > 0.0; }

}  // namespace

const char* scaling_status_text(ScalingStatus s) {
  switch (s) {
    case ScalingStatus::Ok: return "ok";
    case ScalingStatus::BadGear: return "gear ratio must be finite and > 0";
    case ScalingStatus::BadCounts: return "encoder counts per revolution must be finite and > 0";
    case ScalingStatus::BadDirection: return "direction must be +1 or -1";
    case ScalingStatus::NoRatedTorque: return "rated torque (0x6076) must be > 0";
    case ScalingStatus::BadLimit: return "torque limit must be finite and >= 0";
    case ScalingStatus::BadVelocityUnit: return "velocity unit factor must be finite and > 0";
  }
  return "?";
}

ScalingStatus validate(const DriveScaling& s, bool need_rated) {
  if (!finite_positive(s.gear_ratio)) return ScalingStatus::BadGear;
  if (!finite_positive(s.counts_per_rev)) return ScalingStatus::BadCounts;
  if (s.direction != 1 && s.direction != -1) return ScalingStatus::BadDirection;
  if (!finite_positive(s.velocity_units_per_count_s)) return ScalingStatus::BadVelocityUnit;
  if (!std::isfinite(s.torque_limit_Nm) || s.torque_limit_Nm < 0.0) return ScalingStatus::BadLimit;
  if (!std::isfinite(s.rated_torque_mNm) || s.rated_torque_mNm < 0.0 ||
      (need_rated && s.rated_torque_mNm == 0.0))
    return ScalingStatus::NoRatedTorque;
  if (!std::isfinite(s.torque_offset_reference_mNm) || s.torque_offset_reference_mNm < 0.0)
    return ScalingStatus::NoRatedTorque;
  return ScalingStatus::Ok;
}

void Scaler::set(const DriveScaling& s) {
  p_ = s;
  const double d = s.direction < 0 ? -1.0 : 1.0;
  counts_per_rad_ = d * s.gear_ratio * s.counts_per_rev / (2.0 * std::numbers::pi);
  vel_per_rad_s_ = counts_per_rad_ * s.velocity_units_per_count_s;
  const double rated = s.rated_torque_mNm;
  const double off_ref = s.torque_offset_reference_mNm > 0.0 ? s.torque_offset_reference_mNm : rated;
  pm_per_Nm_ = rated > 0.0 ? d / s.gear_ratio * 1e6 / rated : 0.0;
  off_pm_per_Nm_ = off_ref > 0.0 ? d / s.gear_ratio * 1e6 / off_ref : 0.0;
  // Default limit: the rated motor torque seen at the joint.
  limit_Nm_ = s.torque_limit_Nm > 0.0 ? s.torque_limit_Nm : rated * 1e-3 * s.gear_ratio;
}

Scaled<std::int32_t> Scaler::position_to_counts(double q_rad) const {
  return round_saturate<std::int32_t>((q_rad - p_.zero_offset_rad) * counts_per_rad_);
}

double Scaler::counts_to_position(std::int32_t counts) const {
  return p_.zero_offset_rad + static_cast<double>(counts) / counts_per_rad_;
}

Scaled<std::int32_t> Scaler::velocity_to_device(double qd_rad_s) const {
  return round_saturate<std::int32_t>(qd_rad_s * vel_per_rad_s_);
}

double Scaler::device_to_velocity(std::int32_t v) const {
  return static_cast<double>(v) / vel_per_rad_s_;
}

namespace {
// Torque [N m] clamped to +-limit, then per mille with `pm_per_Nm` (0: not scalable).
Scaled<std::int16_t> limited_permille(double tau_Nm, double limit_Nm, double pm_per_Nm) {
  if (pm_per_Nm == 0.0) return {0, true};
  bool limited = false;
  if (tau_Nm > limit_Nm) {
    tau_Nm = limit_Nm;
    limited = true;
  } else if (tau_Nm < -limit_Nm) {
    tau_Nm = -limit_Nm;
    limited = true;
  }
  auto r = round_saturate<std::int16_t>(tau_Nm * pm_per_Nm);
  r.saturated = r.saturated || limited;
  return r;
}
}  // namespace

Scaled<std::int16_t> Scaler::torque_to_permille(double tau_Nm) const {
  return limited_permille(tau_Nm, limit_Nm_, pm_per_Nm_);
}

double Scaler::permille_to_torque(std::int16_t pm) const {
  return pm_per_Nm_ == 0.0 ? 0.0 : static_cast<double>(pm) / pm_per_Nm_;
}

Scaled<std::int16_t> Scaler::torque_offset_to_permille(double tau_Nm) const {
  return limited_permille(tau_Nm, limit_Nm_, off_pm_per_Nm_);
}

}  // namespace delta::canopen
