// Cost of the model's per-cycle computations on the report's test trajectory (50)-(52):
//   BM_ModelIK            inverse kinematics (q, Jacobian)
//   BM_ModelIKRates       inverse kinematics + qd (15) + qdd (16)
//   BM_ModelDynamics/L    inverse dynamics alone at reduction level L (mass model + tau_1..4),
//                         from precomputed kinematics
//   BM_ModelCycle         the whole cycle: IK, qd, qdd, mass model, tau for four axes, level 0
//   BM_ModelJointSpace    M and h of tau = M qdd + h (computed-torque law), level 0
// Poses cycle through the 1000 samples of bench_poses.hpp; results are passed through
// DoNotOptimize.
#include <benchmark/benchmark.h>

#include "bench_poses.hpp"
#include "delta/model/dynamics.hpp"

namespace dm = delta::model;
using delta::bench::cycle_kinematics;
using delta::bench::params;
using delta::bench::pose_kinematics;
using delta::bench::poses;

namespace {

void BM_ModelIK(benchmark::State& state) {
  const auto& P = params();
  const auto& s = poses();
  dm::KinData kd;
  std::size_t k = 0;
  for (auto _ : state) {
    dm::Status st = dm::inverse_kinematics(P, s[k].p, kd);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(kd);
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_ModelIK);

void BM_ModelIKRates(benchmark::State& state) {
  const auto& P = params();
  const auto& s = poses();
  dm::KinData kd;
  std::size_t k = 0;
  for (auto _ : state) {
    dm::Status st = cycle_kinematics(P, s[k], kd);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(kd);
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_ModelIKRates);

void BM_ModelDynamics(benchmark::State& state) {
  const auto& P = params();
  const auto& s = poses();
  const auto red = static_cast<dm::Reduction>(state.range(0));
  const auto& kds = pose_kinematics();
  dm::Vec4 tau;
  std::size_t k = 0;
  for (auto _ : state) {
    const dm::MassModel m = dm::mass_model(P, red, 0.0, kds[k].p);
    dm::Status st = dm::inverse_dynamics(P, m, kds[k], s[k].phid, s[k].phidd, tau);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(tau);
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_ModelDynamics)->DenseRange(0, 3)->ArgName("level");

void BM_ModelCycle(benchmark::State& state) {
  const auto& P = params();
  const auto& s = poses();
  dm::KinData kd;
  dm::Vec4 tau;
  std::size_t k = 0;
  for (auto _ : state) {
    dm::Status st = cycle_kinematics(P, s[k], kd);
    if (st.ok()) {
      const dm::MassModel m = dm::mass_model(P, dm::Reduction::Full, 0.0, s[k].p);
      st = dm::inverse_dynamics(P, m, kd, s[k].phid, s[k].phidd, tau);
    }
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(tau);
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_ModelCycle);

void BM_ModelJointSpace(benchmark::State& state) {
  const auto& P = params();
  const auto& s = poses();
  const auto& kds = pose_kinematics();
  dm::Mat3 M;
  dm::Vec3 h;
  std::size_t k = 0;
  for (auto _ : state) {
    const dm::MassModel m = dm::mass_model(P, dm::Reduction::Full, 0.0, kds[k].p);
    dm::Status st = dm::joint_space_model(P, m, kds[k], M, h);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(M);
    benchmark::DoNotOptimize(h);
    k = (k + 1) % s.size();
  }
}
BENCHMARK(BM_ModelJointSpace);

}  // namespace
