// CiA 402 driver: controlword sequence against a minimal reference device.
#include <gtest/gtest.h>

#include <vector>

#include "delta/canopen/cia402_driver.hpp"

using namespace delta::canopen::cia402;

namespace {
constexpr std::uint64_t kMs = 1'000'000;

// The device side of the CiA 402 state machine (transitions 2..12, 15), written from the
// standard's table, to close the loop in these tests.
struct RefDevice {
  State s = State::SwitchOnDisabled;
  bool prev_reset_bit = false;
  void apply(std::uint16_t cw) {
    const bool reset_edge = (cw & 0x80) && !prev_reset_bit;
    prev_reset_bit = (cw & 0x80) != 0;
    const std::uint16_t c = cw & 0x0F;
    const bool disable_voltage = (c & 0x02) == 0;
    const bool quick_stop = (c & 0x06) == 0x02;
    const bool shutdown = (c & 0x07) == 0x06;
    const bool switch_on = c == 0x07;
    const bool enable = c == 0x0F;
    switch (s) {
      case State::SwitchOnDisabled:
        if (shutdown) s = State::ReadyToSwitchOn;
        break;
      case State::ReadyToSwitchOn:
        if (switch_on || enable) s = State::SwitchedOn;
        else if (disable_voltage || quick_stop) s = State::SwitchOnDisabled;
        break;
      case State::SwitchedOn:
        if (enable) s = State::OperationEnabled;
        else if (shutdown) s = State::ReadyToSwitchOn;
        else if (disable_voltage || quick_stop) s = State::SwitchOnDisabled;
        break;
      case State::OperationEnabled:
        if (quick_stop) s = State::QuickStopActive;
        else if (disable_voltage) s = State::SwitchOnDisabled;
        else if (shutdown) s = State::ReadyToSwitchOn;
        else if (switch_on) s = State::SwitchedOn;
        break;
      case State::QuickStopActive:
        s = State::SwitchOnDisabled;  // quick stop option code 2: stop, then transition 12
        break;
      case State::Fault:
        if (reset_edge) s = State::SwitchOnDisabled;
        break;
      default: break;
    }
  }
  [[nodiscard]] std::uint16_t sw() const { return static_cast<std::uint16_t>(state_bits(s) | kSwRemote); }
};
}  // namespace

TEST(Cia402Driver, EnableWalksShutdownSwitchOnEnable) {
  Driver d;
  RefDevice dev;
  d.enable(0);
  std::vector<std::uint16_t> cws;
  for (int k = 0; k < 6; ++k) {
    const std::uint16_t cw = d.update(dev.sw(), static_cast<std::uint64_t>(k) * kMs);
    cws.push_back(cw);
    dev.apply(cw);
  }
  ASSERT_GE(cws.size(), 4u);
  EXPECT_EQ(cws[0], kCwShutdown);
  EXPECT_EQ(cws[1], kCwSwitchOn);
  EXPECT_EQ(cws[2], kCwEnableOperation);
  EXPECT_EQ(cws[3], kCwEnableOperation);
  EXPECT_EQ(dev.s, State::OperationEnabled);
  d.update(dev.sw(), 6 * kMs);
  EXPECT_TRUE(d.enabled());
  EXPECT_FALSE(d.timed_out());
}

TEST(Cia402Driver, QuickStopAndDisable) {
  Driver d;
  RefDevice dev;
  dev.s = State::OperationEnabled;
  d.enable(0);
  d.update(dev.sw(), 0);
  EXPECT_TRUE(d.enabled());
  d.quick_stop();
  std::uint16_t cw = d.update(dev.sw(), 1 * kMs);
  EXPECT_EQ(cw, kCwQuickStop);
  dev.apply(cw);
  EXPECT_EQ(dev.s, State::QuickStopActive);
  cw = d.update(dev.sw(), 2 * kMs);
  EXPECT_EQ(cw, kCwQuickStop);  // held while the drive stops
  dev.apply(cw);
  EXPECT_EQ(dev.s, State::SwitchOnDisabled);
  EXPECT_FALSE(d.dropped_out());  // asked for, not a drop-out

  dev.s = State::OperationEnabled;
  d.enable(3 * kMs);
  d.update(dev.sw(), 3 * kMs);
  d.disable();
  cw = d.update(dev.sw(), 4 * kMs);
  EXPECT_EQ(cw, kCwShutdown);
  dev.apply(cw);
  EXPECT_EQ(dev.s, State::ReadyToSwitchOn);
  EXPECT_EQ(d.update(dev.sw(), 5 * kMs), kCwShutdown);  // stays there
}

TEST(Cia402Driver, FaultResetIsARisingEdgeAfterOneLowCycle) {
  Driver d;
  RefDevice dev;
  dev.s = State::Fault;
  dev.prev_reset_bit = true;  // a stale high bit from before must not count as the edge
  EXPECT_EQ(d.update(dev.sw(), 0), kCwDisableVoltage);
  d.fault_reset(1 * kMs);
  std::uint16_t cw = d.update(dev.sw(), 1 * kMs);
  EXPECT_EQ(cw & kCwFaultReset, 0);  // low first
  dev.apply(cw);
  EXPECT_EQ(dev.s, State::Fault);
  cw = d.update(dev.sw(), 2 * kMs);
  EXPECT_EQ(cw, kCwFaultReset);  // then high: the edge
  dev.apply(cw);
  EXPECT_EQ(dev.s, State::SwitchOnDisabled);
  cw = d.update(dev.sw(), 3 * kMs);
  EXPECT_FALSE(d.fault_reset_pending());
  EXPECT_EQ(cw & kCwFaultReset, 0);
  EXPECT_FALSE(d.fault_reset_failed());
}

TEST(Cia402Driver, FaultResetThatDoesNotClearIsReported) {
  Driver d;
  d.set_fault_reset_timeout(10 * kMs);
  const std::uint16_t fault = state_bits(State::Fault);
  d.fault_reset(0);
  d.update(fault, 0);
  for (std::uint64_t t = 1; t < 10; ++t) EXPECT_EQ(d.update(fault, t * kMs), kCwFaultReset);
  d.update(fault, 10 * kMs);
  EXPECT_TRUE(d.fault_reset_failed());
  EXPECT_FALSE(d.fault_reset_pending());
}

TEST(Cia402Driver, EnableTimeoutReportsLastState) {
  Driver d;
  d.set_enable_timeout(50 * kMs);
  d.enable(0);
  // A drive that never leaves "ready to switch on" (e.g. no DC link voltage).
  const std::uint16_t rtso = state_bits(State::ReadyToSwitchOn);
  for (std::uint64_t t = 0; t < 50; ++t) {
    EXPECT_EQ(d.update(rtso, t * kMs), kCwSwitchOn);
    EXPECT_FALSE(d.timed_out());
  }
  d.update(rtso, 50 * kMs);
  EXPECT_TRUE(d.timed_out());
  EXPECT_EQ(d.last_state(), State::ReadyToSwitchOn);
  EXPECT_EQ(d.request(), Request::Disabled);
}

TEST(Cia402Driver, DropOutIsNotReEnabled) {
  Driver d;
  d.enable(0);
  d.update(state_bits(State::OperationEnabled), 0);
  // The drive faults on its own.
  std::uint16_t cw = d.update(state_bits(State::Fault), 1 * kMs);
  EXPECT_TRUE(d.dropped_out());
  EXPECT_EQ(d.request(), Request::Disabled);
  EXPECT_EQ(cw, kCwDisableVoltage);
  // After a reset it stays disabled until enable() is called again.
  cw = d.update(state_bits(State::SwitchOnDisabled), 2 * kMs);
  EXPECT_EQ(cw, kCwShutdown);  // the Disabled request: ready to switch on, no torque
  cw = d.update(state_bits(State::ReadyToSwitchOn), 3 * kMs);
  EXPECT_EQ(cw, kCwShutdown);
}
