#include "delta/canopen/pdo.hpp"

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"

namespace delta::canopen {

namespace {

constexpr std::uint16_t kTargetVelocity = 0x60FF;
constexpr std::uint16_t kFollowingErrorActual = 0x60F4;

std::uint32_t field_value(PdoField f, const ProcessValues& v) {
  switch (f) {
    case PdoField::Controlword: return v.controlword;
    case PdoField::Mode: return static_cast<std::uint8_t>(v.mode);
    case PdoField::TargetPosition: return static_cast<std::uint32_t>(v.target_position);
    case PdoField::TargetVelocity: return static_cast<std::uint32_t>(v.target_velocity);
    case PdoField::VelocityOffset: return static_cast<std::uint32_t>(v.velocity_offset);
    case PdoField::TorqueOffset: return static_cast<std::uint16_t>(v.torque_offset);
    case PdoField::TargetTorque: return static_cast<std::uint16_t>(v.target_torque);
    case PdoField::MaxTorque: return v.max_torque;
    case PdoField::Statusword: return v.statusword;
    case PdoField::ModeDisplay: return static_cast<std::uint8_t>(v.mode_display);
    case PdoField::PositionActual: return static_cast<std::uint32_t>(v.position_actual);
    case PdoField::VelocityActual: return static_cast<std::uint32_t>(v.velocity_actual);
    case PdoField::TorqueActual: return static_cast<std::uint16_t>(v.torque_actual);
    case PdoField::FollowingError: return static_cast<std::uint32_t>(v.following_error);
    case PdoField::ErrorCode: return v.error_code;
    case PdoField::None: break;
  }
  return 0;
}

void set_field(PdoField f, std::uint32_t raw, ProcessValues& v) {
  const auto u8 = static_cast<std::uint8_t>(raw);
  const auto u16 = static_cast<std::uint16_t>(raw);
  switch (f) {
    case PdoField::Controlword: v.controlword = u16; break;
    case PdoField::Mode: v.mode = static_cast<std::int8_t>(u8); break;
    case PdoField::TargetPosition: v.target_position = static_cast<std::int32_t>(raw); break;
    case PdoField::TargetVelocity: v.target_velocity = static_cast<std::int32_t>(raw); break;
    case PdoField::VelocityOffset: v.velocity_offset = static_cast<std::int32_t>(raw); break;
    case PdoField::TorqueOffset: v.torque_offset = static_cast<std::int16_t>(u16); break;
    case PdoField::TargetTorque: v.target_torque = static_cast<std::int16_t>(u16); break;
    case PdoField::MaxTorque: v.max_torque = u16; break;
    case PdoField::Statusword: v.statusword = u16; break;
    case PdoField::ModeDisplay: v.mode_display = static_cast<std::int8_t>(u8); break;
    case PdoField::PositionActual: v.position_actual = static_cast<std::int32_t>(raw); break;
    case PdoField::VelocityActual: v.velocity_actual = static_cast<std::int32_t>(raw); break;
    case PdoField::TorqueActual: v.torque_actual = static_cast<std::int16_t>(u16); break;
    case PdoField::FollowingError: v.following_error = static_cast<std::int32_t>(raw); break;
    case PdoField::ErrorCode: v.error_code = u16; break;
    case PdoField::None: break;
  }
}

PdoMapping make_map(bool fd, std::initializer_list<PdoEntry> e) {
  PdoMapping m;
  m.fd = fd;
  for (const auto& x : e) m.add(x.index, x.sub, x.bits);
  return m;
}

}  // namespace

bool pdo_maps(const std::array<PdoSlot, 4>& slots, std::uint16_t index) {
  for (const auto& s : slots) {
    if (!s.enabled) continue;
    for (std::size_t i = 0; i < s.map.count && i < kMaxPdoEntries; ++i)
      if (s.map.entries[i].index == index && s.map.entries[i].sub == 0) return true;
  }
  return false;
}

// Little-endian bit packing: bit k of the payload is bit (k % 8) of byte k / 8.
void pdo_put_bits(std::uint8_t* data, unsigned offset, unsigned bits, std::uint32_t value) {
  if (offset % 8 == 0) {  // byte-aligned fast path
    std::uint8_t* p = data + offset / 8;
    switch (bits) {
      case 8: p[0] = static_cast<std::uint8_t>(value); return;
      case 16: put_u16(p, static_cast<std::uint16_t>(value)); return;
      case 32: put_u32(p, value); return;
      default: break;
    }
  }
  for (unsigned i = 0; i < bits; ++i) {
    const unsigned b = offset + i;
    const auto mask = static_cast<std::uint8_t>(1u << (b % 8));
    if ((value >> i) & 1u)
      data[b / 8] = static_cast<std::uint8_t>(data[b / 8] | mask);
    else
      data[b / 8] = static_cast<std::uint8_t>(data[b / 8] & ~mask);
  }
}

std::uint32_t pdo_get_bits(const std::uint8_t* data, unsigned offset, unsigned bits) {
  // Fast path for byte-aligned entries, which is every mapping this project makes.
  if (offset % 8 == 0) {
    const std::uint8_t* p = data + offset / 8;
    switch (bits) {
      case 8: return p[0];
      case 16: return get_u16(p);
      case 32: return get_u32(p);
      default: break;
    }
  }
  std::uint32_t v = 0;
  for (unsigned i = 0; i < bits; ++i) {
    const unsigned b = offset + i;
    if ((data[b / 8] >> (b % 8)) & 1u) v |= 1u << i;
  }
  return v;
}

unsigned PdoMapping::total_bits() const {
  unsigned t = 0;
  for (std::size_t i = 0; i < count && i < kMaxPdoEntries; ++i) t += entries[i].bits;
  return t;
}

bool PdoMapping::add(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) {
  if (count >= kMaxPdoEntries) return false;
  entries[count++] = PdoEntry{index, sub, bits};
  return true;
}

PdoField pdo_field(std::uint16_t index, std::uint8_t sub) {
  if (sub != 0) return PdoField::None;
  using namespace cia402;
  switch (index) {
    case kControlword: return PdoField::Controlword;
    case kModesOfOperation: return PdoField::Mode;
    case kTargetPosition: return PdoField::TargetPosition;
    case kTargetVelocity: return PdoField::TargetVelocity;
    case kVelocityOffset: return PdoField::VelocityOffset;
    case kTorqueOffset: return PdoField::TorqueOffset;
    case kTargetTorque: return PdoField::TargetTorque;
    case kMaxTorque: return PdoField::MaxTorque;
    case kStatusword: return PdoField::Statusword;
    case kModesDisplay: return PdoField::ModeDisplay;
    case kPositionActual: return PdoField::PositionActual;
    case kVelocityActual: return PdoField::VelocityActual;
    case kTorqueActual: return PdoField::TorqueActual;
    case kFollowingErrorActual: return PdoField::FollowingError;
    case kErrorCode: return PdoField::ErrorCode;
    default: break;
  }
  return PdoField::None;
}

std::uint8_t pdo_field_bits(PdoField f) {
  switch (f) {
    case PdoField::Mode:
    case PdoField::ModeDisplay: return 8;
    case PdoField::Controlword:
    case PdoField::Statusword:
    case PdoField::TorqueOffset:
    case PdoField::TargetTorque:
    case PdoField::MaxTorque:
    case PdoField::TorqueActual:
    case PdoField::ErrorCode: return 16;
    case PdoField::TargetPosition:
    case PdoField::TargetVelocity:
    case PdoField::VelocityOffset:
    case PdoField::PositionActual:
    case PdoField::VelocityActual:
    case PdoField::FollowingError: return 32;
    case PdoField::None: break;
  }
  return 0;
}

const char* pdo_status_text(PdoStatus s) {
  switch (s) {
    case PdoStatus::Ok: return "ok";
    case PdoStatus::WrongLength: return "PDO length does not match its mapping";
    case PdoStatus::BadFrame: return "not a PDO data frame (RTR, error, extended or FD mismatch)";
    case PdoStatus::TooLong: return "mapping exceeds the frame (8 bytes classic, 64 bytes FD)";
    case PdoStatus::TooManyEntries: return "more than 8 mapping entries";
    case PdoStatus::BadEntry: return "mapping entry with an invalid length";
  }
  return "?";
}

PdoStatus validate(const PdoMapping& m) {
  if (m.count > kMaxPdoEntries) return PdoStatus::TooManyEntries;
  for (std::size_t i = 0; i < m.count; ++i) {
    const PdoEntry& e = m.entries[i];
    if (e.bits == 0 || e.bits > 32) return PdoStatus::BadEntry;
    const PdoField f = pdo_field(e.index, e.sub);
    if (f != PdoField::None && pdo_field_bits(f) != e.bits) return PdoStatus::BadEntry;
  }
  if (m.total_bits() > 8 * m.capacity_bytes()) return PdoStatus::TooLong;
  return PdoStatus::Ok;
}

PdoStatus encode_pdo(const PdoMapping& m, const ProcessValues& v, CanFrame& out) {
  if (m.count > kMaxPdoEntries) return PdoStatus::TooManyEntries;
  const unsigned bits = m.total_bits();
  if (bits > 8 * m.capacity_bytes()) return PdoStatus::TooLong;
  const unsigned len = m.fd ? fd_padded_length((bits + 7) / 8) : (bits + 7) / 8;
  for (unsigned i = 0; i < len; ++i) out.data[i] = 0;
  unsigned off = 0;
  for (std::size_t i = 0; i < m.count; ++i) {
    const PdoEntry& e = m.entries[i];
    if (e.bits == 0 || e.bits > 32) return PdoStatus::BadEntry;
    pdo_put_bits(out.data.data(), off, e.bits, field_value(pdo_field(e.index, e.sub), v));
    off += e.bits;
  }
  out.len = static_cast<std::uint8_t>(len);
  if (m.fd)
    out.flags = static_cast<std::uint8_t>(out.flags | CanFrame::kFd | CanFrame::kBrs);
  else
    out.flags = static_cast<std::uint8_t>(out.flags & ~(CanFrame::kFd | CanFrame::kBrs));
  return PdoStatus::Ok;
}

PdoStatus decode_pdo(const PdoMapping& m, const CanFrame& f, ProcessValues& v,
                     std::uint32_t* updated) {
  if (updated) *updated = 0;
  if (f.flags & (CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt)) return PdoStatus::BadFrame;
  if (f.fd() && !m.fd) return PdoStatus::BadFrame;
  if (m.count > kMaxPdoEntries) return PdoStatus::TooManyEntries;
  const unsigned bits = m.total_bits();
  if (bits > 8 * m.capacity_bytes()) return PdoStatus::TooLong;
  if (f.len > (f.fd() ? kFdPdoBytes : kClassicPdoBytes)) return PdoStatus::WrongLength;
  if (8u * f.len < bits) return PdoStatus::WrongLength;
  std::uint32_t mask = 0;
  unsigned off = 0;
  for (std::size_t i = 0; i < m.count; ++i) {
    const PdoEntry& e = m.entries[i];
    if (e.bits == 0 || e.bits > 32) return PdoStatus::BadEntry;
    const PdoField fld = pdo_field(e.index, e.sub);
    if (fld != PdoField::None) {
      set_field(fld, pdo_get_bits(f.data.data(), off, e.bits), v);
      mask |= field_bit(fld);
    }
    off += e.bits;
  }
  if (updated) *updated = mask;
  return PdoStatus::Ok;
}

std::uint32_t pdo_cob_id(PdoDir dir, unsigned num, std::uint8_t node) {
  if (num < 1 || num > 4) return 0;
  return (dir == PdoDir::Rx ? kRpdoBase[num - 1] : kTpdoBase[num - 1]) + node;
}

std::uint16_t pdo_comm_index(PdoDir dir, unsigned num) {
  return static_cast<std::uint16_t>((dir == PdoDir::Rx ? 0x1400u : 0x1800u) + (num - 1));
}

std::uint16_t pdo_map_index(PdoDir dir, unsigned num) {
  return static_cast<std::uint16_t>((dir == PdoDir::Rx ? 0x1600u : 0x1A00u) + (num - 1));
}

std::size_t pdo_config_writes(PdoDir dir, unsigned num, std::uint8_t node, const PdoSlot& slot,
                              SdoWrite* out, std::size_t capacity) {
  if (num < 1 || num > 4 || !valid_node_id(node)) return 0;
  const bool tx = dir == PdoDir::Tx;
  const bool inhibit = tx && slot.inhibit_100us != 0;
  const bool timer = tx && slot.event_ms != 0;
  const std::size_t need = slot.enabled ? 5u + slot.map.count + (inhibit ? 1u : 0u) + (timer ? 1u : 0u) : 1u;
  if (capacity < need || slot.map.count > kMaxPdoEntries) return 0;
  const std::uint16_t comm = pdo_comm_index(dir, num);
  const std::uint16_t map = pdo_map_index(dir, num);
  const std::uint32_t cob = pdo_cob_id(dir, num, node);
  std::size_t n = 0;
  out[n++] = SdoWrite{comm, 1, cob | 0x80000000u, 4};
  if (!slot.enabled) return n;
  out[n++] = SdoWrite{comm, 2, slot.transmission_type, 1};
  if (inhibit) out[n++] = SdoWrite{comm, 3, slot.inhibit_100us, 2};
  if (timer) out[n++] = SdoWrite{comm, 5, slot.event_ms, 2};
  out[n++] = SdoWrite{map, 0, 0, 1};
  for (std::uint8_t i = 0; i < slot.map.count; ++i)
    out[n++] = SdoWrite{map, static_cast<std::uint8_t>(i + 1), slot.map.entries[i].encoded(), 4};
  out[n++] = SdoWrite{map, 0, slot.map.count, 1};
  out[n++] = SdoWrite{comm, 1, cob, 4};
  return n;
}

PdoMapping default_rpdo1(std::int8_t mode, bool fd) {
  using namespace cia402;
  if (mode == kModeCst) return make_map(fd, {{kControlword, 0, 16}, {kTargetTorque, 0, 16}});
  return make_map(fd, {{kControlword, 0, 16}, {kTargetPosition, 0, 32}});
}

PdoMapping default_rpdo2(bool fd) {
  using namespace cia402;
  return make_map(fd, {{kVelocityOffset, 0, 32}, {kTorqueOffset, 0, 16}});
}

PdoMapping default_tpdo1(bool fd) {
  using namespace cia402;
  return make_map(fd, {{kStatusword, 0, 16}, {kPositionActual, 0, 32}});
}

PdoMapping default_tpdo2(bool fd) {
  using namespace cia402;
  return make_map(fd, {{kVelocityActual, 0, 32}, {kTorqueActual, 0, 16}});
}

const char* pdo_preset_name(PdoPreset p) {
  switch (p) {
    case PdoPreset::CspOffsets: return "csp_offsets";
    case PdoPreset::Cst: return "cst";
    case PdoPreset::CspTorque8: return "csp_torque8";
    case PdoPreset::CspVelocity8: return "csp_velocity8";
  }
  return "?";
}

bool pdo_preset_from_name(const char* name, PdoPreset& out) {
  for (const PdoPreset p : {PdoPreset::CspOffsets, PdoPreset::Cst, PdoPreset::CspTorque8, PdoPreset::CspVelocity8}) {
    const char* n = pdo_preset_name(p);
    std::size_t i = 0;
    while (n[i] != '\0' && n[i] == name[i]) ++i;
    if (n[i] == '\0' && name[i] == '\0') {
      out = p;
      return true;
    }
  }
  return false;
}

PdoLayout pdo_preset_layout(PdoPreset p, bool fd, std::int64_t cycle_period_ns) {
  using namespace cia402;
  PdoLayout l;
  auto slot = [&](std::initializer_list<PdoEntry> e, std::uint8_t type = 1) {
    PdoSlot s;
    s.enabled = true;
    s.transmission_type = type;
    s.map = make_map(fd, e);
    return s;
  };
  switch (p) {
    case PdoPreset::CspOffsets:
    case PdoPreset::Cst:
      l.rpdo[0] = slot({});
      l.rpdo[0].map = default_rpdo1(p == PdoPreset::Cst ? kModeCst : kModeCsp, fd);
      if (p == PdoPreset::CspOffsets) {
        l.rpdo[1] = slot({});
        l.rpdo[1].map = default_rpdo2(fd);
      }
      l.tpdo[0] = slot({});
      l.tpdo[0].map = default_tpdo1(fd);
      l.tpdo[1] = slot({});
      l.tpdo[1].map = default_tpdo2(fd);
      break;
    case PdoPreset::CspTorque8:
    case PdoPreset::CspVelocity8:
      if (p == PdoPreset::CspTorque8) {
        l.rpdo[0] = slot({{kTargetPosition, 0, 32}, {kTorqueOffset, 0, 16}, {kControlword, 0, 16}});
      } else {
        l.rpdo[0] = slot({{kTargetPosition, 0, 32}, {kVelocityOffset, 0, 32}});
        l.rpdo[1] = slot({{kControlword, 0, 16}}, 255);
        // Two cycles, in 100 us (rounded up): the worst case of the budget.
        const std::int64_t two = cycle_period_ns > 0 ? (2 * cycle_period_ns + 99'999) / 100'000 : 0;
        l.rpdo[1].inhibit_100us = static_cast<std::uint16_t>(two > 0xFFFF ? 0xFFFF : two);
      }
      l.tpdo[0] = slot({{kStatusword, 0, 16}, {kPositionActual, 0, 32}, {kTorqueActual, 0, 16}});
      break;
  }
  return l;
}

}  // namespace delta::canopen
