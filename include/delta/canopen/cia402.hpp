#pragma once
// CiA 402 drive profile: object indices, controlword commands, statusword states.
#include <cstdint>

namespace delta::canopen::cia402 {

// Objects.
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kFollowingErrorWindow = 0x6065;
inline constexpr std::uint16_t kVelocityActual = 0x606C;
inline constexpr std::uint16_t kTargetTorque = 0x6071;
inline constexpr std::uint16_t kMaxTorque = 0x6072;
inline constexpr std::uint16_t kRatedTorque = 0x6076;
inline constexpr std::uint16_t kTorqueActual = 0x6077;
inline constexpr std::uint16_t kTargetPosition = 0x607A;
inline constexpr std::uint16_t kVelocityOffset = 0x60B1;
inline constexpr std::uint16_t kTorqueOffset = 0x60B2;
inline constexpr std::uint16_t kInterpolationSubMode = 0x60C0;  ///< INTEGER16: 0 linear, < 0 vendor's
inline constexpr std::uint16_t kInterpolationPeriod = 0x60C2;   ///< :1 UNSIGNED8 value, :2 INTEGER8 index
inline constexpr std::uint16_t kSupportedModes = 0x6502;
inline constexpr std::uint16_t kErrorCode = 0x603F;

// Modes of operation.
inline constexpr std::int8_t kModeCsp = 8;
inline constexpr std::int8_t kModeCsv = 9;
inline constexpr std::int8_t kModeCst = 10;
/// Bit in 0x6502 for a mode (CiA 402: bit mode-1 for modes 1..10).
inline constexpr std::uint32_t supported_bit(std::int8_t mode) { return 1u << (mode - 1); }

// Controlword commands (bits 0..3 and 7).
inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;

enum class State : std::uint8_t {
  NotReadyToSwitchOn,
  SwitchOnDisabled,
  ReadyToSwitchOn,
  SwitchedOn,
  OperationEnabled,
  QuickStopActive,
  FaultReactionActive,
  Fault,
  Unknown,
};

/// Decode the device state from a statusword (CiA 402 table of masks).
constexpr State decode_state(std::uint16_t sw) {
  if ((sw & 0x4F) == 0x00) return State::NotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return State::SwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return State::ReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return State::SwitchedOn;
  if ((sw & 0x6F) == 0x27) return State::OperationEnabled;
  if ((sw & 0x6F) == 0x07) return State::QuickStopActive;
  if ((sw & 0x4F) == 0x0F) return State::FaultReactionActive;
  if ((sw & 0x4F) == 0x08) return State::Fault;
  return State::Unknown;
}

/// Statusword bits 0..6 for a state (other bits zero); the inverse of decode_state().
constexpr std::uint16_t state_bits(State s) {
  switch (s) {
    case State::NotReadyToSwitchOn: return 0x0000;
    case State::SwitchOnDisabled: return 0x0040;
    case State::ReadyToSwitchOn: return 0x0021;
    case State::SwitchedOn: return 0x0023;
    case State::OperationEnabled: return 0x0027;
    case State::QuickStopActive: return 0x0007;
    case State::FaultReactionActive: return 0x000F;
    case State::Fault: return 0x0008;
    case State::Unknown: break;
  }
  return 0x0000;
}

// Further statusword bits.
inline constexpr std::uint16_t kSwVoltageEnabled = 1u << 4;
inline constexpr std::uint16_t kSwWarning = 1u << 7;
inline constexpr std::uint16_t kSwRemote = 1u << 9;
inline constexpr std::uint16_t kSwTargetReached = 1u << 10;
inline constexpr std::uint16_t kSwInternalLimit = 1u << 11;
inline constexpr std::uint16_t kSwFollowingError = 1u << 13;  ///< CSP: following error

const char* state_name(State s);

/// 0x60C2 interpolation time period: value (sub 1) * 10^index (sub 2) seconds. The pair
/// for `period_ns` exactly, value 1..255 with the largest index in -9..0; false if there is none.
constexpr bool interpolation_period(std::int64_t period_ns, std::uint8_t& value, std::int8_t& index) {
  std::int64_t unit = 1'000'000'000;  // 10^(9 + index) ns
  for (int i = 0; i >= -9; --i, unit /= 10) {
    if (period_ns > 0 && period_ns % unit == 0 && period_ns / unit <= 255) {
      value = static_cast<std::uint8_t>(period_ns / unit);
      index = static_cast<std::int8_t>(i);
      return true;
    }
  }
  return false;
}

/// The period [ns] of a 0x60C2 pair; 0 for value 0 or an index outside -9..0.
constexpr std::int64_t interpolation_period_ns(std::uint8_t value, std::int8_t index) {
  if (index > 0 || index < -9) return 0;
  std::int64_t unit = 1'000'000'000;
  for (int i = 0; i > index; --i) unit /= 10;
  return static_cast<std::int64_t>(value) * unit;
}

}  // namespace delta::canopen::cia402
