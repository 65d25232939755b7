// Measures what the causal derivative estimator (delta/model/estimator.hpp) costs in
// feedforward torque on the report's test trajectory (eqs. 50-52, 10 s, full model,
// no payload): the pose stream is sampled at 1 kHz and 4 kHz, optionally quantised to
// 1 nm, fed through the estimator, and the crank torques computed from the estimated
// (p, pd, pdd) are compared with those from the exact derivatives.
//
// Columns:
//   tau err @t_out  RMS / max over the three cranks of tau(estimate) - tau(exact) at
//                   the instant the estimate refers to (t_out = t - delay): the
//                   estimator's own error; the controller then runs `delay` late.
//   tau err @t      max of tau(estimate) - tau(exact at the newest sample t): what the
//                   delay costs if the controller ignored it.
//   delay           output delay [ms] (the phase delay: constant, by construction).
// Usage: delta-estimator-error [--duration S]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "delta/model/dynamics.hpp"
#include "delta/model/estimator.hpp"
#include "delta/model/trajectory.hpp"

using namespace delta::model;

namespace {

bool torque(const Params& P, const CartesianSample& s, Vec4& tau) {
  KinData kd;
  if (!inverse_kinematics(P, s.p, kd).ok()) return false;
  if (!differential_kinematics(P, s.pd, s.pdd, kd).ok()) return false;
  const MassModel m = mass_model(P, Reduction::Full, P.raw.inertia.payload, s.p);
  return inverse_dynamics(P, m, kd, s.phid, s.phidd, tau).ok();
}

struct Result {
  double rms = 0.0, max = 0.0, max_vs_now = 0.0, tau_max = 0.0;
  bool ok = true;
};

Result run(const Params& P, const EstimatorConfig& cfg, double quantum, double duration) {
  Result r;
  DerivativeEstimator est;
  if (!est.configure(cfg)) {
    r.ok = false;
    return r;
  }
  const long n = std::lround(duration / cfg.period);
  double sum2 = 0.0;
  long count = 0;
  for (long k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * cfg.period;
    CartesianSample in = test_trajectory(t);
    if (quantum > 0.0) {
      for (int i = 0; i < 3; ++i) in.p[i] = std::round(in.p[i] / quantum) * quantum;
      in.phi = std::round(in.phi / quantum) * quantum;
    }
    CartesianSample out;
    if (est.push(t, in.p, in.phi, out) != EstimatorCode::Ok) continue;
    const CartesianSample exact = test_trajectory(out.t);
    const CartesianSample now = test_trajectory(t);
    Vec4 te, tx, tn;
    if (!torque(P, out, te) || !torque(P, exact, tx) || !torque(P, now, tn)) {
      r.ok = false;
      return r;
    }
    for (int i = 0; i < 3; ++i) {
      const double e = te[i] - tx[i];
      sum2 += e * e;
      ++count;
      r.max = std::max(r.max, std::fabs(e));
      r.max_vs_now = std::max(r.max_vs_now, std::fabs(te[i] - tn[i]));
      r.tau_max = std::max(r.tau_max, std::fabs(tx[i]));
    }
  }
  r.rms = count > 0 ? std::sqrt(sum2 / static_cast<double>(count)) : 0.0;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  double duration = kTestTrajectoryDuration;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--duration") == 0 && i + 1 < argc) {
      duration = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--duration S]\n", argv[0]);
      return 2;
    }
  }
  const Params P = default_params();
  struct Variant {
    const char* name;
    int window, order, delay;
  };
  const Variant variants[] = {
      {"backward difference (N=3, M=2, d=0)", 3, 2, 0},
      {"LS extrapolating (N=7, M=3, d=0)", 7, 3, 0},
      {"central difference (N=3, M=2, d=1)", 3, 2, 1},
      {"LS centred (N=5, M=2, d=2)", 5, 2, 2},
      {"LS centred (N=7, M=4, d=3)", 7, 4, 3},
      {"LS centred (N=9, M=4, d=4)", 9, 4, 4},
      {"LS centred (N=15, M=4, d=7)", 15, 4, 7},
      {"LS centred (N=21, M=4, d=10)", 21, 4, 10},
      {"LS centred (N=33, M=4, d=16)", 33, 4, 16},
  };
  std::printf("Test trajectory (50)-(52), %.3g s, full model, no payload; tau in N m.\n\n", duration);
  std::printf("| estimator | rate | quantum | delay [ms] | RMS tau err @t_out | max tau err @t_out |"
              " max err / peak tau | max tau err @t |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const Variant& v : variants) {
    for (double rate : {1000.0, 4000.0}) {
      for (double q : {0.0, 1e-9}) {
        const EstimatorConfig cfg{v.window, v.order, v.delay, 1.0 / rate};
        const Result r = run(P, cfg, q, duration);
        if (!r.ok) {
          std::printf("| %s | %.0f Hz | %s | failed |\n", v.name, rate, q > 0 ? "1 nm" : "none");
          continue;
        }
        std::printf("| %s | %.0f Hz | %s | %.3g | %.3g | %.3g | %.2e | %.3g |\n", v.name, rate,
                    q > 0 ? "1 nm" : "none", 1e3 * v.delay / rate, r.rms, r.max, r.max / r.tau_max,
                    r.max_vs_now);
      }
    }
  }
  return 0;
}
