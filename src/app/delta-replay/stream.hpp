#pragma once
// The pose stream of delta-replay (the interpolator's stand-in): which pose set answers
// the k-th SYNC. Pure: no I/O, no clock; load-time code allocates, next() does not.
//
// Timing. Set k (answering SYNC k, k = 0, 1, ...) is the pose for the output time
//   tau_k = (k + lead) / rate   [s]
// i.e. with lead 1 (the default) the pose for the NEXT cycle: a setpoint computed after
// SYNC k acts at SYNC k+1. Its cycle counter is (k + lead) mod the format's modulus
// (256 classic, 65536 FD), so counters increase by one per SYNC.
//
// Output time tau -> trajectory time sigma(tau) (D = trajectory length, R = ramp-in):
//   R = 0:  sigma = t0 + tau for tau <= D, then the last pose held for `hold` seconds.
//   R > 0:  a smooth start from rest at the first pose: sigma' rises from 0 to 1 as the
//           quintic smootherstep S(u) = 10u^3 - 15u^4 + 6u^5, u = tau / R, over R seconds,
//           covering the first R/2 seconds of the trajectory along its own path; then the
//           trajectory exactly (sigma = t0 + tau - R/2); then the mirror image, slowing to
//           rest at the last pose over the last R/2 seconds of the trajectory; then a hold.
//           Output length D + R + hold. Samples are p(sigma), p'(sigma) sigma',
//           p''(sigma) sigma'^2 + p'(sigma) sigma'' (position, velocity and acceleration
//           continuous, zero velocity and acceleration at both rests).
// The path never leaves the trajectory's own, so a workspace that holds the trajectory
// holds the ramps; the start speed is zero (the controller's start_speed_max).
//
// Faults (for tests; K is a SYNC index, 0-based; each option may be given several times):
//   nan_at K        set K carries x = NaN (encoded as "not available")
//   inf_at K        set K carries x = +infinity and z = -infinity (the encoder writes "not
//                   available" for both: an integer field has no infinity)
//   stop_at K       no set from SYNC K on (the stream goes silent; the program still ends
//                   when the trajectory would have)
//   drop_at K       SYNC K is not answered (one missing set)
//   jump_at K:M     x is offset by M metres from set K on (a step in the stream)
//   repeat_at K     SYNC K gets the previous set again (same counter, same pose)
//   skip_at K       the stream jumps one set ahead at SYNC K (a counter value and one
//                   period of trajectory time are skipped)
//   backwards_at K  SYNC K gets the set of two SYNCs before (counter and time go back),
//                   SYNC K+1 continues as if nothing happened
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "delta/control/pose_frames.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::replay {

/// Where the poses come from: the report's test trajectory, or samples of a CSV file.
struct TrajectorySource {
  bool test_trajectory = true;
  double t0 = 0.0;                                ///< test trajectory: start [s]
  double duration = model::kTestTrajectoryDuration;  ///< test trajectory: length [s]
  std::vector<model::CartesianSample> samples;    ///< CSV: strictly increasing t
  bool has_derivatives = true;                    ///< CSV: the derivative columns were given

  [[nodiscard]] double start() const;
  [[nodiscard]] double end() const;
  /// The trajectory at time t in [start(), end()] (clamped): the test trajectory exactly,
  /// a CSV by linear interpolation of every column.
  [[nodiscard]] model::CartesianSample at(double t) const;
};

struct JumpFault {
  std::uint64_t at = 0;
  double metres = 0.0;
};

struct StreamOptions {
  double rate_hz = 250.0;           ///< SYNC rate [Hz]
  std::uint32_t lead = 1;           ///< sets are for tau = (k + lead) / rate
  double ramp_in = 0.0;             ///< R [s], 0: none
  double hold = 0.0;                ///< [s] last pose held at the end
  bool with_derivatives = false;    ///< send velocities and accelerations (flags 0x03)
  control::PoseFrameFormat format = control::PoseFrameFormat::Classic;
  std::vector<std::uint64_t> nan_at, inf_at, stop_at, drop_at, repeat_at, skip_at, backwards_at;
  std::vector<JumpFault> jump_at;
};

/// Output time -> trajectory time with its first two derivatives (see the header).
struct TimeWarp {
  double sigma = 0.0, sigma_d = 1.0, sigma_dd = 0.0;
};
TimeWarp time_warp(double tau, double t0, double length, double ramp);

class PoseStream {
 public:
  /// Samples the whole stream up front. Throws std::invalid_argument with a reason for
  /// bad options (rate, ramp longer than the trajectory, derivatives requested from a CSV
  /// without them) or a pose outside the frame's range.
  PoseStream(const TrajectorySource& src, StreamOptions opt);

  /// Output length (trajectory + ramp + hold) [s].
  [[nodiscard]] double duration() const { return duration_; }
  /// Number of sets of the undisturbed stream.
  [[nodiscard]] std::size_t size() const { return sets_.size(); }
  /// The undisturbed set j (for tau_j), as encoded.
  [[nodiscard]] const control::PoseMessage& set(std::size_t j) const { return sets_[j]; }
  /// Output time of set j [s].
  [[nodiscard]] double tau(std::size_t j) const;

  enum class Answer : std::uint8_t {
    Send,    ///< `out` holds the set to send for this SYNC
    Silent,  ///< nothing for this SYNC (stopped or dropped)
    Done,    ///< the stream has ended: nothing for this SYNC or any later one
  };
  /// The answer to the next SYNC (call once per SYNC received). No allocation.
  Answer next(control::PoseMessage& out);
  /// SYNCs answered so far (calls of next()).
  [[nodiscard]] std::uint64_t syncs() const { return k_; }
  /// True once the last set has been handed out (or passed over).
  [[nodiscard]] bool finished() const;

 private:
  static bool has(const std::vector<std::uint64_t>& v, std::uint64_t k);
  control::PoseMessage make(std::size_t j) const;

  StreamOptions opt_;
  std::vector<control::PoseMessage> sets_;
  double duration_ = 0.0;
  std::uint64_t k_ = 0;      ///< next SYNC index
  std::uint64_t skips_ = 0;  ///< skip_at faults passed
};

}  // namespace delta::replay
