#include "delta/canopen/pdo_plan.hpp"

#include <cstddef>
#include <cstring>

namespace delta::canopen {

namespace {

struct FieldPlace {
  std::uint8_t offset = 0;
  std::uint8_t width = 0;
};

// ProcessValues has integer members only (standard layout), so offsetof is defined.
FieldPlace place_of(PdoField f) {
  auto at = [](std::size_t off, std::size_t width) {
    return FieldPlace{static_cast<std::uint8_t>(off), static_cast<std::uint8_t>(width)};
  };
  using P = ProcessValues;
  switch (f) {
    case PdoField::Controlword: return at(offsetof(P, controlword), sizeof(P::controlword));
    case PdoField::Mode: return at(offsetof(P, mode), sizeof(P::mode));
    case PdoField::TargetPosition: return at(offsetof(P, target_position), sizeof(P::target_position));
    case PdoField::TargetVelocity: return at(offsetof(P, target_velocity), sizeof(P::target_velocity));
    case PdoField::VelocityOffset: return at(offsetof(P, velocity_offset), sizeof(P::velocity_offset));
    case PdoField::TorqueOffset: return at(offsetof(P, torque_offset), sizeof(P::torque_offset));
    case PdoField::TargetTorque: return at(offsetof(P, target_torque), sizeof(P::target_torque));
    case PdoField::MaxTorque: return at(offsetof(P, max_torque), sizeof(P::max_torque));
    case PdoField::Statusword: return at(offsetof(P, statusword), sizeof(P::statusword));
    case PdoField::ModeDisplay: return at(offsetof(P, mode_display), sizeof(P::mode_display));
    case PdoField::PositionActual: return at(offsetof(P, position_actual), sizeof(P::position_actual));
    case PdoField::VelocityActual: return at(offsetof(P, velocity_actual), sizeof(P::velocity_actual));
    case PdoField::TorqueActual: return at(offsetof(P, torque_actual), sizeof(P::torque_actual));
    case PdoField::FollowingError: return at(offsetof(P, following_error), sizeof(P::following_error));
    case PdoField::ErrorCode: return at(offsetof(P, error_code), sizeof(P::error_code));
    case PdoField::None: break;
  }
  return {};
}

std::uint32_t load_field(const ProcessValues& v, const PlanEntry& e) noexcept {
  const auto* p = reinterpret_cast<const unsigned char*>(&v) + e.pv_offset;
  switch (e.pv_width) {
    case 1: { std::uint8_t x; std::memcpy(&x, p, 1); return x; }
    case 2: { std::uint16_t x; std::memcpy(&x, p, 2); return x; }
    case 4: { std::uint32_t x; std::memcpy(&x, p, 4); return x; }
    default: return 0;
  }
}

void store_field(ProcessValues& v, const PlanEntry& e, std::uint32_t raw) noexcept {
  auto* p = reinterpret_cast<unsigned char*>(&v) + e.pv_offset;
  switch (e.pv_width) {
    case 1: { const auto x = static_cast<std::uint8_t>(raw); std::memcpy(p, &x, 1); break; }
    case 2: { const auto x = static_cast<std::uint16_t>(raw); std::memcpy(p, &x, 2); break; }
    case 4: std::memcpy(p, &raw, 4); break;
    default: break;
  }
}

}  // namespace

PdoStatus compile_pdo_plan(const PdoLayout& layout, std::uint8_t node, PdoPlan& out, PdoDir* bad_dir,
                           unsigned* bad_number) {
  out = PdoPlan{};
  for (const PdoDir dir : {PdoDir::Rx, PdoDir::Tx}) {
    const auto& slots = dir == PdoDir::Rx ? layout.rpdo : layout.tpdo;
    for (unsigned k = 0; k < 4; ++k) {
      const PdoSlot& s = slots[k];
      if (!s.enabled) continue;
      PdoStatus st = validate(s.map);
      if (st == PdoStatus::Ok && s.map.count == 0) st = PdoStatus::BadEntry;
      if (st != PdoStatus::Ok) {
        if (bad_dir) *bad_dir = dir;
        if (bad_number) *bad_number = k + 1;
        return st;
      }
      PlannedPdo p;
      p.cob_id = pdo_cob_id(dir, k + 1, node);
      p.number = static_cast<std::uint8_t>(k + 1);
      p.transmission = s.transmission_type;
      p.fd = s.map.fd;
      p.event = is_event_driven(s.transmission_type);
      p.inhibit_ns = 100'000ull * s.inhibit_100us;
      p.event_ns = 1'000'000ull * s.event_ms;
      const unsigned bytes = (s.map.total_bits() + 7) / 8;
      p.mapped_bytes = static_cast<std::uint8_t>(bytes);
      p.length = static_cast<std::uint8_t>(p.fd ? fd_padded_length(bytes) : bytes);
      unsigned bit = 0;
      for (std::size_t i = 0; i < s.map.count; ++i) {
        const PdoEntry& e = s.map.entries[i];
        PlanEntry& pe = p.entries[p.count++];
        pe.field = pdo_field(e.index, e.sub);
        const FieldPlace fp = place_of(pe.field);
        pe.pv_offset = fp.offset;
        pe.pv_width = fp.width;
        pe.bit = static_cast<std::uint16_t>(bit);
        pe.bits = e.bits;
        if (bit % 8 != 0 || (e.bits != 8 && e.bits != 16 && e.bits != 32)) p.aligned = false;
        if (pe.field != PdoField::None) p.fields |= field_bit(pe.field);
        bit += e.bits;
      }
      if (dir == PdoDir::Rx) {
        out.rx[out.rx_count++] = p;
        out.rx_fields |= p.fields;
      } else {
        out.tx[out.tx_count++] = p;
        out.tx_fields |= p.fields;
      }
    }
  }
  return PdoStatus::Ok;
}

void encode_planned(const PlannedPdo& p, const ProcessValues& v, CanFrame& out) noexcept {
  out.id = p.cob_id;
  out.len = p.length;
  if (p.fd)
    out.flags = static_cast<std::uint8_t>(out.flags | CanFrame::kFd | CanFrame::kBrs);
  else
    out.flags = static_cast<std::uint8_t>(out.flags & ~(CanFrame::kFd | CanFrame::kBrs));
  std::uint8_t* d = out.data.data();
  std::memset(d, 0, p.length);
  for (std::size_t i = 0; i < p.count; ++i) {
    const PlanEntry& e = p.entries[i];
    const std::uint32_t raw = load_field(v, e);
    if (p.aligned) {
      std::uint8_t* q = d + e.bit / 8;
      switch (e.bits) {
        case 8: q[0] = static_cast<std::uint8_t>(raw); break;
        case 16: put_u16(q, static_cast<std::uint16_t>(raw)); break;
        default: put_u32(q, raw); break;
      }
    } else {
      pdo_put_bits(d, e.bit, e.bits, raw);
    }
  }
}

bool decode_planned(const PlannedPdo& p, const CanFrame& f, ProcessValues& v) noexcept {
  if ((f.flags & (CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt)) != 0) return false;
  if (f.fd() && !p.fd) return false;
  if (f.len < p.mapped_bytes || f.len > (f.fd() ? kFdPdoBytes : kClassicPdoBytes)) return false;
  const std::uint8_t* d = f.data.data();
  for (std::size_t i = 0; i < p.count; ++i) {
    const PlanEntry& e = p.entries[i];
    if (e.pv_width == 0) continue;
    std::uint32_t raw = 0;
    if (p.aligned) {
      const std::uint8_t* q = d + e.bit / 8;
      switch (e.bits) {
        case 8: raw = q[0]; break;
        case 16: raw = get_u16(q); break;
        default: raw = get_u32(q); break;
      }
    } else {
      raw = pdo_get_bits(d, e.bit, e.bits);
    }
    store_field(v, e, raw);
  }
  return true;
}

}  // namespace delta::canopen
