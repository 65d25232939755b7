#pragma once
// A CAN or CAN FD frame as the protocol layer sees it. Transport-neutral: the
// SocketCAN transport and the in-process loopback both carry exactly this.
#include <array>
#include <cstdint>
#include <cstring>

namespace delta::canopen {

struct CanFrame {
  enum Flags : std::uint8_t {
    kFd = 0x01,     ///< CAN FD frame (up to 64 data bytes)
    kBrs = 0x02,    ///< FD bit-rate switch
    kRtr = 0x04,    ///< remote request (classic only)
    kErr = 0x08,    ///< error frame reported by the controller (id holds the class)
    kExt = 0x10,    ///< 29-bit identifier
  };
  std::uint32_t id = 0;  ///< 11-bit (or 29-bit with kExt) identifier
  std::uint8_t len = 0;  ///< data length in bytes (0..8 classic, 0..64 FD)
  std::uint8_t flags = 0;
  std::array<std::uint8_t, 64> data{};
  std::uint64_t timestamp_ns = 0;  ///< receive time (CLOCK_MONOTONIC or kernel stamp), 0 if none

  [[nodiscard]] bool fd() const { return (flags & kFd) != 0; }
  [[nodiscard]] bool error() const { return (flags & kErr) != 0; }
};

/// Smallest CAN FD payload length (0..8, 12, 16, 20, 24, 32, 48, 64) holding `n` bytes;
/// 64 for anything larger.
constexpr std::uint8_t fd_padded_length(unsigned n) {
  if (n <= 8) return static_cast<std::uint8_t>(n);
  constexpr std::uint8_t steps[] = {12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t s : steps)
    if (n <= s) return s;
  return 64;
}

// Little-endian field access, as CANopen puts every multi-byte value on the wire.
inline void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline void put_i16(std::uint8_t* p, std::int16_t v) { put_u16(p, static_cast<std::uint16_t>(v)); }
inline void put_i32(std::uint8_t* p, std::int32_t v) { put_u32(p, static_cast<std::uint32_t>(v)); }
inline std::int16_t get_i16(const std::uint8_t* p) { return static_cast<std::int16_t>(get_u16(p)); }
inline std::int32_t get_i32(const std::uint8_t* p) { return static_cast<std::int32_t>(get_u32(p)); }

}  // namespace delta::canopen
