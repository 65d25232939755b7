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

#include "delta/canopen/cia301.hpp"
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

/// CiA 301 transmission types: 0 acyclic synchronous, 1..240 every n-th SYNC, 254/255
/// event-driven (manufacturer- / profile-specific event).
constexpr bool is_synchronous(std::uint8_t type) { return type <= 240; }
constexpr bool is_event_driven(std::uint8_t type) { return type == 254 || type == 255; }

/// One PDO slot of a drive (PDO number 1..4 is the slot position in DriveConfig).
///
/// Event-driven RPDOs (transmission 254/255) are produced by the master: sent in the cycle
/// a mapped value changes, at most once per `inhibit_100us` (the CiA 301 inhibit time of
/// the producer, counted in SYNC cycles rounded up, the unit of the bus-load budget; a
/// change inside it goes out in the first cycle after it) and again after `event_ms`
/// without a change (the producer's event timer, 0 = off). Neither is written
/// to the drive (its 0x14xx has no inhibit time, and its sub 5 would be a receive
/// deadline). For TPDOs both are written to the drive's 0x18xx:3 and :5 when non-zero.
struct PdoSlot {
  bool enabled = false;
  std::uint8_t transmission_type = 1;  ///< 1 = synchronous, every SYNC
  std::uint16_t inhibit_100us = 0;     ///< minimum spacing of event-driven transmissions [100 us]
  std::uint16_t event_ms = 0;          ///< event timer [ms]; 0 = off
  PdoMapping map;
};

/// The PDOs of one drive: RPDO1..4 (master -> drive) and TPDO1..4 (drive -> master).
struct PdoLayout {
  std::array<PdoSlot, 4> rpdo{};
  std::array<PdoSlot, 4> tpdo{};
};

/// True if an enabled slot maps `index` (sub 0).
bool pdo_maps(const std::array<PdoSlot, 4>& slots, std::uint16_t index);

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

/// Little-endian bit packing of a payload (bit k is bit k % 8 of byte k / 8): `bits` (1..32)
/// bits of `value` at bit `offset`, and back.
void pdo_put_bits(std::uint8_t* data, unsigned offset, unsigned bits, std::uint32_t value);
std::uint32_t pdo_get_bits(const std::uint8_t* data, unsigned offset, unsigned bits);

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

/// One SDO write: index:sub <- value (size 1..4 bytes, expedited) or <- data[0..size)
/// (size 5..kSdoMaxData, segmented).
struct SdoWrite {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;
  std::uint8_t size = 4;
  std::array<std::uint8_t, kSdoMaxData> data{};
  /// An SDO write of n bytes (1..kSdoMaxData); the first 4 also in `value`.
  static SdoWrite bytes(std::uint16_t index, std::uint8_t sub, const std::uint8_t* b, std::size_t n) {
    SdoWrite w{index, sub, 0, static_cast<std::uint8_t>(n > kSdoMaxData ? kSdoMaxData : n)};
    for (std::size_t i = 0; i < w.size; ++i) {
      w.data[i] = b[i];
      if (i < 4) w.value |= static_cast<std::uint32_t>(b[i]) << (8 * i);
    }
    return w;
  }
};

inline constexpr std::size_t kMaxPdoConfigWrites = 6 + kMaxPdoEntries;

/// CiA 301 configuration sequence for PDO `num` (1..4) of `node`:
///   comm:1 <- COB-ID | 0x80000000 (disable), comm:2 <- transmission type,
///   [TPDO: comm:3 <- inhibit time, comm:5 <- event timer, each when non-zero],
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

/// The named PDO layouts (drives[].pdo in the node's configuration):
///   csp_offsets    the default layout above for CSP (RPDO1 controlword + target position,
///                  RPDO2 velocity + torque offset, TPDO1 statusword + position actual,
///                  TPDO2 velocity + torque actual; 6 bytes each, all synchronous)
///   cst            the default layout above for CST (RPDO1 controlword + target torque,
///                  TPDO1 and TPDO2 as csp_offsets)
///   csp_torque8    RPDO1 target position i32, torque offset i16, controlword u16; TPDO1
///                  statusword u16, position actual i32, torque actual i16: one 8-byte
///                  synchronous frame each way (no velocity offset, no velocity actual)
///   csp_velocity8  RPDO1 target position i32, velocity offset i32 (synchronous); RPDO2 the
///                  controlword alone, event-driven (255): sent when it changes, at most
///                  every two cycles (its inhibit time), so its worst case is half a frame
///                  per cycle; TPDO1 as csp_torque8
enum class PdoPreset : std::uint8_t { CspOffsets, Cst, CspTorque8, CspVelocity8 };
const char* pdo_preset_name(PdoPreset p);
/// The preset of a name; false if there is none.
bool pdo_preset_from_name(const char* name, PdoPreset& out);
/// The layout of a preset; `fd` marks the mappings as CAN FD PDOs, `cycle_period_ns` sets
/// the inhibit time of csp_velocity8's event-driven controlword (two cycles).
PdoLayout pdo_preset_layout(PdoPreset p, bool fd, std::int64_t cycle_period_ns);

}  // namespace delta::canopen
