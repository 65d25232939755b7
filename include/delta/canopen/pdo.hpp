#pragma once
// Process data objects (CiA 301 §7.4.7): the mapping description, encoding and decoding
// of one PDO by its mapping into a fixed struct of drive process values, and the SDO
// write sequence that configures a PDO on a drive.
//
// Default layout (all PDOs synchronous, transmission type 1, COB-ID of the predefined
// connection set, little-endian, entries packed from bit 0 in mapping order):
//
//   PDO     COB-ID      bytes  content                                  used in
//   RPDO1   0x200+id    6      0x6040 controlword u16, 0x607A target    CSP
//                              position i32
//   RPDO1   0x200+id    4      0x6040 controlword u16, 0x6071 target    CST
//                              torque i16 (per mille)
//   RPDO2   0x300+id    6      0x60B1 velocity offset i32, 0x60B2       CSP
//                              torque offset i16 (per mille)
//   TPDO1   0x180+id    6      0x6041 statusword u16, 0x6064 position   all
//                              actual i32
//   TPDO2   0x280+id    6      0x606C velocity actual i32, 0x6077       all
//                              torque actual i16 (per mille)
//   RPDO3/4, TPDO3/4           disabled (COB-ID bit 31 set at boot)
//
// Values are in device units (counts, counts/s or the drive's velocity unit, per mille
// of the reference torque); canopen/scaling.hpp converts them to and from SI.
#include <array>
#include <cstddef>
#include <cstdint>

#include "delta/canopen/frame.hpp"

namespace delta::canopen {

inline constexpr std::size_t kMaxPdoEntries = 8;  ///< entries per PDO (this project's limit)
inline constexpr std::size_t kClassicPdoBytes = 8;
inline constexpr std::size_t kFdPdoBytes = 64;

/// One mapped object: index, sub-index and length in bits (CiA 301 mapping entry).
struct PdoEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bits = 0;
  /// The 32-bit value written to 0x16xx/0x1Axx sub i.
  [[nodiscard]] constexpr std::uint32_t encoded() const {
    return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
  }
};

/// The mapping of one PDO: up to 8 entries; `fd` allows up to 64 bytes (CAN FD frame).
struct PdoMapping {
  std::array<PdoEntry, kMaxPdoEntries> entries{};
  std::uint8_t count = 0;
  bool fd = false;

  [[nodiscard]] unsigned total_bits() const;
  /// Payload length in bytes (total bits rounded up to whole bytes).
  [[nodiscard]] std::uint8_t length() const { return static_cast<std::uint8_t>((total_bits() + 7) / 8); }
  [[nodiscard]] std::size_t capacity_bytes() const { return fd ? kFdPdoBytes : kClassicPdoBytes; }
  bool add(std::uint16_t index, std::uint8_t sub, std::uint8_t bits);
};

enum class PdoDir : std::uint8_t { Rx, Tx };  ///< seen from the drive: Rx = master -> drive

/// One PDO slot of a drive (PDO number 1..4 is the slot position in DriveConfig).
struct PdoSlot {
  bool enabled = false;
  std::uint8_t transmission_type = 1;  ///< 1 = synchronous, every SYNC
  PdoMapping map;
};

/// Drive process values that PDOs can carry, in device units. One struct serves both
/// directions: the master encodes RPDOs from it and decodes TPDOs into it (a simulated
/// drive does the reverse).
struct ProcessValues {
  // master -> drive
  std::uint16_t controlword = 0;      ///< 0x6040
  std::int8_t mode = 0;               ///< 0x6060 modes of operation
  std::int32_t target_position = 0;   ///< 0x607A, counts
  std::int32_t target_velocity = 0;   ///< 0x60FF, velocity unit
  std::int32_t velocity_offset = 0;   ///< 0x60B1, velocity unit
  std::int16_t torque_offset = 0;     ///< 0x60B2, per mille of the reference torque
  std::int16_t target_torque = 0;     ///< 0x6071, per mille of rated torque
  std::uint16_t max_torque = 0;       ///< 0x6072, per mille of rated torque
  // drive -> master
  std::uint16_t statusword = 0;       ///< 0x6041
  std::int8_t mode_display = 0;       ///< 0x6061
  std::int32_t position_actual = 0;   ///< 0x6064, counts
  std::int32_t velocity_actual = 0;   ///< 0x606C, velocity unit
  std::int16_t torque_actual = 0;     ///< 0x6077, per mille of rated torque
  std::int32_t following_error = 0;   ///< 0x60F4, counts
  std::uint16_t error_code = 0;       ///< 0x603F
};

/// The fields of ProcessValues, for resolving mapping entries once.
enum class PdoField : std::uint8_t {
  None,  ///< not a known process value (padding / dummy / vendor object): sent as 0, ignored on receive
  Controlword, Mode, TargetPosition, TargetVelocity, VelocityOffset, TorqueOffset,
  TargetTorque, MaxTorque, Statusword, ModeDisplay, PositionActual, VelocityActual,
  TorqueActual, FollowingError, ErrorCode,
};
/// Field for an object (sub 0), None if not a known process value.
PdoField pdo_field(std::uint16_t index, std::uint8_t sub);
/// Natural length in bits of a known field (0 for None).
std::uint8_t pdo_field_bits(PdoField f);
/// Bit for `f` in the `updated` mask returned by decode_pdo().
constexpr std::uint32_t field_bit(PdoField f) { return 1u << static_cast<unsigned>(f); }

enum class PdoStatus : std::uint8_t {
  Ok,
  WrongLength,   ///< frame shorter than the mapping (or longer, in strict mode)
  BadFrame,      ///< RTR, error frame, extended id, or FD flag not matching the mapping
  TooLong,       ///< mapping exceeds 8 bytes (classic) or 64 bytes (FD)
  TooManyEntries,
  BadEntry,      ///< entry with 0 bits, more than 32 bits, or a known field with a wrong length
};
const char* pdo_status_text(PdoStatus s);

/// Checks a mapping: entry count, lengths, known fields mapped with their natural length.
PdoStatus validate(const PdoMapping& m);

/// Write the mapped values into `out.data`, set `out.len` (and the FD flags when the
/// mapping is FD). Does not touch `out.id`. No allocation.
PdoStatus encode_pdo(const PdoMapping& m, const ProcessValues& v, CanFrame& out);
/// Decode a received PDO into `v`; only mapped fields are written. `updated` (optional)
/// receives a mask of field_bit()s written. A frame shorter than the mapping is refused;
/// a longer one is accepted (CiA 301 lets a consumer ignore the surplus).
PdoStatus decode_pdo(const PdoMapping& m, const CanFrame& f, ProcessValues& v,
                     std::uint32_t* updated = nullptr);

/// One expedited SDO write (index:sub <- value, size bytes 1..4).
struct SdoWrite {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;
  std::uint8_t size = 4;
};

inline constexpr std::size_t kMaxPdoConfigWrites = 4 + kMaxPdoEntries;

/// CiA 301 configuration sequence for PDO `num` (1..4) of `node`:
///   comm:1 <- COB-ID | 0x80000000 (disable), comm:2 <- transmission type,
///   map:0 <- 0, map:1..n <- entries, map:0 <- n, comm:1 <- COB-ID (enable).
/// A disabled slot gives the first write only. Returns the number of writes (0 if `num`
/// is out of range or `out` too small).
std::size_t pdo_config_writes(PdoDir dir, unsigned num, std::uint8_t node, const PdoSlot& slot,
                              SdoWrite* out, std::size_t capacity);

/// COB-ID of PDO `num` (1..4) in the predefined connection set.
std::uint32_t pdo_cob_id(PdoDir dir, unsigned num, std::uint8_t node);
/// Communication (0x1400/0x1800) and mapping (0x1600/0x1A00) object of PDO `num` (1..4).
std::uint16_t pdo_comm_index(PdoDir dir, unsigned num);
std::uint16_t pdo_map_index(PdoDir dir, unsigned num);

// Default mappings (see the table at the top of this file).
PdoMapping default_rpdo1(std::int8_t mode, bool fd = false);
PdoMapping default_rpdo2(bool fd = false);
PdoMapping default_tpdo1(bool fd = false);
PdoMapping default_tpdo2(bool fd = false);

}  // namespace delta::canopen
