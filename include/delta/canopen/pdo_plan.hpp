#pragma once
// The PDO layout of one drive compiled once, at configuration, into a fixed encode/decode
// plan for the cycle: per enabled PDO its COB-ID, frame length and flags, and per mapped
// entry where its value lives in ProcessValues (byte offset and width) and where it goes in
// the payload (bit offset and length). The cycle then copies bytes by these offsets: no
// lookup of an object by its index, no validation, no allocation (pdo.hpp's encode_pdo /
// decode_pdo resolve every entry on every call).
//
// Entries that are not a known process value (dummy or vendor objects) are sent as zeros
// and skipped on receive, as encode_pdo / decode_pdo do. Byte-aligned entries of 8, 16 or
// 32 bits (every layout this project makes) take a byte copy; others are packed bit by bit.
#include <array>
#include <cstddef>
#include <cstdint>

#include "delta/canopen/frame.hpp"
#include "delta/canopen/pdo.hpp"

namespace delta::canopen {

/// One mapping entry, resolved.
struct PlanEntry {
  PdoField field = PdoField::None;
  std::uint8_t pv_offset = 0;  ///< byte offset of the field in ProcessValues
  std::uint8_t pv_width = 0;   ///< bytes of the field in ProcessValues (0: not a known field)
  std::uint16_t bit = 0;       ///< first bit in the payload
  std::uint8_t bits = 0;       ///< length in bits
};

/// One enabled PDO, resolved.
struct PlannedPdo {
  std::uint32_t cob_id = 0;
  std::uint8_t number = 0;        ///< PDO number 1..4
  std::uint8_t transmission = 1;  ///< CiA 301 transmission type
  std::uint8_t length = 0;        ///< frame length (CAN FD lengths padded to a valid DLC)
  std::uint8_t mapped_bytes = 0;  ///< bytes the mapping fills (a received frame needs as many)
  bool fd = false;
  bool aligned = true;            ///< every entry byte-aligned, 8/16/32 bits
  bool event = false;             ///< event-driven (254/255)
  std::uint8_t count = 0;
  std::array<PlanEntry, kMaxPdoEntries> entries{};
  std::uint32_t fields = 0;       ///< field_bit() of every known field mapped
  std::uint64_t inhibit_ns = 0;   ///< minimum spacing of event-driven transmissions
  std::uint64_t event_ns = 0;     ///< event timer, 0 = off
};

struct PdoPlan {
  std::array<PlannedPdo, 4> rx{};  ///< enabled RPDOs in PDO number order
  std::array<PlannedPdo, 4> tx{};  ///< enabled TPDOs in PDO number order
  std::uint8_t rx_count = 0, tx_count = 0;
  std::uint32_t rx_fields = 0, tx_fields = 0;

  /// True if an RPDO carries the field to the drive / a TPDO brings it back.
  [[nodiscard]] bool sends(PdoField f) const { return (rx_fields & field_bit(f)) != 0; }
  [[nodiscard]] bool receives(PdoField f) const { return (tx_fields & field_bit(f)) != 0; }
};

/// Compiles the enabled slots of a drive. Returns the first problem (validate() of a
/// mapping, an enabled slot without entries) with `bad_dir` / `bad_number` naming the PDO.
PdoStatus compile_pdo_plan(const PdoLayout& layout, std::uint8_t node, PdoPlan& out,
                           PdoDir* bad_dir = nullptr, unsigned* bad_number = nullptr);

/// The frame of `p` for the values `v`: id, length, FD flags and payload. No checks.
void encode_planned(const PlannedPdo& p, const ProcessValues& v, CanFrame& out) noexcept;
/// Decodes a received frame of `p` into `v` (only the mapped fields). False, with `v`
/// untouched, for a frame encode_pdo's rules refuse: RTR, error or extended frame, an FD
/// frame for a classic mapping, fewer bytes than mapped.
bool decode_planned(const PlannedPdo& p, const CanFrame& f, ProcessValues& v) noexcept;

}  // namespace delta::canopen
