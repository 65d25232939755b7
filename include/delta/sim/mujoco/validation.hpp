#pragma once
// Model-against-MuJoCo comparison along a trajectory: torque series and the report's
// error measure (Sec. 4.1)
//
//     E(t) = sum_i |tau_i(t) - tau_i,n(t)| / max(tau),   i = 1..3,
//
// where tau_n is the reference (the multibody model) and max(tau) is the largest
// |tau_i,n| over the whole trajectory and all three drives. Load-time code: allocates.
#include <string>
#include <vector>

#include "delta/model/kinematics.hpp"
#include "delta/model/params.hpp"
#include "delta/sim/mujoco/inverse.hpp"

namespace delta::sim::mujoco {

using TorqueSeries = std::vector<model::Vec3>;

/// Sample times 0, 1/rate, ..., duration (inclusive) [s].
std::vector<double> sample_times(double duration, double rate_hz);

/// Crank torques of model::inverse_dynamics at `reduction` with `payload` on the test
/// trajectory at `times`. False with a reason on the first failing sample.
bool model_torques(const model::Params& P, model::Reduction reduction, double payload,
                   const std::vector<double>& times, TorqueSeries& tau, std::string& err);

/// Crank torques of a MuJoCo model on the test trajectory at `times`. Also returns the
/// largest relative least-squares residual and constraint violation seen.
struct SolveDiagnostics {
  double max_residual = 0.0;   ///< relative, see ConstrainedInverse::relative_residual
  double max_violation = 0.0;  ///< [m] (or rad/m for the joint equalities)
};
bool mujoco_torques(ConstrainedInverse& solver, const std::vector<double>& times, TorqueSeries& tau,
                    SolveDiagnostics& diag, std::string& err);

/// max over samples and drives of |tau_i| [N m].
double max_abs(const TorqueSeries& tau);

/// E(t) of `tau` against the reference `ref` (same length), normalised by max_abs(ref).
std::vector<double> error_series(const TorqueSeries& tau, const TorqueSeries& ref);

struct ErrorStats {
  double e_max = 0.0;
  double e_rms = 0.0;
  double t_at_max = 0.0;  ///< [s]
};
ErrorStats error_stats(const std::vector<double>& E, const std::vector<double>& times);

}  // namespace delta::sim::mujoco
