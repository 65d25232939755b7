// Controller::step allocates nothing: the global operator new of this binary counts
// every allocation while `counting` is set.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "control_rig.hpp"

namespace {
std::atomic<bool> counting{false};
std::atomic<std::size_t> allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace delta::control;
using namespace delta::control::test;

namespace {

constexpr double kDt = 1e-3;

struct Counted {
  Counted() {
    allocations = 0;
    counting = true;
  }
  ~Counted() { counting = false; }
};

}  // namespace

TEST(StepAllocation, CountingWorks) {
  std::size_t n = 0;
  {
    Counted c;
    std::vector<double> v(10, 1.0);  // one allocation the optimiser must keep
    volatile double sink = v[3];
    (void)sink;
    n = allocations;
  }
  EXPECT_GE(n, 1u);
}

TEST(StepAllocation, NoneInAnyModeOrPath) {
  for (ControlMode mode : {ControlMode::CspPosition, ControlMode::CspVelocity, ControlMode::CspTorque,
                           ControlMode::CstPd, ControlMode::CstComputedTorque}) {
   for (PayloadEstimation est : {PayloadEstimation::Off, PayloadEstimation::Report, PayloadEstimation::Adapt}) {
    for (int fed = 0; fed < 2; ++fed) {  // 0: file source, 1: bus input
      Rig r;
      r.cfg.mode = mode;
      r.cfg.period = kDt;
      r.cfg.payload_estimation.mode = est;
      r.make();
      const TestTrajectorySource src(kDt, 0.0, 3.0);
      if (fed == 0) r.c->set_pose_source(&src);
      PoseMessage m0;
      src.sample(0, m0);
      std::size_t n = 0;
      {
        Counted c;
        r.bring_up(joints_at(r.P, m0.sample));
        for (std::uint64_t j = 0; j < 2000; ++j) {
          if (fed == 1) r.send_pose(src, j);
          if (j == 1500) r.in.has_pose = false;  // a gap, then the stream stops
          if (j > 1600) r.in.has_pose = false;
          r.step();
          r.plant_follows();
          // a measured torque for the payload estimate (the model's own)
          for (std::size_t d = 0; d < kDrives; ++d) r.in.drives[d].torque = r.out.diag.target.tau_ff[static_cast<Eigen::Index>(d)];
          if (j == 1200) r.c->set_payload(0.5);
        }
        // faults and recovery
        r.in.drives[1].state = State::Fault;
        r.step();
        r.in.drives[1].state = State::OperationEnabled;
        r.in.cmd.reset = true;
        r.step();
        n = allocations;
      }
      EXPECT_EQ(n, 0u) << mode_name(mode) << (fed ? " bus" : " file") << " payload estimation "
                       << payload_estimation_name(est);
      EXPECT_EQ(r.out.state, SupervisorState::Idle);
      if (est != PayloadEstimation::Off) {
        EXPECT_GT(r.c->payload_estimator().updates(), 1000u);  // the estimate ran
      }
    }
   }
  }
}
