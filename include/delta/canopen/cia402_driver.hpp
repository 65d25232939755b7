#pragma once
// CiA 402 state machine driver for one drive: from the statusword fed back each cycle it
// computes the controlword that walks the drive to the requested state.
//
//   enable():     switch on disabled -(0x06 shutdown)-> ready to switch on -(0x07 switch on)->
//                 switched on -(0x0F enable operation)-> operation enabled
//   disable():    0x06 shutdown (power stage off, drive ends in ready to switch on)
//   quick_stop(): 0x02 (operation enabled -> quick stop active -> switch on disabled)
//   power_off():  0x00 disable voltage from every state (quick stop active included:
//                 a drive that holds in quick stop, 0x605A 5..7, is switched off too)
//   fault_reset(): in fault, bit 7 low for one cycle, then 0x80 (rising edge) until the
//                 drive leaves the fault state.
//
// A drive that leaves operation enabled on its own (fault, quick stop, power loss) is NOT
// re-enabled: the request falls back to Disabled and dropped_out() is set, so a new
// enable() is a deliberate decision of the caller. enable() must be reached within the
// time-out or timed_out() reports it with the last state seen.
#include <cstdint>

#include "delta/canopen/cia402.hpp"

namespace delta::canopen::cia402 {

enum class Request : std::uint8_t { Disabled, Enabled, QuickStop, Off };

class Driver {
 public:
  void set_enable_timeout(std::int64_t ns) { enable_timeout_ns_ = ns; }
  void set_fault_reset_timeout(std::int64_t ns) { fault_reset_timeout_ns_ = ns; }

  void enable(std::uint64_t now_ns);
  void disable();
  void quick_stop();
  void power_off();
  /// Start a fault reset (only acts while the drive is in Fault).
  void fault_reset(std::uint64_t now_ns);

  /// One cycle: decode `statusword`, return the controlword (bits 0..3 and 7).
  std::uint16_t update(std::uint16_t statusword, std::uint64_t now_ns);

  [[nodiscard]] Request request() const { return request_; }
  [[nodiscard]] State state() const { return state_; }
  [[nodiscard]] std::uint16_t controlword() const { return cw_; }
  [[nodiscard]] bool enabled() const { return state_ == State::OperationEnabled; }
  /// enable() did not reach operation enabled in time; last_state() says where it stuck.
  [[nodiscard]] bool timed_out() const { return timed_out_; }
  [[nodiscard]] State last_state() const { return state_; }
  /// The drive left operation enabled without being asked to.
  [[nodiscard]] bool dropped_out() const { return dropped_out_; }
  [[nodiscard]] bool fault_reset_pending() const { return reset_phase_ != ResetPhase::Idle; }
  /// Fault reset edge sent but the drive stayed in fault past the time-out.
  [[nodiscard]] bool fault_reset_failed() const { return reset_failed_; }

 private:
  enum class ResetPhase : std::uint8_t { Idle, Low, High };
  std::uint16_t command_for(State s) const;

  Request request_ = Request::Disabled;
  State state_ = State::Unknown;
  std::uint16_t cw_ = kCwDisableVoltage;
  std::int64_t enable_timeout_ns_ = 1'000'000'000;
  std::int64_t fault_reset_timeout_ns_ = 1'000'000'000;
  std::uint64_t enable_deadline_ns_ = 0;
  std::uint64_t reset_deadline_ns_ = 0;
  bool timed_out_ = false;
  bool dropped_out_ = false;
  bool was_enabled_ = false;
  bool reset_failed_ = false;
  ResetPhase reset_phase_ = ResetPhase::Idle;
};

}  // namespace delta::canopen::cia402
