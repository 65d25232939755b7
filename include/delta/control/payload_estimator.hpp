#pragma once
// The payload, online: a recursive estimate of the payload mass from the residual between
// the drives' measured torque and the model, inside the control cycle.
//
// The model is linear in the platform mass (regressor.hpp, column m_P): with the robot
// identified, the three crank torques are
//     tau_measured = tau_model(payload = 0) + y * payload + noise,
// y = the crank torques per kg on the platform (model::payload_torques: J^T-like of
// pdd + g e_z). Per cycle the estimator takes y and the residual r = tau_measured -
// tau_model(0) at one instant and keeps the exponentially weighted least-squares estimate
//     S_k = lambda S_{k-1} + sum_i y_i^2,   b_k = lambda b_{k-1} + sum_i y_i r_i,
//     payload_est = b_k / S_k   clamped to [0, max_payload],
// lambda = exp(-T / time_constant): the data of the last time_constant seconds count
// (a recursive least-squares with forgetting on one parameter).
//
// Observability: a crank's row takes part only while it moves faster than min_speed when
// the model has Coulomb friction on it (at standstill static friction is anywhere in
// [-c, c]: the residual says nothing about the payload), and the update is made only when
// the rows taken carry information sum_i y_i^2 >= min_information (vertical acceleration
// or gravity load). Otherwise nothing changes: neither the estimate nor its memory (so a
// dwell keeps the estimate).
//
// Fixed size, no allocation, no system call, no exception (tests/control prove it).
#include <cstdint>

#include "delta/model/kinematics.hpp"
#include "delta/model/params.hpp"

namespace delta::control {

enum class PayloadEstimation : std::uint8_t {
  Off,     ///< no estimate
  Report,  ///< estimate (telemetry, status); the model keeps its belief
  Adapt,   ///< estimate, and the model's belief follows it at a bounded rate
};

const char* payload_estimation_name(PayloadEstimation m);

struct PayloadEstimatorConfig {
  PayloadEstimation mode = PayloadEstimation::Off;
  double time_constant = 0.1;    ///< [s] memory of the estimate, > 0
  double min_information = 1.0;  ///< [(N m / kg)^2] per cycle, >= 0
  /// [rad/s] a crank with Coulomb friction counts only above this speed; < 0: derived,
  /// 3 x robot.friction.smoothing (tanh(3) = 0.995: the friction is at its sliding value).
  double min_speed = -1.0;
};

class PayloadEstimator {
 public:
  /// `period` [s] > 0, `max_payload` >= 0 [kg]; friction decides which cranks need to move.
  void configure(const PayloadEstimatorConfig& cfg, double period, double max_payload,
                 const model::Friction& friction) noexcept;
  /// Starts from `initial` [kg] (the belief) with no data.
  void reset(double initial) noexcept;
  /// One instant: y [N m / kg] and residual r [N m] of the three cranks, their speeds qd
  /// [rad/s]. Returns true if the estimate was updated (observable), false otherwise
  /// (also for non-finite input, which is ignored).
  bool update(const model::Vec3& y, const model::Vec3& r, const model::Vec3& qd) noexcept;

  [[nodiscard]] double estimate() const noexcept { return estimate_; }
  /// Weight of the data behind the estimate, sum of lambda^age y^2 [(N m / kg)^2].
  [[nodiscard]] double information() const noexcept { return S_; }
  [[nodiscard]] std::uint64_t updates() const noexcept { return updates_; }
  [[nodiscard]] const PayloadEstimatorConfig& config() const noexcept { return cfg_; }
  [[nodiscard]] double min_speed() const noexcept { return min_speed_; }

 private:
  PayloadEstimatorConfig cfg_{};
  double lambda_ = 0.99;
  double max_ = 20.0;
  double min_speed_ = 0.15;
  bool needs_motion_[3] = {false, false, false};
  double S_ = 0.0, b_ = 0.0;
  double estimate_ = 0.0;
  std::uint64_t updates_ = 0;
};

}  // namespace delta::control
