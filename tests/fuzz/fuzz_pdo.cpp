// Fuzz target: the PDO codec (canopen/pdo.hpp) under arbitrary mappings and frames.
//
// Input: a mapping (fd flag, entry count 0..10, entries from a table of the CiA 402
// process objects or raw index/sub/bits), then frame records. Properties:
//  - decode_pdo never writes outside the mapping's fields (the `updated` mask names
//    only mapped known fields) and refuses a frame shorter than the mapping;
//  - for a valid mapping, decode -> encode -> decode is a fixed point: the second
//    decode gives the same values and the re-encoded frame has the mapping's length;
//  - encode_pdo of a valid mapping gives a frame a transport can send;
//  - the SDO write sequence that configures the mapping fits the capacity given.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "delta/canopen/cia402.hpp"
#include "delta/canopen/pdo.hpp"
#include "fuzz_input.hpp"

namespace {

using namespace delta::canopen;

constexpr std::uint16_t kObjects[] = {
    0x6040, 0x6060, 0x607A, 0x60FF, 0x60B1, 0x60B2, 0x6071, 0x6072,
    0x6041, 0x6061, 0x6064, 0x606C, 0x6077, 0x60F4, 0x603F, 0x0005 /* dummy u16 */,
};

PdoMapping read_mapping(delta::fuzz::Input& in) {
  PdoMapping m;
  const std::uint8_t head = in.u8();
  m.fd = (head & 0x80) != 0;
  m.count = static_cast<std::uint8_t>((head & 0x0F) % 11);  // up to 10: beyond the limit too
  const std::uint8_t stored = m.count < kMaxPdoEntries ? m.count : kMaxPdoEntries;
  for (std::size_t i = 0; i < stored; ++i) {
    const std::uint8_t sel = in.u8();
    PdoEntry& e = m.entries[i];
    if (sel & 0x80) {  // raw entry
      e.index = in.u16();
      e.sub = in.u8();
      e.bits = in.u8();
    } else {  // a process object with its natural length, or a fuzzed one
      e.index = kObjects[sel % (sizeof kObjects / sizeof kObjects[0])];
      e.sub = 0;
      const PdoField fld = pdo_field(e.index, 0);
      e.bits = (sel & 0x40) ? in.u8() : (fld == PdoField::None ? 16 : pdo_field_bits(fld));
    }
  }
  return m;
}

std::uint32_t mapped_fields(const PdoMapping& m) {
  std::uint32_t mask = 0;
  for (std::size_t i = 0; i < m.count && i < kMaxPdoEntries; ++i) {
    const PdoField f = pdo_field(m.entries[i].index, m.entries[i].sub);
    if (f != PdoField::None) mask |= field_bit(f);
  }
  return mask;
}

bool same(const ProcessValues& a, const ProcessValues& b) {
  return a.controlword == b.controlword && a.mode == b.mode && a.target_position == b.target_position &&
         a.target_velocity == b.target_velocity && a.velocity_offset == b.velocity_offset &&
         a.torque_offset == b.torque_offset && a.target_torque == b.target_torque &&
         a.max_torque == b.max_torque && a.statusword == b.statusword &&
         a.mode_display == b.mode_display && a.position_actual == b.position_actual &&
         a.velocity_actual == b.velocity_actual && a.torque_actual == b.torque_actual &&
         a.following_error == b.following_error && a.error_code == b.error_code;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  delta::fuzz::Input in(data, size);
  PdoMapping m = read_mapping(in);
  const PdoStatus vs = validate(m);
  (void)pdo_status_text(vs);
  const bool valid = vs == PdoStatus::Ok;
  if (valid) FUZZ_CHECK(m.count <= kMaxPdoEntries && m.length() <= m.capacity_bytes());

  PdoSlot slot;
  slot.enabled = true;
  slot.map = m;
  SdoWrite writes[kMaxPdoConfigWrites];
  const std::size_t nw = pdo_config_writes(PdoDir::Tx, 1 + in.u8() % 5, 3, slot, writes,
                                           in.flag() ? kMaxPdoConfigWrites : 3);
  FUZZ_CHECK(nw <= kMaxPdoConfigWrites);

  for (int k = 0; k < 16 && !in.empty(); ++k) {
    const CanFrame f = in.frame();
    ProcessValues v;
    std::uint32_t updated = 0xFFFFFFFFu;
    const PdoStatus st = decode_pdo(m, f, v, &updated);
    if (st != PdoStatus::Ok) {
      FUZZ_CHECK(updated == 0);
      continue;
    }
    FUZZ_CHECK((updated & ~mapped_fields(m)) == 0);
    FUZZ_CHECK(8u * f.len >= m.total_bits());
    if (!valid) continue;
    CanFrame g;
    FUZZ_CHECK(encode_pdo(m, v, g) == PdoStatus::Ok);
    FUZZ_CHECK(delta::fuzz::sendable(g));
    FUZZ_CHECK(g.len >= m.length());
    ProcessValues v2;
    std::uint32_t updated2 = 0;
    FUZZ_CHECK(decode_pdo(m, g, v2, &updated2) == PdoStatus::Ok);
    FUZZ_CHECK(updated2 == updated);
    FUZZ_CHECK(same(v, v2));
    CanFrame h;
    FUZZ_CHECK(encode_pdo(m, v2, h) == PdoStatus::Ok);
    FUZZ_CHECK(h.len == g.len && std::memcmp(h.data.data(), g.data.data(), g.len) == 0);
  }
  return 0;
}
