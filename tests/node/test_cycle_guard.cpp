// The node's cycle under the guards of the rt layer: over more than 1000 cycles of
// motion (CSP with computed-torque feedforward, telemetry and the log queue attached),
// run_guarded() proves zero heap operations and zero system calls outside the allowed
// list. On the loopback bus the cycle needs no system call at all (empty list); the
// daemon's list, can_io_syscalls(), is what the SocketCAN transport and the periodic
// clock use. The simulated drives run inside the guarded code too (they make neither).
#include <gtest/gtest.h>

#include "delta/rt/alloc_guard.hpp"
#include "delta/rt/clock.hpp"
#include "delta/rt/syscall_guard.hpp"
#include "node_rig.hpp"

using namespace delta;
using namespace delta::node;
using namespace delta::node::test;

namespace {
const char* kYaml =
    "bus: {interface: vcan0, period_us: 4000}\n"
    "drives:\n"
    "  - {node_id: 1, gear_ratio: 10, heartbeat_ms: 20}\n"
    "  - {node_id: 2, gear_ratio: 10, heartbeat_ms: 20}\n"
    "  - {node_id: 3, gear_ratio: 10, heartbeat_ms: 20}\n"
    "  - {node_id: 4, gear_ratio: 10, heartbeat_ms: 20}\n"
    "control: {mode: csp_torque, start: {speed_max: 10}}\n"
    "pose_input: {source: test_trajectory, duration: 10.0}\n"
    "telemetry: {decimation: 1, capacity: 4096}\n";
}  // namespace

class NodeCycleGuard : public ::testing::TestWithParam<const char*> {};

// With control.payload_estimation off, report and adapt (the estimate runs in the cycle).
INSTANTIATE_TEST_SUITE_P(PayloadEstimation, NodeCycleGuard, ::testing::Values("off", "report", "adapt"));

TEST_P(NodeCycleGuard, NoAllocationNoSystemCallOver1000Cycles) {
  ASSERT_TRUE(rt::alloc_hooks_installed());
  std::string yaml = kYaml;
  yaml.replace(yaml.find("control: {mode: csp_torque,"), 27,
               std::string("control: {payload_estimation: ") + GetParam() + ", mode: csp_torque,");
  Rig r(yaml.c_str(), model::test_trajectory(0.0));
  rt::LogQueue log;
  TelemetryRing ring(4096);
  Node node(r.cfg, r.bus.port(0), &log, &ring);
  std::string err;
  ASSERT_TRUE(node.configure(err)) << err;
  r.node.reset();  // the rig's own node is not used
  auto step = [&] {
    node.cycle(r.t);
    r.set->poll(static_cast<std::int64_t>(r.t));
    r.t += r.period;
  };
  node.request(kRequestStart);
  for (int k = 0; k < 1500 && node.state() != control::SupervisorState::Running; ++k) step();
  ASSERT_EQ(node.state(), control::SupervisorState::Running);
  r.plant->hold(false);  // drives enabled: release the holding brake

  std::uint64_t cycles = 0;
  const rt::GuardedRun g = rt::run_guarded(std::span<const int>{}, [&] {
    for (int k = 0; k < 1200; ++k) {
      step();
      if (node.state() == control::SupervisorState::Running) ++cycles;
    }
  });
  ASSERT_TRUE(g.installed) << g.error;
  EXPECT_EQ(g.trapped, 0u) << g.describe();
  EXPECT_EQ(g.allocations, 0u);
  EXPECT_GE(cycles, 1000u) << "the robot kept moving";
  EXPECT_GE(ring.capacity(), 1024u);
  // The log queue got the state changes (from before the guard) and nothing was lost.
  EXPECT_GT(log.size(), 0u);
  NodeStatus st;
  node.read_status(st);
  EXPECT_EQ(st.events_dropped, 0u);
  EXPECT_GT(st.pose.usable, 1000u);
  if (std::string(GetParam()) != "off") {
    EXPECT_GT(node.controller().payload_estimator().updates(), 500u);
  }

  // The daemon's loop shape: the periodic clock (clock_nanosleep) around the cycle,
  // with the SocketCAN allow-list.
  rt::PeriodicClock clock(200'000);
  const rt::GuardedRun g2 = rt::run_guarded(rt::can_io_syscalls(), [&] {
    clock.start();
    for (int k = 0; k < 200; ++k) {
      (void)clock.wait_next();
      step();
      (void)clock.end_compute();
    }
  });
  ASSERT_TRUE(g2.installed) << g2.error;
  EXPECT_EQ(g2.trapped, 0u) << g2.describe();
  EXPECT_EQ(g2.allocations, 0u);
}

// The operator's commands, the payload ramp and the daemon's shutdown inside the guarded
// cycle: a payload change, a stop and a start taken through the command slot, then the
// shutdown and the quiesce (disable, SDO 0x1016:1 = 0, NMT pre-operational) to its end.
TEST(NodeCycleGuard, CommandsPayloadRampShutdownAndQuiesceAllocateNothing) {
  ASSERT_TRUE(rt::alloc_hooks_installed());
  Rig r(kYaml, model::test_trajectory(0.0));
  rt::LogQueue log;
  TelemetryRing ring(4096);
  Node node(r.cfg, r.bus.port(0), &log, &ring);
  std::string err;
  ASSERT_TRUE(node.configure(err)) << err;
  r.node.reset();
  auto step = [&] {
    node.cycle(r.t);
    r.set->poll(static_cast<std::int64_t>(r.t));
    r.t += r.period;
  };
  node.request(kRequestStart);
  for (int k = 0; k < 1500 && node.state() != control::SupervisorState::Running; ++k) step();
  ASSERT_EQ(node.state(), control::SupervisorState::Running);
  r.plant->hold(false);
  bool quiet = false;
  CommandResult stop{}, start{};
  const rt::GuardedRun g = rt::run_guarded(std::span<const int>{}, [&] {
    (void)node.set_payload(2.0);
    for (int k = 0; k < 50; ++k) step();
    const std::uint32_t t1 = node.post_command(OperatorCommand::Stop);
    step();
    (void)node.command_result(t1, stop);
    for (int k = 0; k < 100; ++k) step();
    const std::uint32_t t2 = node.post_command(OperatorCommand::Start);
    step();
    (void)node.command_result(t2, start);
    for (int k = 0; k < 50; ++k) step();
    node.begin_shutdown();
    node.request(kRequestShutdown);
    for (int k = 0; k < 500 && node.state() != control::SupervisorState::Idle; ++k) step();
    node.quiesce();
    for (int k = 0; k < 500 && !quiet; ++k) {
      step();
      quiet = node.master().quiesce_done();
    }
  });
  ASSERT_TRUE(g.installed) << g.error;
  EXPECT_EQ(g.trapped, 0u) << g.describe();
  EXPECT_EQ(g.allocations, 0u);
  EXPECT_EQ(stop.outcome, control::CommandOutcome::Stopping);
  EXPECT_EQ(start.outcome, control::CommandOutcome::Resuming);
  EXPECT_TRUE(quiet);
  EXPECT_EQ(node.controller().payload(), 2.0);
}
