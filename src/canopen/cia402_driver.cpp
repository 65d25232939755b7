#include "delta/canopen/cia402_driver.hpp"

namespace delta::canopen::cia402 {

void Driver::enable(std::uint64_t now_ns) {
  request_ = Request::Enabled;
  enable_deadline_ns_ = now_ns + static_cast<std::uint64_t>(enable_timeout_ns_);
  timed_out_ = false;
  dropped_out_ = false;
}

void Driver::disable() { request_ = Request::Disabled; }

void Driver::quick_stop() { request_ = Request::QuickStop; }

void Driver::power_off() { request_ = Request::Off; }

void Driver::fault_reset(std::uint64_t now_ns) {
  reset_phase_ = ResetPhase::Low;
  reset_deadline_ns_ = now_ns + static_cast<std::uint64_t>(fault_reset_timeout_ns_);
  reset_failed_ = false;
}

std::uint16_t Driver::command_for(State s) const {
  switch (request_) {
    case Request::Enabled:
      switch (s) {
        case State::SwitchOnDisabled: return kCwShutdown;
        case State::ReadyToSwitchOn: return kCwSwitchOn;
        case State::SwitchedOn:
        case State::OperationEnabled: return kCwEnableOperation;
        default: return kCwDisableVoltage;
      }
    case Request::Disabled:
      switch (s) {
        case State::SwitchOnDisabled:
        case State::ReadyToSwitchOn:
        case State::SwitchedOn:
        case State::OperationEnabled: return kCwShutdown;
        case State::QuickStopActive: return kCwQuickStop;  // let the stop finish
        default: return kCwDisableVoltage;
      }
    case Request::QuickStop:
      switch (s) {
        case State::SwitchOnDisabled:
        case State::ReadyToSwitchOn:
        case State::SwitchedOn:
        case State::OperationEnabled:
        case State::QuickStopActive: return kCwQuickStop;
        default: return kCwDisableVoltage;
      }
    case Request::Off: return kCwDisableVoltage;
  }
  return kCwDisableVoltage;
}

std::uint16_t Driver::update(std::uint16_t statusword, std::uint64_t now_ns) {
  state_ = decode_state(statusword);
  const bool oe = state_ == State::OperationEnabled;
  if (was_enabled_ && !oe && request_ == Request::Enabled) {
    dropped_out_ = true;
    request_ = Request::Disabled;
  }
  was_enabled_ = oe;

  if (reset_phase_ != ResetPhase::Idle) {
    if (state_ == State::Fault) {
      if (reset_phase_ == ResetPhase::Low) {
        reset_phase_ = ResetPhase::High;
        cw_ = kCwDisableVoltage;  // bit 7 low for one cycle
        return cw_;
      }
      if (now_ns >= reset_deadline_ns_) {
        reset_failed_ = true;
        reset_phase_ = ResetPhase::Idle;
        cw_ = kCwDisableVoltage;
        return cw_;
      }
      cw_ = kCwFaultReset;  // rising edge, held until the drive leaves fault
      return cw_;
    }
    if (state_ == State::FaultReactionActive) {
      reset_phase_ = ResetPhase::Low;  // wait for the fault state, keep bit 7 low
      cw_ = kCwDisableVoltage;
      return cw_;
    }
    reset_phase_ = ResetPhase::Idle;  // left the fault state: reset done
  }

  if (request_ == Request::Enabled && !oe && now_ns >= enable_deadline_ns_) {
    timed_out_ = true;
    request_ = Request::Disabled;
  }
  cw_ = command_for(state_);
  return cw_;
}

}  // namespace delta::canopen::cia402
