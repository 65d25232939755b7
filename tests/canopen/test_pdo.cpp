// PDO mapping, encode/decode and the configuration SDO sequence.
#include <gtest/gtest.h>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/canopen/pdo.hpp"

using namespace delta::canopen;

TEST(Pdo, DefaultLayouts) {
  const PdoMapping csp = default_rpdo1(cia402::kModeCsp);
  ASSERT_EQ(csp.count, 2);
  EXPECT_EQ(csp.entries[0].encoded(), 0x60400010u);
  EXPECT_EQ(csp.entries[1].encoded(), 0x607A0020u);
  EXPECT_EQ(csp.length(), 6);
  const PdoMapping cst = default_rpdo1(cia402::kModeCst);
  EXPECT_EQ(cst.entries[1].encoded(), 0x60710010u);
  EXPECT_EQ(cst.length(), 4);
  EXPECT_EQ(default_rpdo2().entries[0].encoded(), 0x60B10020u);
  EXPECT_EQ(default_rpdo2().entries[1].encoded(), 0x60B20010u);
  EXPECT_EQ(default_tpdo1().entries[0].encoded(), 0x60410010u);
  EXPECT_EQ(default_tpdo1().entries[1].encoded(), 0x60640020u);
  EXPECT_EQ(default_tpdo2().entries[0].encoded(), 0x606C0020u);
  EXPECT_EQ(default_tpdo2().entries[1].encoded(), 0x60770010u);
  for (const auto& m : {csp, cst, default_rpdo2(), default_tpdo1(), default_tpdo2()})
    EXPECT_EQ(validate(m), PdoStatus::Ok);
}

TEST(Pdo, EncodeBytesOnTheWire) {
  ProcessValues v;
  v.controlword = 0x000F;
  v.target_position = -2;  // 0xFFFFFFFE
  CanFrame f;
  ASSERT_EQ(encode_pdo(default_rpdo1(cia402::kModeCsp), v, f), PdoStatus::Ok);
  ASSERT_EQ(f.len, 6);
  const std::uint8_t want[6] = {0x0F, 0x00, 0xFE, 0xFF, 0xFF, 0xFF};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f.data[i], want[i]) << i;
  EXPECT_FALSE(f.fd());
}

TEST(Pdo, RoundTripEveryKnownFieldInOneFdPdo) {
  PdoMapping m;
  m.fd = true;
  // 8 entries: 16+32+32+16+16+8+32+16 = 168 bits = 21 bytes
  m.add(cia402::kControlword, 0, 16);
  m.add(cia402::kTargetPosition, 0, 32);
  m.add(cia402::kVelocityOffset, 0, 32);
  m.add(cia402::kTorqueOffset, 0, 16);
  m.add(cia402::kTargetTorque, 0, 16);
  m.add(cia402::kModesOfOperation, 0, 8);
  m.add(0x60FF, 0, 32);
  m.add(cia402::kMaxTorque, 0, 16);
  ASSERT_EQ(validate(m), PdoStatus::Ok);
  EXPECT_FALSE(m.add(cia402::kStatusword, 0, 16));  // ninth entry refused
  ProcessValues in;
  in.controlword = 0x1F;
  in.target_position = -123456789;
  in.velocity_offset = 987654;
  in.torque_offset = -321;
  in.target_torque = 1000;
  in.mode = -3;
  in.target_velocity = -77;
  in.max_torque = 2500;
  CanFrame f;
  ASSERT_EQ(encode_pdo(m, in, f), PdoStatus::Ok);
  EXPECT_TRUE(f.fd());
  EXPECT_EQ(f.len, 24);  // 21 bytes padded to the FD length 24
  ProcessValues out;
  std::uint32_t updated = 0;
  ASSERT_EQ(decode_pdo(m, f, out, &updated), PdoStatus::Ok);
  EXPECT_EQ(out.controlword, in.controlword);
  EXPECT_EQ(out.target_position, in.target_position);
  EXPECT_EQ(out.velocity_offset, in.velocity_offset);
  EXPECT_EQ(out.torque_offset, in.torque_offset);
  EXPECT_EQ(out.target_torque, in.target_torque);
  EXPECT_EQ(out.mode, in.mode);
  EXPECT_EQ(out.target_velocity, in.target_velocity);
  EXPECT_EQ(out.max_torque, in.max_torque);
  EXPECT_TRUE(updated & field_bit(PdoField::TargetPosition));
  EXPECT_FALSE(updated & field_bit(PdoField::Statusword));
}

TEST(Pdo, FeedbackRoundTripAndUnmappedFieldsUntouched) {
  PdoMapping m;
  m.add(cia402::kStatusword, 0, 16);
  m.add(cia402::kTorqueActual, 0, 16);
  m.add(cia402::kModesDisplay, 0, 8);
  m.add(0x60F4, 0, 32);  // following error actual; 16+16+8+32 = 72 bits
  EXPECT_EQ(validate(m), PdoStatus::TooLong);  // 9 bytes do not fit a classic frame
  m.fd = true;
  ASSERT_EQ(validate(m), PdoStatus::Ok);
  ProcessValues in;
  in.statusword = 0x1637;
  in.torque_actual = -999;
  in.mode_display = 8;
  in.following_error = -4242;
  CanFrame f;
  ASSERT_EQ(encode_pdo(m, in, f), PdoStatus::Ok);
  EXPECT_EQ(f.len, 12);
  ProcessValues out;
  out.position_actual = 777;  // not mapped: must survive
  ASSERT_EQ(decode_pdo(m, f, out), PdoStatus::Ok);
  EXPECT_EQ(out.statusword, 0x1637);
  EXPECT_EQ(out.torque_actual, -999);
  EXPECT_EQ(out.mode_display, 8);
  EXPECT_EQ(out.following_error, -4242);
  EXPECT_EQ(out.position_actual, 777);
}

TEST(Pdo, BitGranularAndDummyEntries) {
  PdoMapping m;
  m.add(0x2000, 1, 4);  // vendor object, 4 bits: padding on the wire
  m.add(cia402::kStatusword, 0, 16);
  m.add(0x0005, 0, 4);  // dummy entry (UNSIGNED8 type, 4 bits)
  ASSERT_EQ(validate(m), PdoStatus::Ok);
  EXPECT_EQ(m.length(), 3);
  ProcessValues in;
  in.statusword = 0xABCD;
  CanFrame f;
  ASSERT_EQ(encode_pdo(m, in, f), PdoStatus::Ok);
  // statusword starts at bit 4
  EXPECT_EQ(f.data[0], 0xD0);
  EXPECT_EQ(f.data[1], 0xBC);
  EXPECT_EQ(f.data[2], 0x0A);
  ProcessValues out;
  ASSERT_EQ(decode_pdo(m, f, out), PdoStatus::Ok);
  EXPECT_EQ(out.statusword, 0xABCD);
}

TEST(Pdo, InvalidMappingsAndFrames) {
  PdoMapping bad;
  bad.add(cia402::kStatusword, 0, 8);  // statusword is 16 bits
  EXPECT_EQ(validate(bad), PdoStatus::BadEntry);
  PdoMapping zero;
  zero.add(0x2000, 0, 0);
  EXPECT_EQ(validate(zero), PdoStatus::BadEntry);
  PdoMapping big;
  big.add(cia402::kTargetPosition, 0, 32);
  big.add(cia402::kVelocityOffset, 0, 32);
  big.add(cia402::kControlword, 0, 16);
  EXPECT_EQ(validate(big), PdoStatus::TooLong);
  CanFrame f;
  EXPECT_EQ(encode_pdo(big, ProcessValues{}, f), PdoStatus::TooLong);

  const PdoMapping t1 = default_tpdo1();
  ProcessValues v;
  CanFrame ok;
  ASSERT_EQ(encode_pdo(t1, v, ok), PdoStatus::Ok);
  CanFrame shortf = ok;
  shortf.len = 5;
  EXPECT_EQ(decode_pdo(t1, shortf, v), PdoStatus::WrongLength);
  CanFrame longer = ok;
  longer.len = 8;  // surplus bytes are allowed
  EXPECT_EQ(decode_pdo(t1, longer, v), PdoStatus::Ok);
  CanFrame rtr = ok;
  rtr.flags = CanFrame::kRtr;
  EXPECT_EQ(decode_pdo(t1, rtr, v), PdoStatus::BadFrame);
  CanFrame fd = ok;
  fd.flags = CanFrame::kFd;
  EXPECT_EQ(decode_pdo(t1, fd, v), PdoStatus::BadFrame);  // FD frame for a classic mapping
  CanFrame oversize = ok;
  oversize.len = 9;  // impossible classic length
  EXPECT_EQ(decode_pdo(t1, oversize, v), PdoStatus::WrongLength);
}

TEST(Pdo, ConfigurationSequenceFollowsCia301) {
  PdoSlot s;
  s.enabled = true;
  s.map = default_rpdo1(cia402::kModeCsp);
  SdoWrite w[kMaxPdoConfigWrites];
  const std::size_t n = pdo_config_writes(PdoDir::Rx, 1, 3, s, w, kMaxPdoConfigWrites);
  ASSERT_EQ(n, 7u);
  // 1. disable: COB-ID with bit 31
  EXPECT_EQ(w[0].index, 0x1400);
  EXPECT_EQ(w[0].sub, 1);
  EXPECT_EQ(w[0].value, 0x80000203u);
  EXPECT_EQ(w[0].size, 4);
  // 2. transmission type 1 (synchronous)
  EXPECT_EQ(w[1].index, 0x1400);
  EXPECT_EQ(w[1].sub, 2);
  EXPECT_EQ(w[1].value, 1u);
  EXPECT_EQ(w[1].size, 1);
  // 3. clear the mapping count
  EXPECT_EQ(w[2].index, 0x1600);
  EXPECT_EQ(w[2].sub, 0);
  EXPECT_EQ(w[2].value, 0u);
  // 4. entries
  EXPECT_EQ(w[3].sub, 1);
  EXPECT_EQ(w[3].value, 0x60400010u);
  EXPECT_EQ(w[4].sub, 2);
  EXPECT_EQ(w[4].value, 0x607A0020u);
  // 5. count, 6. enable
  EXPECT_EQ(w[5].index, 0x1600);
  EXPECT_EQ(w[5].sub, 0);
  EXPECT_EQ(w[5].value, 2u);
  EXPECT_EQ(w[6].index, 0x1400);
  EXPECT_EQ(w[6].value, 0x203u);

  PdoSlot t;
  t.enabled = true;
  t.map = default_tpdo2();
  const std::size_t m = pdo_config_writes(PdoDir::Tx, 2, 3, t, w, kMaxPdoConfigWrites);
  ASSERT_EQ(m, 7u);
  EXPECT_EQ(w[0].index, 0x1801);
  EXPECT_EQ(w[0].value, 0x80000283u);
  EXPECT_EQ(w[2].index, 0x1A01);

  PdoSlot off;  // disabled slot: only the COB-ID with bit 31
  const std::size_t k = pdo_config_writes(PdoDir::Tx, 4, 3, off, w, kMaxPdoConfigWrites);
  ASSERT_EQ(k, 1u);
  EXPECT_EQ(w[0].index, 0x1803);
  EXPECT_EQ(w[0].value, 0x80000483u);

  EXPECT_EQ(pdo_config_writes(PdoDir::Rx, 5, 3, s, w, kMaxPdoConfigWrites), 0u);  // no RPDO5 here
  EXPECT_EQ(pdo_config_writes(PdoDir::Rx, 1, 0, s, w, kMaxPdoConfigWrites), 0u);  // node 0
  EXPECT_EQ(pdo_config_writes(PdoDir::Rx, 1, 3, s, w, 3), 0u);                    // no room
}
