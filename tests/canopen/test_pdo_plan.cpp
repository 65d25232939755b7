// The named PDO layouts and the compiled encode/decode plan: the presets' exact entries,
// the plan giving the same frames as encode_pdo / decode_pdo for every preset and for
// unaligned mappings, and its refusals.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "delta/canopen/cia402.hpp"
#include "delta/canopen/pdo.hpp"
#include "delta/canopen/pdo_plan.hpp"

using namespace delta::canopen;

namespace {

std::uint32_t enc(const PdoSlot& s, std::size_t i) { return s.map.entries[i].encoded(); }

ProcessValues random_values(std::mt19937& g) {
  ProcessValues v;
  auto u16 = [&] { return static_cast<std::uint16_t>(g()); };
  auto i32 = [&] { return static_cast<std::int32_t>(g()); };
  v.controlword = u16();
  v.mode = static_cast<std::int8_t>(g());
  v.target_position = i32();
  v.target_velocity = i32();
  v.velocity_offset = i32();
  v.torque_offset = static_cast<std::int16_t>(g());
  v.target_torque = static_cast<std::int16_t>(g());
  v.max_torque = u16();
  v.statusword = u16();
  v.mode_display = static_cast<std::int8_t>(g());
  v.position_actual = i32();
  v.velocity_actual = i32();
  v.torque_actual = static_cast<std::int16_t>(g());
  v.following_error = i32();
  v.error_code = u16();
  return v;
}

bool equal(const ProcessValues& a, const ProcessValues& b) {
  return a.controlword == b.controlword && a.mode == b.mode && a.target_position == b.target_position &&
         a.target_velocity == b.target_velocity && a.velocity_offset == b.velocity_offset &&
         a.torque_offset == b.torque_offset && a.target_torque == b.target_torque && a.max_torque == b.max_torque &&
         a.statusword == b.statusword && a.mode_display == b.mode_display &&
         a.position_actual == b.position_actual && a.velocity_actual == b.velocity_actual &&
         a.torque_actual == b.torque_actual && a.following_error == b.following_error && a.error_code == b.error_code;
}

bool same_mapped(const PdoMapping& m, const ProcessValues& a, const ProcessValues& b) {
  // Compare through the old encoder: same frame for the mapped fields.
  CanFrame fa, fb;
  EXPECT_EQ(encode_pdo(m, a, fa), PdoStatus::Ok);
  EXPECT_EQ(encode_pdo(m, b, fb), PdoStatus::Ok);
  return fa.len == fb.len && std::memcmp(fa.data.data(), fb.data.data(), fa.len) == 0;
}

}  // namespace

TEST(PdoPresets, NamesAreExactAndRoundTrip) {
  for (const char* n : {"csp_offsets", "cst", "csp_torque8", "csp_velocity8"}) {
    PdoPreset p{};
    ASSERT_TRUE(pdo_preset_from_name(n, p)) << n;
    EXPECT_STREQ(pdo_preset_name(p), n);
  }
  PdoPreset p{};
  EXPECT_FALSE(pdo_preset_from_name("csp_torque", p));
  EXPECT_FALSE(pdo_preset_from_name("CSP_TORQUE8", p));
  EXPECT_FALSE(pdo_preset_from_name("csp_torque88", p));
  EXPECT_FALSE(pdo_preset_from_name("", p));
}

TEST(PdoPresets, OffsetsAndCstAreTheDefaultLayouts) {
  const PdoLayout o = pdo_preset_layout(PdoPreset::CspOffsets, false, 4'000'000);
  const PdoLayout c = pdo_preset_layout(PdoPreset::Cst, false, 4'000'000);
  EXPECT_EQ(enc(o.rpdo[0], 0), 0x60400010u);
  EXPECT_EQ(enc(o.rpdo[0], 1), 0x607A0020u);
  EXPECT_EQ(enc(o.rpdo[1], 0), 0x60B10020u);
  EXPECT_EQ(enc(o.rpdo[1], 1), 0x60B20010u);
  EXPECT_EQ(enc(o.tpdo[0], 1), 0x60640020u);
  EXPECT_EQ(enc(o.tpdo[1], 0), 0x606C0020u);
  EXPECT_FALSE(o.rpdo[2].enabled);
  EXPECT_EQ(enc(c.rpdo[0], 1), 0x60710010u);
  EXPECT_FALSE(c.rpdo[1].enabled);
  EXPECT_TRUE(c.tpdo[1].enabled);
  for (const PdoLayout* l : {&o, &c})
    for (const auto& s : l->rpdo) EXPECT_EQ(s.transmission_type, 1u);
}

TEST(PdoPresets, EightByteLayouts) {
  const PdoLayout t = pdo_preset_layout(PdoPreset::CspTorque8, false, 2'000'000);
  ASSERT_TRUE(t.rpdo[0].enabled);
  EXPECT_EQ(t.rpdo[0].map.count, 3u);
  EXPECT_EQ(enc(t.rpdo[0], 0), 0x607A0020u);  // target position
  EXPECT_EQ(enc(t.rpdo[0], 1), 0x60B20010u);  // torque offset
  EXPECT_EQ(enc(t.rpdo[0], 2), 0x60400010u);  // controlword
  EXPECT_EQ(t.rpdo[0].map.length(), 8u);
  EXPECT_EQ(t.rpdo[0].transmission_type, 1u);
  EXPECT_FALSE(t.rpdo[1].enabled);
  EXPECT_EQ(enc(t.tpdo[0], 0), 0x60410010u);
  EXPECT_EQ(enc(t.tpdo[0], 1), 0x60640020u);
  EXPECT_EQ(enc(t.tpdo[0], 2), 0x60770010u);
  EXPECT_EQ(t.tpdo[0].map.length(), 8u);
  EXPECT_FALSE(t.tpdo[1].enabled);

  const PdoLayout v = pdo_preset_layout(PdoPreset::CspVelocity8, false, 2'000'000);
  EXPECT_EQ(enc(v.rpdo[0], 0), 0x607A0020u);
  EXPECT_EQ(enc(v.rpdo[0], 1), 0x60B10020u);
  EXPECT_EQ(v.rpdo[0].transmission_type, 1u);
  ASSERT_TRUE(v.rpdo[1].enabled);
  EXPECT_EQ(v.rpdo[1].map.count, 1u);
  EXPECT_EQ(enc(v.rpdo[1], 0), 0x60400010u);
  EXPECT_EQ(v.rpdo[1].transmission_type, 255u);
  EXPECT_EQ(v.rpdo[1].inhibit_100us, 40u);  // two 2 ms cycles
  EXPECT_EQ(pdo_preset_layout(PdoPreset::CspVelocity8, false, 1'000'000).rpdo[1].inhibit_100us, 20u);
  EXPECT_EQ(pdo_preset_layout(PdoPreset::CspVelocity8, false, 250'050).rpdo[1].inhibit_100us, 6u);  // rounded up
  EXPECT_EQ(enc(v.tpdo[0], 2), 0x60770010u);
  EXPECT_TRUE(pdo_preset_layout(PdoPreset::CspTorque8, true, 1'000'000).rpdo[0].map.fd);
}

TEST(PdoPlan, EncodesAndDecodesLikeThePerCallCodecs) {
  std::mt19937 g(7);
  for (const PdoPreset p : {PdoPreset::CspOffsets, PdoPreset::Cst, PdoPreset::CspTorque8, PdoPreset::CspVelocity8})
    for (const bool fd : {false, true}) {
      const PdoLayout l = pdo_preset_layout(p, fd, 2'000'000);
      PdoPlan plan;
      ASSERT_EQ(compile_pdo_plan(l, 5, plan), PdoStatus::Ok);
      std::size_t k = 0;
      for (unsigned n = 0; n < 4; ++n) {
        if (!l.rpdo[n].enabled) continue;
        const PlannedPdo& pp = plan.rx[k++];
        EXPECT_EQ(pp.number, n + 1);
        EXPECT_EQ(pp.cob_id, pdo_cob_id(PdoDir::Rx, n + 1, 5));
        for (int rep = 0; rep < 50; ++rep) {
          const ProcessValues v = random_values(g);
          CanFrame a, b;
          a.id = pp.cob_id;
          ASSERT_EQ(encode_pdo(l.rpdo[n].map, v, a), PdoStatus::Ok);
          encode_planned(pp, v, b);
          EXPECT_EQ(a.id, b.id);
          EXPECT_EQ(a.len, b.len);
          EXPECT_EQ(a.flags, b.flags);
          EXPECT_EQ(std::memcmp(a.data.data(), b.data.data(), a.len), 0);
        }
      }
      EXPECT_EQ(k, plan.rx_count);
      k = 0;
      for (unsigned n = 0; n < 4; ++n) {
        if (!l.tpdo[n].enabled) continue;
        const PlannedPdo& pp = plan.tx[k++];
        for (int rep = 0; rep < 50; ++rep) {
          const ProcessValues v = random_values(g);
          CanFrame f;
          f.id = pp.cob_id;
          ASSERT_EQ(encode_pdo(l.tpdo[n].map, v, f), PdoStatus::Ok);
          ProcessValues a = random_values(g), b = a;
          ASSERT_EQ(decode_pdo(l.tpdo[n].map, f, a), PdoStatus::Ok);
          ASSERT_TRUE(decode_planned(pp, f, b));
          EXPECT_TRUE(equal(a, b));
          EXPECT_TRUE(same_mapped(l.tpdo[n].map, a, v));
        }
      }
      EXPECT_EQ(k, plan.tx_count);
    }
}

TEST(PdoPlan, FieldsMappedAreKnown) {
  PdoPlan plan;
  ASSERT_EQ(compile_pdo_plan(pdo_preset_layout(PdoPreset::CspTorque8, false, 2'000'000), 1, plan), PdoStatus::Ok);
  EXPECT_TRUE(plan.sends(PdoField::TorqueOffset));
  EXPECT_FALSE(plan.sends(PdoField::VelocityOffset));
  EXPECT_TRUE(plan.receives(PdoField::TorqueActual));
  EXPECT_FALSE(plan.receives(PdoField::VelocityActual));
  ASSERT_EQ(compile_pdo_plan(pdo_preset_layout(PdoPreset::CspVelocity8, false, 2'000'000), 1, plan), PdoStatus::Ok);
  EXPECT_TRUE(plan.sends(PdoField::VelocityOffset));
  EXPECT_FALSE(plan.sends(PdoField::TorqueOffset));
  EXPECT_FALSE(plan.rx[0].event);
  EXPECT_TRUE(plan.rx[1].event);
  EXPECT_EQ(plan.rx[1].inhibit_ns, 4'000'000u);
}

TEST(PdoPlan, UnalignedAndDummyEntriesPackBitByBit) {
  PdoLayout l;
  l.tpdo[0].enabled = true;
  l.tpdo[0].map.add(0x0005, 0, 4);   // a dummy UNSIGNED8 entry cut to 4 bits: padding
  l.tpdo[0].map.add(0x6041, 0, 16);  // statusword at bit 4
  l.tpdo[0].map.add(0x2000, 1, 3);   // a vendor object: skipped on receive
  l.tpdo[0].map.add(0x6064, 0, 32);  // position at bit 23
  PdoPlan plan;
  ASSERT_EQ(compile_pdo_plan(l, 2, plan), PdoStatus::Ok);
  ASSERT_EQ(plan.tx_count, 1u);
  EXPECT_FALSE(plan.tx[0].aligned);
  EXPECT_EQ(plan.tx[0].mapped_bytes, 7u);
  std::mt19937 g(3);
  for (int rep = 0; rep < 100; ++rep) {
    const ProcessValues v = random_values(g);
    CanFrame a, b;
    ASSERT_EQ(encode_pdo(l.tpdo[0].map, v, a), PdoStatus::Ok);
    encode_planned(plan.tx[0], v, b);
    ASSERT_EQ(a.len, b.len);
    EXPECT_EQ(std::memcmp(a.data.data(), b.data.data(), a.len), 0);
    for (std::size_t i = 0; i < a.len; ++i) a.data[i] = static_cast<std::uint8_t>(g());
    ProcessValues x{}, y{};
    ASSERT_EQ(decode_pdo(l.tpdo[0].map, a, x), PdoStatus::Ok);
    ASSERT_TRUE(decode_planned(plan.tx[0], a, y));
    EXPECT_EQ(x.statusword, y.statusword);
    EXPECT_EQ(x.position_actual, y.position_actual);
  }
}

TEST(PdoPlan, RefusesWhatTheCodecsRefuse) {
  PdoPlan plan;
  ASSERT_EQ(compile_pdo_plan(pdo_preset_layout(PdoPreset::CspTorque8, false, 2'000'000), 3, plan), PdoStatus::Ok);
  const PlannedPdo& t = plan.tx[0];
  CanFrame f;
  f.id = t.cob_id;
  f.len = 8;
  ProcessValues v;
  v.statusword = 0x1234;
  EXPECT_TRUE(decode_planned(t, f, v));
  EXPECT_EQ(v.statusword, 0u);
  v.statusword = 0x1234;
  f.len = 7;  // shorter than mapped
  EXPECT_FALSE(decode_planned(t, f, v));
  EXPECT_EQ(v.statusword, 0x1234u);
  f.len = 8;
  f.flags = CanFrame::kRtr;
  EXPECT_FALSE(decode_planned(t, f, v));
  f.flags = CanFrame::kFd;  // FD frame for a classic mapping
  EXPECT_FALSE(decode_planned(t, f, v));

  PdoLayout bad;
  bad.rpdo[2].enabled = true;  // enabled, no entries
  PdoDir dir = PdoDir::Tx;
  unsigned num = 0;
  EXPECT_EQ(compile_pdo_plan(bad, 1, plan, &dir, &num), PdoStatus::BadEntry);
  EXPECT_EQ(dir, PdoDir::Rx);
  EXPECT_EQ(num, 3u);
  bad.rpdo[2].map.add(0x607A, 0, 32);
  bad.rpdo[2].map.add(0x60B1, 0, 32);
  bad.rpdo[2].map.add(0x6040, 0, 16);  // 80 bits in a classic frame
  EXPECT_EQ(compile_pdo_plan(bad, 1, plan, &dir, &num), PdoStatus::TooLong);
}
