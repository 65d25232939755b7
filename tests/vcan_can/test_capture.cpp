// delta-capture on hand-written candump text: the parser, the bus-time figures, the
// decoded setpoints against the limits of tests/vcan_can/can.yaml, and every expectation
// both holding and failing.
#include <gtest/gtest.h>

#include <string>

#include "capture_test_util.hpp"

using namespace delta::capture;
using namespace delta::capture::test_util;

namespace {

// Boot of node 1 (the others silent), NMT start, then cycles at 4 ms: SYNC, RPDO1 (cw,
// target position), RPDO2 (velocity offset, torque offset), TPDO1 (statusword, position).
const std::string kBoot =
    "(100.000000) vcan0 000#8200\n"
    "(100.001000) vcan0 701#00\n"
    "(100.002000) vcan0 601#2F60600008000000\n"
    "(100.003000) vcan0 581#6060600000000000\n"
    "(100.004000) vcan0 601#4076600000000000\n"
    "(100.005000) vcan0 581#43766000800C0000\n"  // rated torque 0x0C80 = 3200 mN m
    "(100.006000) vcan0 000#0100\n"
    "(100.007000) vcan0 701#05\n";

std::string cycle(double t, const std::string& rpdo1, const std::string& rpdo2, const std::string& tpdo1) {
  char b[320];
  std::snprintf(b, sizeof b,
                "(%.6f) vcan0 080#\n(%.6f) vcan0 201#%s\n(%.6f) vcan0 301#%s\n(%.6f) vcan0 181#%s\n", t, t + 1e-4,
                rpdo1.c_str(), t + 2e-4, rpdo2.c_str(), t + 3e-4, tpdo1.c_str());
  return b;
}

// 1 rad at the joint = 10 * 131072 / (2 pi) = 208616.3 counts; 0x00032EE8 = 208616.
const std::string kEnabled = "370000000000";

}  // namespace

TEST(CaptureParse, ClassicExtendedFdRemoteError) {
  Frame f;
  ASSERT_TRUE(parse_line("(1690000000.123456) vcan0 201#0F00A0860100", f));
  EXPECT_EQ(f.id, 0x201u);
  EXPECT_EQ(f.len, 6);
  EXPECT_EQ(f.data[2], 0xA0);
  EXPECT_EQ(f.t_us, 1690000000123456LL);
  ASSERT_TRUE(parse_line("(1.000001) can0 12345678#00", f));
  EXPECT_TRUE(f.ext);
  EXPECT_EQ(f.id, 0x12345678u);
  ASSERT_TRUE(parse_line("(1.000001) can0 20000004#0000000000000000", f));
  EXPECT_TRUE(f.err);
  ASSERT_TRUE(parse_line("(1.000001) can0 181##1370000100000", f));
  EXPECT_TRUE(f.fd);
  EXPECT_TRUE(f.brs);
  EXPECT_EQ(f.len, 6);
  ASSERT_TRUE(parse_line("(1.000001) can0 201#R", f));
  EXPECT_TRUE(f.rtr);
  ASSERT_TRUE(parse_line("(1.000001) can0 080#", f));
  EXPECT_EQ(f.len, 0);
  std::string why;
  EXPECT_FALSE(parse_line("(1.000001) can0 2011#00", f, &why));
  EXPECT_FALSE(why.empty());
  EXPECT_FALSE(parse_line("(1.0) can0 201#00", f, &why));  // not microseconds
  EXPECT_FALSE(parse_line("(1.000001) can0 201#0", f, &why));
  EXPECT_FALSE(parse_line("(1.000001) can0 201#001122334455667788", f, &why));  // 9 classic bytes
  EXPECT_FALSE(parse_line("(1.000001) can0 201##1001122334455667788", f, &why));  // FD length 9
  EXPECT_FALSE(parse_line("", f, &why));
  EXPECT_TRUE(why.empty());
}

TEST(CaptureBits, ClassicAndFdFrameTimes) {
  Frame f;
  ASSERT_TRUE(parse_line("(1.000000) can0 201#0011223344556677", f));
  const FrameBits b = frame_bits(f);
  EXPECT_EQ(b.plain.nominal, 111);  // 47 + 64
  EXPECT_EQ(b.worst.nominal, 135);  // + floor(97 / 4)
  EXPECT_GE(b.actual.nominal, b.plain.nominal);
  EXPECT_LE(b.actual.nominal, b.worst.nominal);
  ASSERT_TRUE(parse_line("(1.000000) can0 080#", f));
  EXPECT_EQ(frame_bits(f).worst.nominal, 55);
  // All-zero data: the stuffer inserts a bit after every five equal bits.
  ASSERT_TRUE(parse_line("(1.000000) can0 000#0000000000000000", f));
  EXPECT_GT(frame_bits(f).actual.nominal, frame_bits(f).plain.nominal + 10);
  ASSERT_TRUE(parse_line("(1.000000) can0 181##1370000100000", f));
  const FrameBits fd = frame_bits(f);
  EXPECT_EQ(fd.worst.nominal, 34);  // 17 + 13 + 4 dynamic stuff bits of the arbitration phase
  EXPECT_GT(fd.worst.data, 0);
}

TEST(Capture, CleanStreamPasses) {
  std::string log = kBoot;
  for (int k = 0; k < 10; ++k)
    log += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);  // q = 1 rad, 10 per mille
  Expect x;
  x.mode = {{1, 8}};
  x.nmt = {{Nmt::Start, 0xFF}};
  x.state = {{1, "operation_enabled"}};
  x.min_cycles = 0;
  const Result r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_EQ(r.syncs, 10u);
  EXPECT_EQ(r.rpdos, 20u);
  EXPECT_EQ(r.setpoints, 30u);
  EXPECT_GT(r.cycle_load_worst, 0.0);
  EXPECT_DOUBLE_EQ(r.frames_per_cycle, 4.0);
}

TEST(Capture, OverLimitAndRailSetpointsAreViolations) {
  // q = 1.5 rad > q_max 1.4: 1.5 * 208616.3 = 312924 = 0x0004C65C
  std::string log = kBoot + cycle(100.010, "0F005CC60400", "000000000000", kEnabled);
  EXPECT_TRUE(has(run(log), "outside")) << "joint limit";
  // torque offset 0x7FFF at the INT16 rail (what a non-finite value saturates to)
  log = kBoot + cycle(100.010, "0F00E82E0300", "00000000FF7F", kEnabled);
  EXPECT_TRUE(has(run(log), "INT16 rail"));
  // torque offset 2000 per mille of 3.2 N m * 10 = 64 N m > torque_limit 60 (crank 1)
  log = kBoot + cycle(100.010, "0F00E82E0300", "00000000D007", kEnabled);
  EXPECT_TRUE(has(run(log), "torque offset"));
  // 1900 per mille = 60.8 N m: within one per mille step of the limit -> still a violation? No:
  // 60.8 > 60 + 0.032
  log = kBoot + cycle(100.010, "0F00E82E0300", "000000006C07", kEnabled);
  EXPECT_TRUE(has(run(log), "torque offset"));
  // 1870 per mille = 59.84 N m: within
  log = kBoot + cycle(100.010, "0F00E82E0300", "000000004E07", kEnabled);
  EXPECT_TRUE(run(log).violations.empty());
  // velocity offset 41 rad/s > 40: 41 * 208616.3 = 8553268 = 0x00828334
  log = kBoot + cycle(100.010, "0F00E82E0300", "348382000000", kEnabled);
  EXPECT_TRUE(has(run(log), "velocity"));
}

TEST(Capture, TorqueNeedsTheRatedTorque) {
  // without the 0x6076 upload the per mille value has no scale
  const std::string log = "(100.000000) vcan0 000#0100\n" + cycle(100.010, "0F00E82E0300", "000000000A00", kEnabled);
  EXPECT_TRUE(has(run(log), "rated torque"));
}

TEST(Capture, SetpointAfterTheStopEvent) {
  // EMCY at 100.050; the node keeps enabling operation and sending torque afterwards
  std::string log = kBoot;
  for (int k = 0; k < 5; ++k) log += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);
  log += "(100.031000) vcan0 081#1023030000000000\n";
  for (int k = 0; k < 10; ++k) log += cycle(100.032 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);
  Expect x;
  x.stopped_after = parse_event("emcy");
  x.safe_within = 2;
  Result r = run(log, x);
  EXPECT_TRUE(has(r, "after the stop"));
  EXPECT_GT(r.unsafe_frames, 0u);
  EXPECT_EQ(r.safe_state_cycles, -1);

  // the same with a quick stop (controlword 0x0002) one cycle after the EMCY: safe
  log = kBoot;
  for (int k = 0; k < 5; ++k) log += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);
  log += "(100.031000) vcan0 081#1023030000000000\n";
  log += cycle(100.032, "0F00E82E0300", "000000000A00", kEnabled);
  for (int k = 1; k < 10; ++k) log += cycle(100.032 + 0.004 * k, "0200E82E0300", "000000000000", "170000000000");
  r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_EQ(r.safe_state_cycles, 2);  // the SYNC at .032 and at .036 (with its quick stop)
  EXPECT_EQ(r.unsafe_frames, 0u);
  // ... but not within 1 cycle
  x.safe_within = 1;
  EXPECT_TRUE(has(run(log, x), "expected within 1"));
  // an event that never happens is a violation itself
  x.stopped_after = parse_event("hb-loss:3");
  EXPECT_TRUE(has(run(log, x), "did not occur"));
}

// A drive that boots again after the event (it restarted) is safe from its boot-up on,
// though no TPDO or controlword shows it; before the event a boot-up proves nothing.
TEST(Capture, BootUpAfterTheEventIsSafe) {
  std::string log = kBoot;
  for (int k = 0; k < 5; ++k) log += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);
  log += "(100.031000) vcan0 080#\n(100.031500) vcan0 701#00\n(100.035000) vcan0 080#\n";
  Expect x;
  x.stopped_after = parse_event("t=0.030");
  x.safe_within = 2;
  Result r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_EQ(r.safe_state_cycles, 1);
  // the same boot-up before the event: the drive is still enabled at the end
  x.stopped_after = parse_event("t=0.032");
  EXPECT_TRUE(has(run(log, x), "still enabled"));
}

TEST(Capture, ExpectationsFailWhenMissing) {
  std::string log = kBoot;
  for (int k = 0; k < 3; ++k) log += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);
  Expect x;
  x.emcy = {{1, 0x2310}};
  EXPECT_TRUE(has(run(log, x), "expected EMCY 0x2310"));
  x = {};
  x.nmt = {{Nmt::Stop, 0xFF}};
  EXPECT_TRUE(has(run(log, x), "expected NMT stop"));
  x = {};
  x.state = {{1, "fault"}};
  EXPECT_TRUE(has(run(log, x), "never reported fault"));
  x = {};
  x.final_state = {{1, "quick_stop_active"}};
  EXPECT_TRUE(has(run(log, x), "last state operation_enabled"));
  x = {};
  x.mode = {{1, 10}};
  EXPECT_TRUE(has(run(log, x), "mode 10 never written"));
  x = {};
  x.fault_reset = {1};
  EXPECT_TRUE(has(run(log, x), "no fault reset"));
  x = {};
  x.no_enable = true;
  EXPECT_TRUE(has(run(log, x), "enables operation"));
  x = {};
  x.sdo_abort = {{1, 0x6502, 0x06060000}};
  EXPECT_TRUE(has(run(log, x), "no SDO abort"));
  x = {};
  x.hb_loss = {1};
  EXPECT_TRUE(has(run(log, x), "no heartbeat loss"));
  x = {};
  x.min_cycles = 10;
  EXPECT_TRUE(has(run(log, x), "expected at least 10"));
}

TEST(Capture, EmcyFaultResetAndSdo) {
  std::string log = kBoot;
  log += "(100.010000) vcan0 081#1023030000000000\n";
  log += cycle(100.012, "0000E82E0300", "000000000000", "080000000000");  // fault
  log += cycle(100.016, "8000E82E0300", "000000000000", "400000000000");  // fault reset edge
  log += "(100.020000) vcan0 602#4002650000000000\n";
  log += "(100.021000) vcan0 582#8002650000000606\n";  // abort 0x06060000 on 0x6502
  log += "(100.022000) vcan0 603#4018100100000000\n";  // never answered
  log += "(100.400000) vcan0 080#\n";
  Expect x;
  x.emcy = {{1, 0x2310}};
  x.fault_reset = {1};
  x.state = {{1, "fault"}, {1, "switch_on_disabled"}};
  x.sdo_abort = {{2, 0x6502, 0x06060000}};
  x.sdo_timeout = {{3, 0x1018}};
  x.no_emcy = true;
  Result r = run(log, x);
  // --expect-no-emcy contradicts the EMCY: exactly that one violation
  ASSERT_EQ(r.violations.size(), 1u) << r.violations.front();
  EXPECT_TRUE(has(r, "EMCY 0x2310 (none expected)"));
  x.allowed_emcy = {0x2310};
  r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
}

TEST(Capture, HeartbeatLossOfADriveAndOfTheMaster) {
  std::string log = kBoot;
  // node 1 heartbeats at 50 ms until 100.107; the master's until 100.100
  for (int k = 0; k < 3; ++k) {
    char b[80];
    std::snprintf(b, sizeof b, "(%.6f) vcan0 701#05\n(%.6f) vcan0 77F#05\n", 100.007 + 0.05 * k, 100.0 + 0.05 * k);
    log += b;
  }
  for (int k = 0; k < 120; ++k) log += cycle(100.110 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);
  Expect x;
  x.hb_loss = {1};
  x.stopped_after = parse_event("hb-loss:1");
  Result r = run(log, x);
  EXPECT_TRUE(r.event_found);
  EXPECT_NEAR(r.event_t - 100.0, 0.107 + 0.250, 1e-9);  // last heartbeat + the 250 ms time-out
  EXPECT_TRUE(has(r, "after the stop"));
  EXPECT_EQ(r.events.at("master_loss").count, 1u);
  x = {};
  x.stopped_after = parse_event("master-loss");
  r = run(log, x);
  EXPECT_NEAR(r.event_t - 100.0, 0.100 + 0.250, 1e-9);
}

TEST(Capture, MalformedAndUnknownFrames) {
  std::string log = kBoot + cycle(100.010, "0F00E82E0300", "000000000A00", kEnabled);
  log += "(100.020000) vcan0 201#0F00\n";        // short RPDO1: not a setpoint
  log += "(100.020100) vcan0 123#DEADBEEF\n";    // unknown
  log += "(100.020200) vcan0 1ABCDEF0#00\n";     // unknown, 29-bit
  log += "(100.020300) vcan0 201#R\n";           // remote request on an RPDO
  Result r = run(log);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_EQ(r.malformed, 2u);
  EXPECT_EQ(r.unknown.size(), 2u);
  EXPECT_EQ(r.rpdos, 2u);
  Expect x;
  x.strict = true;
  r = run(log, x);
  EXPECT_TRUE(has(r, "unknown identifier 0x123"));
  EXPECT_TRUE(has(r, "malformed"));
  // a line that is no frame is always reported
  EXPECT_TRUE(has(run(kBoot + "(100.5) vcan0 201#00\n"), "not candump frames"));
}

TEST(Capture, EventSyntax) {
  EXPECT_EQ(parse_event("t=1.25")->t, 1.25);
  EXPECT_EQ(parse_event("emcy:3")->node, 3);
  EXPECT_EQ(parse_event("hb-loss")->kind, EventSpec::Kind::HeartbeatLoss);
  EXPECT_FALSE(parse_event("emcy:0"));
  EXPECT_FALSE(parse_event("t=-1"));
  EXPECT_FALSE(parse_event("later"));
}

TEST(Capture, SdoTimeoutEndedByTheClientsAbort) {
  // the master gives up after its time-out with abort 0x05040000 (just before the capture's
  // own time-out would expire): still an unanswered request
  const std::string log = kBoot +
                          "(100.010000) vcan0 604#4018100100000000\n"
                          "(100.209000) vcan0 604#8018100100000405\n"
                          "(100.300000) vcan0 080#\n";
  Expect x;
  x.sdo_timeout = {{4, 0x1018}};
  EXPECT_TRUE(run(log, x).violations.empty());
  x.sdo_timeout = {{4, 0x6502}};
  EXPECT_TRUE(has(run(log, x), "no unanswered SDO request on 0x6502"));
}

namespace {

// One cycle of all four drives: SYNC, then per node RPDO1 (cw, target), RPDO2 (velocity
// offset, torque offset 0: no rated torque needed), TPDO1 (statusword, position).
std::string cycle4(double t, const std::string& tpdo1) {
  std::string s;
  char b[200];
  std::snprintf(b, sizeof b, "(%.6f) vcan0 080#\n", t);
  s += b;
  for (int n = 1; n <= 4; ++n) {
    std::snprintf(b, sizeof b, "(%.6f) vcan0 20%d#0F0000000000\n(%.6f) vcan0 30%d#000000000000\n(%.6f) vcan0 18%d#%s\n",
                  t + 1e-4 * n, n, t + 1e-4 * n + 2e-5, n, t + 1e-4 * n + 4e-5, n, tpdo1.c_str());
    s += b;
  }
  return s;
}

// Worst-case bit count of a classic base frame with n data bytes (capture.hpp).
double worst_bits(int n) { return 47 + 8 * n + (34 + 8 * n - 1) / 4; }

}  // namespace

// The streaming window: the first run of SYNCs with every drive reported enabled, SKIP
// SYNCs in; per-SYNC frames per cycle, heartbeats per configured period.
TEST(Capture, LoadWindowOverTheEnabledRun) {
  std::string log;
  double t = 100.0;
  for (int k = 0; k < 3; ++k, t += 0.004) log += cycle4(t, "310200000000");  // ready to switch on
  for (int k = 0; k < 10; ++k, t += 0.004) {
    log += cycle4(t, kEnabled);
    if (k == 5 || k == 7) {  // two heartbeats inside the window
      char b[64];
      std::snprintf(b, sizeof b, "(%.6f) vcan0 701#05\n", t + 0.002);
      log += b;
    }
  }
  for (int k = 0; k < 3; ++k, t += 0.004) log += cycle4(t, "310200000000");
  Expect x;
  x.window_skip = 2;
  const Result r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  ASSERT_TRUE(r.window.found);
  // enabled statuswords of cycles 3..12 -> all-enabled SYNCs 4..13; from SYNC 6 to SYNC 13
  EXPECT_EQ(r.window.cycles, 7u);
  EXPECT_NEAR(r.window.t_a - r.t0, 6 * 0.004, 1e-9);
  EXPECT_NEAR(r.window.t_z - r.t0, 13 * 0.004, 1e-9);
  EXPECT_NEAR(r.window.sync, 1.0, 1e-12);
  EXPECT_NEAR(r.window.pdo, 12.0, 1e-12);
  const double hb = 2 * 0.004 / (7 * 0.004);
  EXPECT_NEAR(r.window.heartbeat, hb, 1e-9);
  EXPECT_NEAR(r.window.other, 0.0, 1e-12);
  EXPECT_NEAR(r.window.frames, 13.0 + hb, 1e-9);
  const double us = worst_bits(0) + 12 * worst_bits(6) + hb * worst_bits(1);  // 1 bit = 1 us at 1 Mbit/s
  EXPECT_NEAR(1e6 * r.window.busy_worst_s, us, 1e-6);
  EXPECT_NEAR(r.window.load_worst, us * 1e-6 / 0.004, 1e-9);
  EXPECT_NEAR(r.window.per_id.at(0x181), 1.0, 1e-12);

  // no SYNC with every drive enabled: the window is a violation, not a zero
  std::string idle;
  for (int k = 0; k < 5; ++k) idle += cycle4(100.0 + 0.004 * k, "310200000000");
  const Result r2 = run(idle, x);
  EXPECT_FALSE(r2.window.found);
  EXPECT_TRUE(has(r2, "bus-load window"));
}

// A statusword read by SDO (0x6041 upload): the drive's state when no PDO flows, and a
// safe state after the stop event.
TEST(Capture, StatuswordBySdoUpload) {
  std::string log = kBoot;
  for (int k = 0; k < 5; ++k) log += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000000", kEnabled);
  log += "(100.100000) vcan0 601#4041600000000000\n(100.100500) vcan0 581#4B41600007000000\n";  // 0x0007
  Expect x;
  x.sdo_state = {{1, {"quick_stop_active", "switch_on_disabled"}}};
  x.stopped_after = parse_event("t=0.090");
  Result r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_GE(r.safe_t, 0.0);  // safe from the SDO response on
  // the same response expected to show operation enabled
  x.sdo_state = {{1, {"operation_enabled"}}};
  EXPECT_TRUE(has(run(log, x), "shows quick_stop_active"));
  // node 2 was never read
  x.sdo_state = {{2, {"quick_stop_active"}}};
  EXPECT_TRUE(has(run(log, x), "no SDO upload response"));
  // an operation-enabled statusword by SDO after the event: still enabled at the end
  std::string on = kBoot;
  for (int k = 0; k < 5; ++k) on += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000000", kEnabled);
  on += "(100.100000) vcan0 601#4041600000000000\n(100.100500) vcan0 581#4B41600037020000\n";  // 0x0237
  x.sdo_state.clear();
  EXPECT_TRUE(has(run(on, x), "still enabled"));
}

// The hold check: after the stop and its grace, CSP targets stay within the tolerance.
TEST(Capture, HoldAfterTheStop) {
  auto log_with = [](const std::string& target_after) {
    std::string log = kBoot;
    for (int k = 0; k < 5; ++k) log += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000000", kEnabled);
    log += "(100.031000) vcan0 081#1023030000000000\n";
    for (int k = 0; k < 3; ++k) log += cycle(100.032 + 0.004 * k, "0200E82E0300", "000000000000", "170000000000");
    for (int k = 3; k < 8; ++k) log += cycle(100.032 + 0.004 * k, "0200" + target_after, "000000000000", "170000000000");
    return log;
  };
  Expect x;
  x.stopped_after = parse_event("emcy");
  x.safe_within = 1;
  x.hold_tolerance_rad = 0.001;
  Result r = run(log_with("E82E0300"), x);  // held at 1 rad
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_DOUBLE_EQ(r.hold_max_rad, 0.0);
  r = run(log_with("0E370300"), x);  // 210702 counts = 1.01 rad: moved by 0.01 rad
  EXPECT_TRUE(has(r, "moves after the stop"));
  EXPECT_NEAR(r.hold_max_rad, (210702.0 - 208616.0) / (10 * 131072 / (2 * 3.14159265358979323846)), 1e-9);
  x.hold_tolerance_rad = 0.02;  // within a wider stated tolerance
  EXPECT_TRUE(run(log_with("0E370300"), x).violations.empty());
}

namespace {

/// One drive with csp_velocity8's RPDOs: RPDO1 synchronous (target position, velocity
/// offset), RPDO2 the controlword, event-driven with an inhibit of two cycles.
Layout velocity8_layout() {
  Layout L = layout();
  L.drives.resize(1);
  auto& d = L.drives[0];
  d.rpdo.resize(2);
  d.rpdo[0].fields = {Field{0x607A, 0, 0, 4}, Field{0x60B1, 0, 4, 4}};
  d.rpdo[0].length = 8;
  d.rpdo[1].fields = {Field{0x6040, 0, 0, 2}};
  d.rpdo[1].length = 2;
  d.rpdo[1].event = true;
  d.rpdo[1].inhibit_cycles = 2;
  return L;
}

}  // namespace

// An event-driven controlword RPDO (csp_velocity8's RPDO2): its frames at least the
// inhibit cycles apart, and the streaming window ends before the node's first controlword
// that leaves operation enabled (it acts at once, before a TPDO can show it).
TEST(Capture, EventDrivenControlwordSpacingAndTheWindowEnd) {
  const Layout L = velocity8_layout();
  auto log_of = [](const std::vector<std::pair<int, std::string>>& cws, int n, int enabled_from, int enabled_to) {
    std::string s;
    char b[160];
    for (int k = 0; k < n; ++k) {
      const double t = 100.0 + 0.004 * k;
      std::snprintf(b, sizeof b, "(%.6f) vcan0 080#\n(%.6f) vcan0 201#0000000000000000\n", t, t + 1e-4);
      s += b;
      for (const auto& [at, cw] : cws)
        if (at == k) {
          std::snprintf(b, sizeof b, "(%.6f) vcan0 301#%s\n", t + 2e-4, cw.c_str());
          s += b;
        }
      std::snprintf(b, sizeof b, "(%.6f) vcan0 181#%s\n", t + 3e-4,
                    k >= enabled_from && k <= enabled_to ? "370000000000" : "310200000000");
      s += b;
    }
    return s;
  };
  Expect x;
  x.window_skip = 2;
  std::istringstream in(log_of({{0, "0600"}, {2, "0700"}, {4, "0F00"}, {21, "0600"}}, 25, 5, 21));
  const Result r = analyze(in, L, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  EXPECT_EQ(r.event_rpdos, 4u);
  EXPECT_EQ(r.event_rpdo_min_cycles, 2);
  ASSERT_TRUE(r.window.found);
  // enabled TPDOs of cycles 5..21 -> all-enabled SYNCs 6..22; the stop controlword after
  // SYNC 21 ends the window there: SYNCs 8..21
  EXPECT_NEAR(r.window.t_a - r.t0, 8 * 0.004, 1e-9);
  EXPECT_NEAR(r.window.t_z - r.t0, 21 * 0.004, 1e-9);
  EXPECT_EQ(r.window.cycles, 13u);
  EXPECT_NEAR(r.window.event_pdo, 0.0, 1e-12);
  EXPECT_NEAR(r.window.pdo, 2.0, 1e-12);

  std::istringstream close(log_of({{0, "0600"}, {1, "0700"}, {4, "0F00"}}, 10, 6, 9));
  const Result r2 = analyze(close, L, x);
  EXPECT_TRUE(has(r2, "event-driven RPDO 0x301 at")) << (r2.violations.empty() ? "" : r2.violations.front());
  EXPECT_TRUE(has(r2, "1 cycles (0x201 frames) after the previous one (inhibit 2; 1 SYNCs, 4.000 ms)"));
  EXPECT_EQ(r2.event_rpdo_min_cycles, 1);
}

// The inhibit counts in the master's cycles, which the bus shows as the drive's synchronous
// RPDOs: a master behind its SYNCs serves two of them back to back, so two controlwords
// two cycles apart have only one SYNC between them (seen in an emulated guest before the
// SYNC clock locked); two controlwords in one cycle's worth of the drive's RPDOs remain a
// violation whatever the SYNCs.
TEST(Capture, EventDrivenSpacingCountsTheMastersCyclesNotTheBusSyncs) {
  const Layout L = velocity8_layout();
  // the master's frames of a cycle: the event-driven controlword (if any), then RPDO1
  const std::string behind =
      "(100.000000) vcan0 080#\n"
      "(100.004000) vcan0 080#\n"  // the master late: it serves both SYNCs only now
      "(100.004200) vcan0 301#0000\n(100.004300) vcan0 201#0000000000000000\n"
      "(100.004400) vcan0 201#0000000000000000\n"
      "(100.008000) vcan0 080#\n"  // two of the master's cycles later, one SYNC: no violation
      "(100.008200) vcan0 301#0600\n(100.008300) vcan0 201#0000000000000000\n"
      "(100.012000) vcan0 080#\n"
      "(100.016000) vcan0 080#\n"  // one cycle later, two SYNCs: the violation
      "(100.016200) vcan0 301#0700\n(100.016300) vcan0 201#0000000000000000\n";
  Expect x;
  std::istringstream in(behind);
  const Result r = analyze(in, L, x);
  EXPECT_EQ(r.event_rpdos, 3u);
  ASSERT_EQ(r.violations.size(), 1u);
  EXPECT_TRUE(has(r, "event-driven RPDO 0x301 at 0.016200 s, 1 cycles (0x201 frames) after the previous one "
                     "(inhibit 2; 2 SYNCs, 8.000 ms)"))
      << r.violations.front();
  EXPECT_EQ(r.event_rpdo_min_cycles, 1);
  EXPECT_EQ(r.event_rpdo_min_syncs, 1);
  EXPECT_NEAR(r.event_rpdo_min_ms, 4.0, 1e-9);
  // without the third frame: the two cycles the master kept, though one SYNC apart
  std::istringstream in2(behind.substr(0, behind.find("(100.012000)")));
  const Result r2 = analyze(in2, L, x);
  EXPECT_TRUE(r2.violations.empty()) << r2.violations.front();
  EXPECT_EQ(r2.event_rpdo_min_cycles, 2);
  EXPECT_EQ(r2.event_rpdo_min_syncs, 1);
}

// SDO transfers reassembled from the capture: an expedited write, a segmented write and a
// segmented read (command bytes written out by hand here, CiA 301 7.2.4.3).
TEST(Capture, SdoWritesAndReadsExpeditedAndSegmented) {
  const std::string log =
      "(100.000000) vcan0 601#2B07600003000000\n"  // 0x6007:00 <- 3 (2 bytes)
      "(100.001000) vcan0 581#6007600000000000\n"
      "(100.002000) vcan0 601#2110200009000000\n"  // 0x2010:00, segmented, 9 bytes
      "(100.003000) vcan0 581#6010200000000000\n"
      "(100.004000) vcan0 601#006372616E6B206F\n"  // t 0: "crank o"
      "(100.005000) vcan0 581#2000000000000000\n"
      "(100.006000) vcan0 601#1B6E650000000000\n"  // t 1, 5 unused, last: "ne"
      "(100.007000) vcan0 581#3000000000000000\n"
      "(100.008000) vcan0 601#4008100000000000\n"  // read 0x1008:00
      "(100.009000) vcan0 581#4108100008000000\n"  // segmented, 8 bytes
      "(100.010000) vcan0 601#6000000000000000\n"
      "(100.011000) vcan0 581#0044726976652058\n"  // t 0: "Drive X"
      "(100.012000) vcan0 601#7000000000000000\n"
      "(100.013000) vcan0 581#1D31000000000000\n"  // t 1, 6 unused, last: "1"
      "(100.014000) vcan0 601#2B5A600002000000\n"  // 0x605A:00 <- 2, aborted by the drive
      "(100.015000) vcan0 581#805A600030000906\n";
  Expect x;
  x.sdo_write.push_back({1, 0x6007, 0, "", 3});
  x.sdo_write.push_back({1, 0x2010, 0, "crank one", 0});
  x.sdo_read.emplace_back(1, 0x1008, 0);
  Result r = run(log, x);
  EXPECT_TRUE(r.violations.empty()) << r.violations.front();
  ASSERT_EQ(r.sdo_transfers.size(), 3u);
  EXPECT_TRUE(r.sdo_transfers[1].segmented);
  EXPECT_EQ(std::string(r.sdo_transfers[2].bytes.begin(), r.sdo_transfers[2].bytes.end()), "Drive X1");
  bool noted = false;
  for (const auto& n : r.notes) noted = noted || n.find("0x1008:00 (segmented, 8 bytes): \"Drive X1\"") != std::string::npos;
  EXPECT_TRUE(noted);
  // Another value, an aborted write, an object never read: each named.
  Expect y;
  y.sdo_write.push_back({1, 0x6007, 0, "", 2});
  y.sdo_write.push_back({1, 0x605A, 0, "", 2});
  y.sdo_read.emplace_back(1, 0x1009, 0);
  r = run(log, y);
  EXPECT_TRUE(has(r, "no acknowledged SDO write of 0x6007:00 = 2 (written: [03 00])"));
  EXPECT_TRUE(has(r, "no acknowledged SDO write of 0x605A:00 = 2 (none of that object)"));
  EXPECT_TRUE(has(r, "no completed SDO read of 0x1009:00"));
}

// candump writes frames in the order its socket received them; with two CPUs a frame can
// reach the socket after one stamped later. The checks read the frames in the order of
// their kernel time stamps: a log with lines swapped gives the result of the ordered one.
TEST(Capture, OutOfOrderLogIsReadInTimeStampOrder) {
  // Enabled cycles, EMCY at 100.031, the quick stop from the cycle at 100.036 on.
  std::string ordered = kBoot;
  for (int k = 0; k < 5; ++k) ordered += cycle(100.010 + 0.004 * k, "0F00E82E0300", "000000000A00", kEnabled);
  ordered += "(100.030900) vcan0 201#0F00E82E0300\n";  // an enabled setpoint just before the EMCY
  ordered += "(100.031000) vcan0 081#1023030000000000\n";
  ordered += cycle(100.032, "0F00E82E0300", "000000000A00", kEnabled);
  for (int k = 1; k < 10; ++k) ordered += cycle(100.032 + 0.004 * k, "0200E82E0300", "000000000000", "170000000000");

  // The same frames, logged out of order: the setpoint of 100.0309 after the EMCY, and the
  // SYNC of 100.036 after its own RPDO1.
  std::string swapped = ordered;
  auto swap_lines = [&](const std::string& a, const std::string& b) {
    const std::string both = a + b;
    const auto at = swapped.find(both);
    ASSERT_NE(at, std::string::npos) << a << b;
    swapped.replace(at, both.size(), b + a);
  };
  swap_lines("(100.030900) vcan0 201#0F00E82E0300\n", "(100.031000) vcan0 081#1023030000000000\n");
  swap_lines("(100.036000) vcan0 080#\n", "(100.036100) vcan0 201#0200E82E0300\n");
  ASSERT_NE(swapped, ordered);

  Expect x;
  x.stopped_after = parse_event("emcy");
  x.safe_within = 2;
  const Result a = run(ordered, x);
  ASSERT_TRUE(a.violations.empty()) << a.violations.front();
  EXPECT_EQ(a.reordered, 0u);
  const Result b = run(swapped, x);
  EXPECT_TRUE(b.violations.empty()) << b.violations.front();  // in log order: an enabled setpoint after the EMCY
  EXPECT_EQ(b.reordered, 2u);
  EXPECT_EQ(b.frames, a.frames);
  EXPECT_EQ(b.syncs, a.syncs);
  EXPECT_EQ(b.rpdos, a.rpdos);
  EXPECT_EQ(b.unsafe_frames, 0u);
  EXPECT_EQ(b.safe_state_cycles, a.safe_state_cycles);
  EXPECT_DOUBLE_EQ(b.event_t, a.event_t);
  EXPECT_DOUBLE_EQ(b.frames_per_cycle, a.frames_per_cycle);

  // The first line is not the earliest frame: the capture starts at the earliest stamp
  // (100.000000, kBoot's first line, logged second: the one frame out of order).
  const Result c = run("(100.000500) vcan0 701#00\n" + kBoot);
  EXPECT_DOUBLE_EQ(c.t0, 100.0);
  EXPECT_EQ(c.reordered, 1u);
}
