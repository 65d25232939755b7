#include "delta/sim/mujoco/validation.hpp"

#include <cmath>
#include <cstddef>

#include "delta/model/dynamics.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::sim::mujoco {

std::vector<double> sample_times(double duration, double rate_hz) {
  const auto n = static_cast<std::size_t>(std::llround(duration * rate_hz));
  std::vector<double> t(n + 1);
  for (std::size_t k = 0; k <= n; ++k) t[k] = static_cast<double>(k) / rate_hz;
  return t;
}

bool model_torques(const model::Params& P, model::Reduction reduction, double payload,
                   const std::vector<double>& times, TorqueSeries& tau, std::string& err) {
  tau.assign(times.size(), model::Vec3::Zero());
  for (std::size_t k = 0; k < times.size(); ++k) {
    const model::CartesianSample s = model::test_trajectory(times[k]);
    model::KinData kd;
    model::Status st = model::inverse_kinematics(P, s.p, kd);
    if (st.ok()) st = model::differential_kinematics(P, s.pd, s.pdd, kd);
    model::Vec4 t4;
    if (st.ok()) {
      const model::MassModel m = model::mass_model(P, reduction, payload, s.p);
      st = model::inverse_dynamics(P, m, kd, s.phid, s.phidd, t4);
    }
    if (!st.ok()) {
      err = "model at t = " + std::to_string(times[k]) + " s: " + model::describe(st.code);
      return false;
    }
    tau[k] = t4.head<3>();
  }
  return true;
}

bool mujoco_torques(ConstrainedInverse& solver, const std::vector<double>& times, TorqueSeries& tau,
                    SolveDiagnostics& diag, std::string& err) {
  tau.assign(times.size(), model::Vec3::Zero());
  diag = {};
  for (std::size_t k = 0; k < times.size(); ++k) {
    const SolveStatus st = solver.solve(model::test_trajectory(times[k]), tau[k]);
    if (!st.ok()) {
      err = "MuJoCo at t = " + std::to_string(times[k]) + " s: " +
            (st.code == SolveCode::Kinematics ? model::describe(st.kin.code) : "non-finite torque");
      return false;
    }
    diag.max_residual = std::fmax(diag.max_residual, solver.relative_residual());
    diag.max_violation = std::fmax(diag.max_violation, solver.constraint_violation());
  }
  return true;
}

double max_abs(const TorqueSeries& tau) {
  double m = 0.0;
  for (const auto& t : tau) m = std::fmax(m, t.cwiseAbs().maxCoeff());
  return m;
}

std::vector<double> error_series(const TorqueSeries& tau, const TorqueSeries& ref) {
  const double scale = max_abs(ref);
  std::vector<double> E(tau.size());
  for (std::size_t k = 0; k < tau.size(); ++k) E[k] = (tau[k] - ref[k]).cwiseAbs().sum() / scale;
  return E;
}

ErrorStats error_stats(const std::vector<double>& E, const std::vector<double>& times) {
  ErrorStats s;
  double sq = 0.0;
  for (std::size_t k = 0; k < E.size(); ++k) {
    sq += E[k] * E[k];
    if (E[k] > s.e_max) {
      s.e_max = E[k];
      s.t_at_max = times[k];
    }
  }
  s.e_rms = E.empty() ? 0.0 : std::sqrt(sq / static_cast<double>(E.size()));
  return s;
}

}  // namespace delta::sim::mujoco
