// Simulated drive: the CiA 402 state machine, transition by transition.
#include "sim_bench.hpp"

using namespace simtest;

namespace {

struct StateBench : Bench {
  StateBench() : Bench({default_drive(1)}) {}
  c4::State cw(std::uint16_t v) {
    EXPECT_EQ(write(1, c4::kControlword, 0, v, 2), 0u);
    const auto s = c4::decode_state(static_cast<std::uint16_t>(read(1, c4::kStatusword, 0)));
    EXPECT_EQ(s, set.drive(0).state()) << "statusword and state disagree";
    return s;
  }
  void to_enabled() {
    ASSERT_EQ(write(1, c4::kModesOfOperation, 0, 8, 1), 0u);
    ASSERT_EQ(cw(c4::kCwShutdown), c4::State::ReadyToSwitchOn);
    ASSERT_EQ(cw(c4::kCwSwitchOn), c4::State::SwitchedOn);
    ASSERT_EQ(cw(c4::kCwEnableOperation), c4::State::OperationEnabled);
  }
};

using S = c4::State;

}  // namespace

TEST(SimCia402, PowerOnIsSwitchOnDisabled) {  // transitions 0 and 1
  StateBench b;
  const auto sw = static_cast<std::uint16_t>(b.read(1, c4::kStatusword, 0));
  EXPECT_EQ(sw & 0x4F, 0x40);
  EXPECT_NE(sw & c4::kSwRemote, 0);
  EXPECT_EQ(sw & c4::kSwVoltageEnabled, 0);
}

TEST(SimCia402, UpAndDownTheLadder) {
  StateBench b;
  EXPECT_EQ(b.cw(c4::kCwSwitchOn), S::SwitchOnDisabled);        // not a valid command here
  EXPECT_EQ(b.cw(c4::kCwShutdown), S::ReadyToSwitchOn);         // 2
  EXPECT_EQ(b.cw(c4::kCwSwitchOn), S::SwitchedOn);              // 3
  EXPECT_EQ(b.cw(c4::kCwShutdown), S::ReadyToSwitchOn);         // 6
  EXPECT_EQ(b.cw(c4::kCwDisableVoltage), S::SwitchOnDisabled);  // 7 (disable voltage)
  EXPECT_EQ(b.cw(c4::kCwShutdown), S::ReadyToSwitchOn);
  EXPECT_EQ(b.cw(c4::kCwQuickStop), S::SwitchOnDisabled);       // 7 (quick stop)
  EXPECT_EQ(b.cw(c4::kCwShutdown), S::ReadyToSwitchOn);
  EXPECT_EQ(b.cw(c4::kCwSwitchOn), S::SwitchedOn);
  EXPECT_EQ(b.cw(c4::kCwDisableVoltage), S::SwitchOnDisabled);  // 10 (disable voltage)
  EXPECT_EQ(b.cw(c4::kCwShutdown), S::ReadyToSwitchOn);
  EXPECT_EQ(b.cw(c4::kCwSwitchOn), S::SwitchedOn);
  EXPECT_EQ(b.cw(c4::kCwQuickStop), S::SwitchOnDisabled);       // 10 (quick stop)
  const auto sw = static_cast<std::uint16_t>(b.read(1, c4::kStatusword, 0));
  EXPECT_EQ(sw & c4::kSwVoltageEnabled, 0);
}

TEST(SimCia402, OperationEnabledAndBack) {
  StateBench b;
  b.to_enabled();                                               // 4
  auto sw = static_cast<std::uint16_t>(b.read(1, c4::kStatusword, 0));
  EXPECT_EQ(sw & 0x6F, 0x27);
  EXPECT_NE(sw & c4::kSwVoltageEnabled, 0);
  EXPECT_EQ(b.cw(c4::kCwSwitchOn), S::SwitchedOn);              // 5
  EXPECT_EQ(b.cw(c4::kCwEnableOperation), S::OperationEnabled);  // 4
  EXPECT_EQ(b.cw(c4::kCwShutdown), S::ReadyToSwitchOn);         // 8
  EXPECT_EQ(b.cw(c4::kCwEnableOperation), S::OperationEnabled);  // 3 + 4 in one go
  EXPECT_EQ(b.cw(c4::kCwDisableVoltage), S::SwitchOnDisabled);  // 9
}

TEST(SimCia402, QuickStopRampsThenSwitchOnDisabled) {
  StateBench b;
  b.to_enabled();
  EXPECT_EQ(b.cw(c4::kCwQuickStop), S::QuickStopActive);  // 11
  auto sw = static_cast<std::uint16_t>(b.read(1, c4::kStatusword, 0));
  EXPECT_EQ(sw & 0x6F, 0x07);
  b.nmt(co::NmtCommand::Start);
  b.sync();  // standing still: the ramp is over within the first cycle -> 12
  EXPECT_EQ(b.set.drive(0).state(), S::SwitchOnDisabled);
}

TEST(SimCia402, QuickStopDisableVoltage) {
  StateBench b;
  b.to_enabled();
  EXPECT_EQ(b.cw(c4::kCwQuickStop), S::QuickStopActive);
  EXPECT_EQ(b.cw(c4::kCwDisableVoltage), S::SwitchOnDisabled);  // 12
}

TEST(SimCia402, QuickStopOption6StaysAndCanReEnable) {
  StateBench b;
  ASSERT_EQ(b.write(1, 0x605A, 0, 6, 2), 0u);
  b.to_enabled();
  EXPECT_EQ(b.cw(c4::kCwQuickStop), S::QuickStopActive);
  b.nmt(co::NmtCommand::Start);
  for (int i = 0; i < 5; ++i) b.sync();
  EXPECT_EQ(b.set.drive(0).state(), S::QuickStopActive);
  const auto sw = static_cast<std::uint16_t>(b.read(1, c4::kStatusword, 0));
  EXPECT_NE(sw & c4::kSwTargetReached, 0);  // standing
  EXPECT_EQ(b.cw(c4::kCwEnableOperation), S::OperationEnabled);  // 16
}

TEST(SimCia402, QuickStopOption0DisablesAtOnce) {
  StateBench b;
  ASSERT_EQ(b.write(1, 0x605A, 0, 0, 2), 0u);
  b.to_enabled();
  EXPECT_EQ(b.cw(c4::kCwQuickStop), S::SwitchOnDisabled);
}

TEST(SimCia402, FaultAndResetOnRisingEdge) {
  auto p = default_drive(1);
  p.faults.fault_at_s = 0.010;
  p.faults.fault_code = 0x2310;
  Bench b({p});
  b.nmt(co::NmtCommand::Start);
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwShutdown, 2), 0u);
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwEnableOperation, 2), 0u);
  ASSERT_EQ(b.set.drive(0).state(), S::OperationEnabled);
  const auto f = b.wait_ms(12);  // 13, 14
  const CanFrame* e = Bench::find(f, 0x081);
  ASSERT_NE(e, nullptr);
  const auto m = co::parse_emcy(*e);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->error_code, 0x2310);
  EXPECT_EQ(m->error_register, 0x03);  // generic + current
  EXPECT_EQ(b.set.drive(0).state(), S::Fault);
  EXPECT_EQ(b.read(1, c4::kErrorCode, 0), 0x2310u);
  EXPECT_EQ(b.read(1, 0x1001, 0), 0x03u);
  // Commands other than fault reset are ignored in Fault.
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwShutdown, 2), 0u);
  EXPECT_EQ(b.set.drive(0).state(), S::Fault);
  // Rising edge of bit 7 -> 15, with an EMCY "error reset".
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwFaultReset, 2), 0u);
  const auto r = b.drain();
  EXPECT_EQ(b.set.drive(0).state(), S::SwitchOnDisabled);
  EXPECT_EQ(b.read(1, 0x1001, 0), 0u);
  (void)r;
}

TEST(SimCia402, FaultResetNeedsAnEdge) {
  auto p = default_drive(1);
  p.faults.fault_at_s = 0.001;
  Bench b({p});
  b.nmt(co::NmtCommand::Start);
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwFaultReset, 2), 0u);  // bit 7 already high
  b.wait_ms(2);
  ASSERT_EQ(b.set.drive(0).state(), S::Fault);
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwFaultReset, 2), 0u);  // still high: no edge
  EXPECT_EQ(b.set.drive(0).state(), S::Fault);
  ASSERT_EQ(b.write(1, c4::kControlword, 0, 0, 2), 0u);
  const auto f = b.exchange({co::make_sdo_download(1, c4::kControlword, 0, c4::kCwFaultReset, 2)});
  EXPECT_EQ(b.set.drive(0).state(), S::SwitchOnDisabled);
  const CanFrame* e = Bench::find(f, 0x081);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(co::parse_emcy(*e)->error_code, 0x0000);
  EXPECT_EQ(co::parse_emcy(*e)->error_register, 0x00);
}

TEST(SimCia402, ResetNodeLeavesOperation) {
  StateBench b;
  b.to_enabled();
  b.nmt(co::NmtCommand::ResetNode);
  EXPECT_EQ(b.set.drive(0).state(), S::SwitchOnDisabled);
  EXPECT_EQ(b.read(1, c4::kModesDisplay, 0), 0u);
}

// A drive that takes its time to enable (DriveParams::enable_delay_s, motion time): the
// enable command leaves it switched on (3) until the delay has run in SYNC cycles, then
// operation enabled (4); a command away from enable on the way cancels it.
TEST(SimCia402, SlowEnableStaysSwitchedOnForTheDelay) {
  auto p = default_drive(1);
  p.cycle_period_s = 0.004;
  p.enable_delay_s = 0.02;  // 5 cycles
  StateBench b;
  Bench slow({p});
  slow.nmt(co::NmtCommand::Start);
  ASSERT_EQ(slow.write(1, c4::kModesOfOperation, 0, 8, 1), 0u);
  ASSERT_EQ(slow.write(1, c4::kControlword, 0, c4::kCwShutdown, 2), 0u);
  ASSERT_EQ(slow.write(1, c4::kControlword, 0, c4::kCwEnableOperation, 2), 0u);
  EXPECT_EQ(slow.set.drive(0).state(), S::SwitchedOn);  // 3 at once, 4 after the delay
  for (int k = 1; k < 5; ++k) {
    slow.sync();
    EXPECT_EQ(slow.set.drive(0).state(), S::SwitchedOn) << "cycle " << k;
  }
  slow.sync();
  EXPECT_EQ(slow.set.drive(0).state(), S::OperationEnabled);
  // Disable and enable again, cancelled half-way by a shutdown: the delay starts anew.
  ASSERT_EQ(slow.write(1, c4::kControlword, 0, c4::kCwShutdown, 2), 0u);
  ASSERT_EQ(slow.write(1, c4::kControlword, 0, c4::kCwEnableOperation, 2), 0u);
  slow.sync();
  slow.sync();
  ASSERT_EQ(slow.write(1, c4::kControlword, 0, c4::kCwShutdown, 2), 0u);
  EXPECT_EQ(slow.set.drive(0).state(), S::ReadyToSwitchOn);
  ASSERT_EQ(slow.write(1, c4::kControlword, 0, c4::kCwEnableOperation, 2), 0u);
  for (int k = 1; k < 5; ++k) {
    slow.sync();
    EXPECT_EQ(slow.set.drive(0).state(), S::SwitchedOn) << "again, cycle " << k;
  }
  slow.sync();
  EXPECT_EQ(slow.set.drive(0).state(), S::OperationEnabled);
  // Without a delay the same command enables at once (b: the default drive).
  b.to_enabled();
}

// The holding brake (DriveParams::brake): engaged while the drive is off and for
// brake_release_s after operation enabled; a braked axis does not move under its torque
// (here gravity of the inertia plant), a released one does.
TEST(SimCia402, HoldingBrakeReleasesLateAfterEnable) {
  auto p = default_drive(1);
  p.cycle_period_s = 0.004;
  p.brake = true;
  p.brake_release_s = 0.014;  // 3.5 cycles
  sd::InertiaAxis ax;
  ax.gravity_torque = 5.0;  // pulls the crank down from q = 0
  Bench b({p}, sd::Advance::LockStep, {ax});
  ASSERT_TRUE(b.set.brakes_supported());
  EXPECT_TRUE(b.set.drive(0).brake_engaged());
  b.nmt(co::NmtCommand::Start);
  for (int k = 0; k < 3; ++k) b.sync();
  EXPECT_EQ(b.plant.joint(0).q, 0.0) << "braked while switched on disabled: gravity does not move it";
  ASSERT_EQ(b.write(1, c4::kModesOfOperation, 0, 10, 1), 0u);  // CST with zero torque: only gravity acts
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwShutdown, 2), 0u);
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwEnableOperation, 2), 0u);
  ASSERT_EQ(b.set.drive(0).state(), S::OperationEnabled);
  for (int k = 0; k < 3; ++k) {
    b.sync();
    EXPECT_EQ(b.plant.joint(0).q, 0.0) << "the brake still holds, cycle " << k;
  }
  b.sync();
  EXPECT_FALSE(b.set.drive(0).brake_engaged());
  EXPECT_GT(b.plant.joint(0).q, 0.0) << "released: the crank falls";
  ASSERT_EQ(b.write(1, c4::kControlword, 0, c4::kCwDisableVoltage, 2), 0u);
  EXPECT_TRUE(b.set.drive(0).brake_engaged());
  const double q = b.plant.joint(0).q;
  b.sync();
  EXPECT_EQ(b.plant.joint(0).q, q) << "engaged again at once when the drive is off";
}
