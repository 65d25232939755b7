#pragma once
// Decoding of CAN controller error frames (SocketCAN's CAN_ERR_FLAG frames, see
// <linux/can/error.h>). A transport that receives one hands it up as a CanFrame with
// CanFrame::kErr set, `id` holding the error class bits (without CAN_ERR_FLAG), len 8 and
// the eight data bytes exactly as the kernel fills them. The decoder is pure and
// allocation-free, so it runs on the receive path; describe() is for the log thread.
#include <cstddef>
#include <cstdint>

#include "delta/canopen/frame.hpp"
#include "delta/io/transport.hpp"

namespace delta::io {

/// Error class bits (CanFrame::id of an error frame), values of <linux/can/error.h>.
namespace can_err {
inline constexpr std::uint32_t kTxTimeout = 0x001;   ///< TX timeout (driver)
inline constexpr std::uint32_t kLostArb = 0x002;     ///< lost arbitration, bit in data[0]
inline constexpr std::uint32_t kCrtl = 0x004;        ///< controller problem, data[1]
inline constexpr std::uint32_t kProt = 0x008;        ///< protocol violation, data[2..3]
inline constexpr std::uint32_t kTrx = 0x010;         ///< transceiver status, data[4]
inline constexpr std::uint32_t kAck = 0x020;         ///< no ACK on transmission
inline constexpr std::uint32_t kBusOff = 0x040;      ///< bus-off
inline constexpr std::uint32_t kBusError = 0x080;    ///< bus error
inline constexpr std::uint32_t kRestarted = 0x100;   ///< controller restarted
inline constexpr std::uint32_t kCnt = 0x200;         ///< error counters valid in data[6..7]
inline constexpr std::uint32_t kClassMask = 0x1FFFFFFF;

// data[1], controller status
inline constexpr std::uint8_t kCrtlRxOverflow = 0x01;
inline constexpr std::uint8_t kCrtlTxOverflow = 0x02;
inline constexpr std::uint8_t kCrtlRxWarning = 0x04;
inline constexpr std::uint8_t kCrtlTxWarning = 0x08;
inline constexpr std::uint8_t kCrtlRxPassive = 0x10;
inline constexpr std::uint8_t kCrtlTxPassive = 0x20;
inline constexpr std::uint8_t kCrtlActive = 0x40;

// data[2], protocol violation type
inline constexpr std::uint8_t kProtBit = 0x01;
inline constexpr std::uint8_t kProtForm = 0x02;
inline constexpr std::uint8_t kProtStuff = 0x04;
inline constexpr std::uint8_t kProtBit0 = 0x08;
inline constexpr std::uint8_t kProtBit1 = 0x10;
inline constexpr std::uint8_t kProtOverload = 0x20;
inline constexpr std::uint8_t kProtActive = 0x40;
inline constexpr std::uint8_t kProtTx = 0x80;
}  // namespace can_err

/// The controller's error state as far as one error frame tells it.
enum class BusState : std::uint8_t {
  Unknown,       ///< the frame says nothing about the state
  ErrorActive,   ///< recovered to error active (or restarted)
  ErrorWarning,  ///< an error counter reached 96
  ErrorPassive,  ///< an error counter reached 128
  BusOff,        ///< transmit error counter above 255: node off the bus
};

struct CanErrorInfo {
  std::uint32_t classes = 0;  ///< can_err::k* class bits
  BusState state = BusState::Unknown;
  bool tx_timeout = false;
  bool lost_arbitration = false;
  std::uint8_t lost_arbitration_bit = 0;  ///< bit position, 0 = unspecified
  bool no_ack = false;
  bool bus_error = false;
  bool restarted = false;
  bool rx_overflow = false;  ///< controller receive buffer overflow
  bool tx_overflow = false;  ///< controller transmit buffer overflow
  bool protocol = false;
  std::uint8_t protocol_type = 0;      ///< data[2], can_err::kProt* bits
  std::uint8_t protocol_location = 0;  ///< data[3], CAN_ERR_PROT_LOC_* value
  std::uint8_t transceiver = 0;        ///< data[4], CAN_ERR_TRX_* value
  bool counters_valid = false;         ///< kCnt was set
  std::uint8_t tx_error_count = 0;     ///< data[6]
  std::uint8_t rx_error_count = 0;     ///< data[7]
};

/// Decode an error frame. Returns false (and leaves `out` default) if `f` is not an error
/// frame. Bytes beyond f.len read as zero.
bool decode_error_frame(const canopen::CanFrame& f, CanErrorInfo& out) noexcept;

/// Count one decoded error frame in `stats` (error_frames, bus_off, error_passive,
/// error_warning, restarted, rx_overflow).
void count_error(const CanErrorInfo& info, TransportStats& stats) noexcept;

/// Human-readable one-line description into `buf` (always NUL-terminated when size > 0).
/// Returns the number of characters written, excluding the NUL.
std::size_t describe(const CanErrorInfo& info, char* buf, std::size_t size) noexcept;

const char* to_string(BusState s) noexcept;

}  // namespace delta::io
