// Cost of the MuJoCo route to the drive torques, for the same test-trajectory poses as
// bench_model.cpp (1000 samples of the 10 s trajectory, t = 0.01 k + 0.001 s):
//   BM_MujocoInverse          point-mass MJCF, level 0: state from the pose, mj_fwdPosition,
//                             mj_fwdVelocity, M qacc + bias, least squares for tau and the
//                             equality forces (sim/mujoco/inverse.hpp)
//   BM_MujocoInverseRigid     the same on the rigid-body MJCF (two rods per parallelogram,
//                             rigid shaft: 29 dofs)
//   BM_MujocoInverseFwdOnly   only the state and MuJoCo's two passes (no least squares)
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "bench_poses.hpp"
#include "delta/sim/mujoco/inverse.hpp"

namespace dm = delta::model;
namespace mj = delta::sim::mujoco;

namespace {

std::unique_ptr<mj::ConstrainedInverse> make_solver(mj::BodyModel kind, benchmark::State& state) {
  mj::ModelSpec spec;
  spec.kind = kind;
  std::string err;
  auto ci = mj::ConstrainedInverse::create(dm::default_params(), spec, err);
  if (!ci) state.SkipWithError(err.c_str());
  return ci;
}

void run_inverse(benchmark::State& state, mj::BodyModel kind) {
  auto ci = make_solver(kind, state);
  if (!ci) return;
  const auto& s = delta::bench::poses();
  std::size_t k = 0;
  dm::Vec3 tau;
  for (auto _ : state) {
    const mj::SolveStatus st = ci->solve(s[k], tau);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(tau);
    k = (k + 1 == s.size()) ? 0 : k + 1;
  }
}

void BM_MujocoInverse(benchmark::State& state) { run_inverse(state, mj::BodyModel::PointMass); }
void BM_MujocoInverseRigid(benchmark::State& state) { run_inverse(state, mj::BodyModel::Rigid); }

void BM_MujocoInverseFwdOnly(benchmark::State& state) {
  auto ci = make_solver(mj::BodyModel::PointMass, state);
  if (!ci) return;
  const auto& s = delta::bench::poses();
  std::size_t k = 0;
  for (auto _ : state) {
    const mj::SolveStatus st = ci->set_state(s[k]);
    benchmark::DoNotOptimize(st);
    k = (k + 1 == s.size()) ? 0 : k + 1;
  }
}

}  // namespace

BENCHMARK(BM_MujocoInverse);
BENCHMARK(BM_MujocoInverseRigid);
BENCHMARK(BM_MujocoInverseFwdOnly);
