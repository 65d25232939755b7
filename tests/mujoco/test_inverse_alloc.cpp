// ConstrainedInverse::solve allocates nothing once built (MuJoCo works on its mjData,
// the least squares on fixed-capacity Eigen matrices): usable per sample.
#include <gtest/gtest.h>

#include <string>

#include "delta/model/params.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/rt/alloc_guard.hpp"
#include "delta/sim/mujoco/inverse.hpp"

namespace dm = delta::model;
namespace mj = delta::sim::mujoco;

TEST(MujocoInverseAlloc, SolveDoesNotTouchTheHeap) {
  ASSERT_TRUE(delta::rt::alloc_hooks_installed());
  for (const auto kind : {mj::BodyModel::PointMass, mj::BodyModel::Rigid}) {
    mj::ModelSpec spec;
    spec.kind = kind;
    std::string err;
    auto ci = mj::ConstrainedInverse::create(dm::default_params(), spec, err);
    ASSERT_TRUE(ci) << err;
    dm::Vec3 tau;
    ASSERT_TRUE(ci->solve(dm::test_trajectory(0.0), tau).ok());
    delta::rt::NoAllocScope scope;
    int ok = 0;
    for (int k = 0; k < 200; ++k) ok += ci->solve(dm::test_trajectory(0.05 * k), tau).ok() ? 1 : 0;
    EXPECT_EQ(scope.allocations(), 0u);
    EXPECT_EQ(scope.frees(), 0u);
    EXPECT_EQ(ok, 200);
  }
}
