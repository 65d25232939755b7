#include "delta/control/payload_estimator.hpp"

#include <algorithm>
#include <cmath>

namespace delta::control {

const char* payload_estimation_name(PayloadEstimation m) {
  switch (m) {
    case PayloadEstimation::Off: return "off";
    case PayloadEstimation::Report: return "report";
    case PayloadEstimation::Adapt: return "adapt";
  }
  return "?";
}

void PayloadEstimator::configure(const PayloadEstimatorConfig& cfg, double period, double max_payload,
                                 const model::Friction& friction) noexcept {
  cfg_ = cfg;
  lambda_ = std::exp(-period / cfg.time_constant);
  max_ = max_payload;
  min_speed_ = cfg.min_speed >= 0.0 ? cfg.min_speed : 3.0 * friction.smoothing;
  for (std::size_t i = 0; i < 3; ++i) needs_motion_[i] = friction.coulomb[i] > 0.0;
  reset(0.0);
}

void PayloadEstimator::reset(double initial) noexcept {
  S_ = 0.0;
  b_ = 0.0;
  estimate_ = std::clamp(std::isfinite(initial) ? initial : 0.0, 0.0, max_);
}

bool PayloadEstimator::update(const model::Vec3& y, const model::Vec3& r, const model::Vec3& qd) noexcept {
  if (!y.allFinite() || !r.allFinite() || !qd.allFinite()) return false;
  double yy = 0.0, yr = 0.0;
  for (int i = 0; i < 3; ++i) {
    if (needs_motion_[i] && std::abs(qd[i]) < min_speed_) continue;
    yy += y[i] * y[i];
    yr += y[i] * r[i];
  }
  if (!(yy >= cfg_.min_information) || yy == 0.0) return false;
  S_ = lambda_ * S_ + yy;
  b_ = lambda_ * b_ + yr;
  estimate_ = std::clamp(b_ / S_, 0.0, max_);
  ++updates_;
  return true;
}

}  // namespace delta::control
