#pragma once
// A pose source that repeats one cycle without end, for long runs of one node (the soak,
// tools/soak): from rest at home, a quintic ramp onto the report's test trajectory
// (50)-(52), a stretch of it, a quintic back to rest at home, a dwell at home; again.
//
// The cycle is computed once at load time (test_trajectory_cycle) and read by index in
// the control cycle: sample j is cycle[j mod N], so every repetition hands the
// controller bit for bit the same poses. Units: SI (m, rad, s).
#include <cstdint>
#include <limits>
#include <vector>

#include "delta/control/pose_source.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::control {

/// The shape of one cycle [s]. Home is p_test(0), phi_test(0), at rest. The defaults:
/// the quintic from t_end = 2.6 s over 0.3 s stays inside the box the test trajectory
/// itself spans (|x|, |y| <= 0.25 m, -0.8556 <= z <= -0.6556 m) with at most 131 m/s^2
/// (the trajectory's own peak is 230 m/s^2); from most other end times the quintic
/// overshoots the box (from 2.0 s over 0.5 s it reaches z = -1.08 m, outside the workspace).
struct LoopShape {
  double ramp_in = 0.5;   ///< blend from home onto the trajectory: p0 + w(t/ramp_in) (p_test(t) - p0),
                          ///< w = 10 s^3 - 15 s^4 + 6 s^5 (as the closed-loop bench enters it)
  double t_end = 2.6;     ///< trajectory time where the stretch ends (>= ramp_in); the stretch is
                          ///< exactly p_test(t) for ramp_in <= t <= t_end
  double ramp_out = 0.3;  ///< quintic from the state at t_end (p, p', p'') to home at rest
  double dwell = 0.5;     ///< at home, at rest, before the next repetition
  bool dwell_first = false;  ///< the cycle begins with the dwell (rotated by the dwell's
                             ///< samples): a robot that was just enabled settles at home
                             ///< before its first ramp, as before every later one
};

/// Ramp-out: the quintic x(tau) over [0, T] with x(0) = x0, x'(0) = v0, x''(0) = a0 and
/// x(T) = x1, x'(T) = x''(T) = 0. Returns x, x', x'' at tau (clamped to [0, T]).
struct Quintic1 {
  double x = 0.0, v = 0.0, a = 0.0;
};
Quintic1 quintic_to_rest(double x0, double v0, double a0, double x1, double T, double tau) noexcept;

/// One cycle sampled at `period` (load time; allocates). Samples k = 0 .. N-1 at
/// t = k period: ramp-in and stretch for t in [0, t_end], ramp-out after it, then the
/// dwell (with dwell_first: the dwell, then the rest). The ramp-in's first sample, the
/// last ramp-out sample and the dwell samples are home exactly, with zero derivatives. Returns an empty vector if the shape is invalid (period > 0, ramp_in >= 0,
/// t_end >= ramp_in, ramp_out > 0, dwell >= 0 needed).
std::vector<model::CartesianSample> test_trajectory_cycle(double period, const LoopShape& shape);

/// Repeats `cycle` without end: sample j = cycle[j mod N] (t replaced by the cycle-local
/// time k period as stored), counter j mod 65536. Velocities and accelerations given.
class LoopingPoseSource final : public PoseSource {
 public:
  explicit LoopingPoseSource(std::vector<model::CartesianSample> cycle) : cycle_(std::move(cycle)) {}

  bool sample(std::uint64_t j, PoseMessage& out) const noexcept override;
  /// Endless (UINT64_MAX), or 0 for an empty cycle.
  [[nodiscard]] std::uint64_t size() const noexcept override {
    return cycle_.empty() ? 0 : std::numeric_limits<std::uint64_t>::max();
  }
  /// Samples per repetition.
  [[nodiscard]] std::uint64_t cycle_length() const noexcept { return cycle_.size(); }
  [[nodiscard]] const std::vector<model::CartesianSample>& cycle() const { return cycle_; }

 private:
  std::vector<model::CartesianSample> cycle_;
};

}  // namespace delta::control
