// delta-capture's checks for the fault scenarios (tests/vcan_faults/scenario.sh), on
// hand-written candump text against tests/vcan_can/can.yaml: the hold count (setpoints
// frozen after a pose stream fault) and a drive's own safe reaction by EMCY (the drives'
// quick stop when the master's heartbeat stops), each holding and failing.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "capture_test_util.hpp"

using namespace delta::capture;
using namespace delta::capture::test_util;

namespace {

// Node 1 boots (the others stay silent: a drive never enabled is safe), NMT start.
const std::string kBoot =
    "(100.000000) vcan0 000#8200\n"
    "(100.001000) vcan0 701#00\n"
    "(100.004000) vcan0 601#4076600000000000\n"
    "(100.005000) vcan0 581#43766000800C0000\n"  // rated torque 3200 mN m
    "(100.006000) vcan0 000#0100\n"
    "(100.007000) vcan0 701#05\n";

// One 4 ms cycle at t: SYNC, RPDO1 (controlword 0x000F, target position in counts),
// RPDO2 (velocity and torque offsets 0), TPDO1 (operation enabled, position).
std::string cycle(double t, std::int32_t counts, const char* cw = "0F00", const char* tpdo = "370000000000") {
  const auto u = static_cast<std::uint32_t>(counts);
  char b[320];
  std::snprintf(b, sizeof b,
                "(%.6f) vcan0 080#\n(%.6f) vcan0 201#%s%02X%02X%02X%02X\n(%.6f) vcan0 301#000000000000\n"
                "(%.6f) vcan0 181#%s\n",
                t, t + 1e-4, cw, u & 0xFFU, (u >> 8) & 0xFFU, (u >> 16) & 0xFFU, (u >> 24) & 0xFFU, t + 2e-4, t + 3e-4,
                tpdo);
  return b;
}

// 20 cycles from 100.010 s: the target moves 100 counts a cycle until cycle `last_move`
// (inclusive), then repeats; the hold count starts at cycle 8 (100.042 s, 0.042 s after
// the first frame).
std::string moving_then_held(int last_move) {
  std::string log = kBoot;
  for (int k = 0; k < 20; ++k) log += cycle(100.010 + 0.004 * k, 200000 + 100 * std::min(k, last_move));
  return log;
}

}  // namespace

TEST(CaptureHold, CountsTheCyclesToTheLastSetpointChange) {
  Expect x;
  x.hold_from_s = 0.041;  // just before the SYNC of cycle 8
  // the last change in cycle 11: SYNCs 8, 9, 10, 11 after the start -> 4 cycles
  Result r = run(moving_then_held(11), x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_EQ(r.hold_cycles, 4);
  // frozen before the start: nothing changed after it
  EXPECT_EQ(run(moving_then_held(5), x).hold_cycles, -1);
  // no start: not counted
  EXPECT_EQ(run(moving_then_held(11)).hold_cycles, -1);
  // from the SYNC of cycle 8 itself (100.042 s): it is the first counted
  x.hold_from_s = 0.042;
  EXPECT_EQ(run(moving_then_held(11), x).hold_cycles, 4);
  x.hold_from_s = 0.042001;
  EXPECT_EQ(run(moving_then_held(11), x).hold_cycles, 3);
}

TEST(CaptureHold, ExpectHoldWithinFailsOnSetpointsThatKeepChanging) {
  Expect x;
  x.hold_from_s = 0.041;
  x.hold_within = 6;
  EXPECT_TRUE(run(moving_then_held(11), x).violations.empty());
  // still moving in cycle 19: 12 cycles after the start
  Result r = run(moving_then_held(19), x);
  EXPECT_EQ(r.hold_cycles, 12);
  EXPECT_TRUE(has(r, "still changing 12 SYNC cycles"));
  // a controlword change counts as a change too (a disable 10 cycles in)
  std::string log = moving_then_held(9);
  log += cycle(100.090, 200900, "0600");
  r = run(log, x);
  EXPECT_EQ(r.hold_cycles, 13);
  EXPECT_TRUE(has(r, "expected held within 6"));
}

TEST(CaptureHold, RpdosFromTheHoldEndOnAreNotCounted) {
  Expect x;
  x.hold_from_s = 0.041;
  x.hold_within = 6;
  std::string log = moving_then_held(11);
  log += cycle(100.100, 200000, "0600");  // the node's shutdown after the test's end marker
  EXPECT_TRUE(has(run(log, x), "still changing"));
  x.hold_end_s = 0.095;
  Result r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_EQ(r.hold_cycles, 4);
}

// The master's heartbeat (0x77F) stops at 100.050 s; node 1 reports EMCY 0x8130 (heartbeat
// error) and quick-stops by itself, its TPDOs stop (pre-operational). The drives' consumer
// time in can.yaml is 250 ms: master loss at 100.300 s.
TEST(CaptureSafeOnEmcy, ADrivesOwnQuickStopAfterTheMastersLossIsSafe) {
  auto log_with = [](double emcy_t) {
    std::string log = kBoot;
    for (int k = 0; k < 2; ++k) {
      char b[64];
      std::snprintf(b, sizeof b, "(%.6f) vcan0 77F#05\n", 100.0 + 0.05 * k);
      log += b;
    }
    for (int k = 0; k < 10; ++k) log += cycle(100.060 + 0.004 * k, 200000);
    // no RPDOs any more (the node is gone); SYNCs and the drive's heartbeat go on
    for (int k = 0; k < 30; ++k) {
      char b[96];
      std::snprintf(b, sizeof b, "(%.6f) vcan0 080#\n(%.6f) vcan0 181#3700400D0300\n", 100.110 + 0.01 * k,
                    100.1101 + 0.01 * k);
      log += b;
    }
    char e[64];
    std::snprintf(e, sizeof e, "(%.6f) vcan0 081#3081110000000000\n", emcy_t);
    log += e;
    log += "(100.420000) vcan0 080#\n(100.430000) vcan0 080#\n";
    return log;
  };
  Expect x;
  x.stopped_after = parse_event("master-loss");
  x.emcy = {{1, 0x8130}};
  // without the EMCY as proof the drive's last TPDO shows it enabled: not safe
  Result r = run(log_with(100.305), x);
  EXPECT_TRUE(has(r, "not every drive reached a safe state"));
  x.safe_on_emcy = {0x8130};
  r = run(log_with(100.305), x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_NEAR(r.safe_t - r.event_t, 0.005, 1e-9);
  EXPECT_EQ(r.unsafe_frames, 0u);
  // the EMCY before the master's heartbeat was overdue: a violation, and no safe state
  r = run(log_with(100.200), x);
  EXPECT_TRUE(has(r, "before the stop event"));
  EXPECT_TRUE(has(r, "not every drive reached a safe state"));
  // another code is no proof
  x.safe_on_emcy = {0x8110};
  EXPECT_TRUE(has(run(log_with(100.305), x), "not every drive reached a safe state"));
}
