// Cost of identification and of the online payload estimate:
//   BM_Regressor              Y (4 x 16) per sample from the sample's kinematics, level 0, rigid shaft
//   BM_RegressorJointSpace    what the fit does per telemetry sample: the platform motion
//                             of measured (q, qd, qdd) (FK, IK, rates) and Y
//   BM_PayloadTorques         the model per kg of payload at a sample (the controller adds
//                             it to every cycle when control.payload_estimation is on)
//   BM_PayloadEstimatorUpdate one update of the recursive estimate (per cycle)
//   BM_Fit60s/E               delta-ident's fit of 60 s of 1 kHz telemetry (in memory:
//                             filtering, regressor, parallel filtering, weighted NNLS,
//                             standard errors, the parameters back); reading the CSV is
//                             not included (delta-ident fit prints its whole time);
//                             E = 0: the torque's time offset given, 1: estimated
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench_poses.hpp"
#include "delta/control/payload_estimator.hpp"
#include "delta/model/dynamics.hpp"
#include "delta/model/regressor.hpp"
#include "excite.hpp"
#include "fit.hpp"

namespace dm = delta::model;
namespace id = delta::ident;
using delta::bench::pose_kinematics;
using delta::bench::poses;

namespace {

const dm::Params& rigid_params() {
  static const dm::Params P = [] {
    dm::RawParams raw;
    raw.shaft = dm::ShaftModel::Rigid;
    raw.friction.viscous = {0.3, 0.3, 0.3, 0.002};
    raw.friction.coulomb = {1.0, 1.0, 1.0, 0.02};
    dm::Params p;
    dm::ParamError e;
    dm::make_params(raw, p, e);
    return p;
  }();
  return P;
}

void BM_Regressor(benchmark::State& state) {
  const auto& P = rigid_params();
  const auto& s = poses();
  const auto& kds = pose_kinematics();
  dm::Regressor Y;
  std::size_t k = 0;
  for (auto _ : state) {
    dm::Status st = dm::regressor(P, dm::Reduction::Full, kds[k], s[k].phid, s[k].phidd, Y);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(Y);
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_Regressor);

void BM_RegressorJointSpace(benchmark::State& state) {
  const auto& P = rigid_params();
  const auto& s = poses();
  const auto& kds = pose_kinematics();
  dm::Regressor Y;
  dm::KinData kd;
  std::size_t k = 0;
  for (auto _ : state) {
    const dm::KinData& ref = kds[k];
    dm::Status st = dm::joint_motion_kinematics(P, ref.q, ref.qd, ref.qdd, kd);
    if (st.ok()) st = dm::regressor(P, dm::Reduction::Full, kd, s[k].phid, s[k].phidd, Y);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(Y);
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_RegressorJointSpace);

void BM_PayloadTorques(benchmark::State& state) {
  const auto& P = rigid_params();
  const auto& kds = pose_kinematics();
  dm::Vec3 y;
  std::size_t k = 0;
  for (auto _ : state) {
    dm::Status st = dm::payload_torques(P, kds[k], y);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(y);
    k = (k + 1) % kds.size();
  }
}
BENCHMARK(BM_PayloadTorques);

void BM_PayloadEstimatorUpdate(benchmark::State& state) {
  const auto& P = rigid_params();
  const auto& kds = pose_kinematics();
  std::vector<dm::Vec3> ys(kds.size());
  for (std::size_t k = 0; k < kds.size(); ++k) dm::payload_torques(P, kds[k], ys[k]);
  delta::control::PayloadEstimatorConfig c;
  c.mode = delta::control::PayloadEstimation::Report;
  delta::control::PayloadEstimator e;
  e.configure(c, 1e-3, 20.0, P.raw.friction);
  e.reset(0.0);
  std::size_t k = 0;
  for (auto _ : state) {
    const dm::Vec3 r = 0.5 * ys[k];
    const bool u = e.update(ys[k], r, kds[k].qd);
    benchmark::DoNotOptimize(u);
    k = (k + 1) % ys.size();
  }
  benchmark::DoNotOptimize(e.estimate());
}
BENCHMARK(BM_PayloadEstimatorUpdate);

/// 60 s of 1 kHz telemetry of an excitation (delta-ident excite's, 100 candidates) of the
/// robot (exact torques).
const id::Telemetry& telemetry_60s() {
  static const id::Telemetry tel = [] {
    const dm::Params& P = rigid_params();
    id::ExciteSpec spec;
    spec.duration = 60.0;
    spec.sample = 1e-3;
    spec.evaluations = 100;
    const id::FourierTrajectory f = id::optimise_excitation(P, dm::Reduction::Full, id::ExciteLimits{}, spec).trajectory;
    id::Telemetry t;
    t.file = "synthetic";
    t.period = 1e-3;
    id::Segment g;
    for (const dm::CartesianSample& s : id::excitation_samples(spec, f)) {
      dm::KinData kd;
      dm::inverse_kinematics(P, s.p, kd);
      dm::differential_kinematics(P, s.pd, s.pdd, kd);
      dm::Vec4 tau;
      dm::inverse_dynamics(P, dm::mass_model(P, dm::Reduction::Full, 0.0, s.p), kd, s.phid, s.phidd, tau);
      dm::Vec4 q, qd;
      q << kd.q, s.phi;
      qd << kd.qd, s.phid;
      g.t.push_back(s.t);
      g.q.push_back(q);
      g.qd.push_back(qd);
      g.tau.push_back(tau);
      g.line.push_back(static_cast<int>(g.t.size()) + 1);
    }
    t.rows = g.t.size();
    t.segments.push_back(std::move(g));
    return t;
  }();
  return tel;
}

void BM_Fit60s(benchmark::State& state) {
  const auto& P = rigid_params();
  const std::vector<id::Telemetry> runs{telemetry_60s()};
  id::FitOptions o;
  o.estimate_delay = state.range(0) != 0;  // 0: the torque's time offset given (0), 1: estimated
  for (auto _ : state) {
    const id::Prepared d = id::prepare(P, dm::Reduction::Full, runs, o);
    const id::FitResult r = id::fit(P, dm::Reduction::Full, d, o);
    benchmark::DoNotOptimize(r.value.data());
  }
  state.counters["samples"] = static_cast<double>(runs[0].rows);
}
BENCHMARK(BM_Fit60s)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
