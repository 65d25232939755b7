// Simulated drive: NMT slave, boot-up, heartbeat producer, SDO server and its aborts.
#include "sim_bench.hpp"

using namespace simtest;

TEST(SimNmt, BootUpOnStartThenPreOperational) {
  Bench b({default_drive(3), default_drive(4)});
  ASSERT_EQ(b.boot.size(), 2u);
  EXPECT_EQ(b.boot[0].id, 0x703u);
  EXPECT_EQ(b.boot[0].len, 1);
  EXPECT_EQ(b.boot[0].data[0], 0x00);
  EXPECT_EQ(b.boot[1].id, 0x704u);
  EXPECT_EQ(b.set.drive(0).nmt_state(), co::NmtState::PreOperational);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::SwitchOnDisabled);
}

TEST(SimNmt, CommandsAddressOneNodeOrAll) {
  Bench b({default_drive(1), default_drive(2)});
  b.nmt(co::NmtCommand::Start, 2);
  EXPECT_EQ(b.set.drive(0).nmt_state(), co::NmtState::PreOperational);
  EXPECT_EQ(b.set.drive(1).nmt_state(), co::NmtState::Operational);
  b.nmt(co::NmtCommand::Start, 0);
  EXPECT_EQ(b.set.drive(0).nmt_state(), co::NmtState::Operational);
  b.nmt(co::NmtCommand::Stop, 1);
  EXPECT_EQ(b.set.drive(0).nmt_state(), co::NmtState::Stopped);
  // Stopped: no SDO answer.
  std::uint32_t v = 0;
  EXPECT_EQ(b.read(1, 0x1000, 0, v), 0xFFFFFFFFu);
  b.nmt(co::NmtCommand::PreOperational, 1);
  EXPECT_EQ(b.set.drive(0).nmt_state(), co::NmtState::PreOperational);
  EXPECT_EQ(b.read(1, 0x1000, 0, v), 0u);
  EXPECT_EQ(v, 0x00020192u);
}

TEST(SimNmt, ResetCommunicationRestoresCommObjectsOnly) {
  Bench b({default_drive(5)});
  ASSERT_EQ(b.write(5, 0x1017, 0, 50, 2), 0u);
  ASSERT_EQ(b.write(5, c4::kFollowingErrorWindow, 0, 1234, 4), 0u);
  const auto f = b.nmt(co::NmtCommand::ResetCommunication, 5);
  ASSERT_NE(Bench::find(f, 0x705), nullptr);
  EXPECT_EQ(Bench::find(f, 0x705)->data[0], 0x00);  // boot-up again
  EXPECT_EQ(b.read(5, 0x1017, 0), 0u);
  EXPECT_EQ(b.read(5, c4::kFollowingErrorWindow, 0), 1234u);
  b.nmt(co::NmtCommand::ResetNode, 5);
  EXPECT_EQ(b.read(5, c4::kFollowingErrorWindow, 0), 65536u);
  EXPECT_EQ(b.set.drive(0).nmt_state(), co::NmtState::PreOperational);
}

TEST(SimNmt, HeartbeatProducerFollows1017) {
  Bench b({default_drive(2)});
  EXPECT_TRUE(b.wait_ms(50).empty());  // 0x1017 = 0: silent
  ASSERT_EQ(b.write(2, 0x1017, 0, 10, 2), 0u);
  auto f = b.wait_ms(100);
  std::size_t hb = 0;
  for (const auto& x : f)
    if (x.id == 0x702) {
      ++hb;
      EXPECT_EQ(x.data[0], 0x7F);  // pre-operational
    }
  EXPECT_EQ(hb, 10u);
  b.nmt(co::NmtCommand::Start, 2);
  f = b.wait_ms(10);
  ASSERT_NE(Bench::find(f, 0x702), nullptr);
  EXPECT_EQ(Bench::find(f, 0x702)->data[0], 0x05);
}

TEST(SimNmt, InjectedHeartbeatStop) {
  auto p = default_drive(2);
  p.heartbeat_producer_ms = 10;
  p.faults.stop_heartbeat_at_s = 0.05;
  Bench b({p});
  const auto first = b.wait_ms(50);
  std::size_t n = 0;
  for (const auto& x : first) n += x.id == 0x702;
  EXPECT_EQ(n, 4u);  // at 10, 20, 30, 40 ms; none at or after the 50 ms stop
  for (const auto& x : b.wait_ms(100)) EXPECT_NE(x.id, 0x702u);
}

TEST(SimSdo, IdentityAndDeviceObjects) {
  auto p = default_drive(7);
  p.vendor_id = 0x12345678;
  Bench b({p});
  std::uint32_t v = 0;
  std::uint8_t size = 0;
  ASSERT_EQ(b.read(7, 0x1018, 0, v, &size), 0u);
  EXPECT_EQ(v, 4u);
  EXPECT_EQ(size, 1);
  EXPECT_EQ(b.read(7, 0x1018, 1), 0x12345678u);
  EXPECT_EQ(b.read(7, 0x1018, 4), 7u);  // serial defaults to the node id
  ASSERT_EQ(b.read(7, c4::kSupportedModes, 0, v, &size), 0u);
  EXPECT_EQ(size, 4);
  EXPECT_EQ(v, c4::supported_bit(8) | c4::supported_bit(10));
  EXPECT_EQ(b.read(7, c4::kRatedTorque, 0), 3200u);
  ASSERT_EQ(b.read(7, c4::kStatusword, 0, v, &size), 0u);
  EXPECT_EQ(size, 2);
  EXPECT_EQ(c4::decode_state(static_cast<std::uint16_t>(v)), c4::State::SwitchOnDisabled);
  EXPECT_EQ(b.read(7, 0x1006, 0), 2000u);
}

TEST(SimSdo, Aborts) {
  Bench b({default_drive(1)});
  std::uint32_t v = 0;
  EXPECT_EQ(b.read(1, 0x2000, 0, v), co::kAbortNoObject);
  EXPECT_EQ(b.read(1, 0x1018, 9, v), co::kAbortNoSubindex);
  EXPECT_EQ(b.write(1, 0x1000, 0, 1, 4), co::kAbortReadOnly);
  EXPECT_EQ(b.write(1, c4::kStatusword, 0, 1, 2), co::kAbortReadOnly);
  EXPECT_EQ(b.write(1, 0x1018, 0, 1, 1), co::kAbortReadOnly);    // constant
  EXPECT_EQ(b.write(1, c4::kControlword, 0, 6, 4), co::kAbortLengthMismatch);
  EXPECT_EQ(b.write(1, c4::kTargetPosition, 0, 6, 2), co::kAbortLengthMismatch);
  EXPECT_EQ(b.write(1, c4::kMaxTorque, 0, 40000, 2), co::kAbortValueRange);
  EXPECT_EQ(b.write(1, c4::kRatedTorque, 0, 0, 4), co::kAbortValueRange);
  EXPECT_EQ(b.write(1, 0x1029, 1, 3, 1), co::kAbortValueRange);
  EXPECT_EQ(b.write(1, 0x605A, 0, 3, 2), co::kAbortValueRange);
  EXPECT_EQ(b.write(1, 0x2000, 0, 1, 1), co::kAbortNoObject);
  // Mode not supported (CSV, 9) and a mode that is.
  EXPECT_EQ(b.write(1, c4::kModesOfOperation, 0, 9, 1), co::kAbortValueRange);
  EXPECT_EQ(b.write(1, c4::kModesOfOperation, 0, 10, 1), 0u);
  EXPECT_EQ(b.read(1, c4::kModesDisplay, 0), 10u);
  // An unknown command specifier (7) and a segmented download initiate.
  CanFrame bad = co::make_sdo_upload(1, 0x1000, 0);
  bad.data[0] = 0xE0;
  auto r = b.sdo(bad);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, co::SdoMsg::Kind::Abort);
  EXPECT_EQ(r->value, co::kAbortCommandSpecifier);
  EXPECT_EQ(r->index, 0x1000);
  // A short SDO frame gets no answer.
  CanFrame shortf = co::make_sdo_upload(1, 0x1000, 0);
  shortf.len = 4;
  EXPECT_TRUE(b.exchange({shortf}).empty());
}

TEST(SimSdo, WriteWithoutSizeIndicatedUsesTheObjectSize) {
  Bench b({default_drive(1)});
  CanFrame f = co::make_sdo_download(1, 0x1017, 0, 25, 2);
  f.data[0] = 0x22;  // e = 1, s = 0
  const auto r = b.sdo(f);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, co::SdoMsg::Kind::DownloadResponse);
  EXPECT_EQ(b.read(1, 0x1017, 0), 25u);
}

TEST(SimSdo, SignedObjectsRoundTrip) {
  Bench b({default_drive(1)});
  ASSERT_EQ(b.write(1, c4::kTargetPosition, 0, static_cast<std::uint32_t>(-123456), 4), 0u);
  EXPECT_EQ(static_cast<std::int32_t>(b.read(1, c4::kTargetPosition, 0)), -123456);
  ASSERT_EQ(b.write(1, c4::kTorqueOffset, 0, static_cast<std::uint16_t>(-250), 2), 0u);
  EXPECT_EQ(static_cast<std::int16_t>(b.read(1, c4::kTorqueOffset, 0)), -250);
}

TEST(SimSdo, HeartbeatConsumerEntriesMustNotRepeatANode) {
  Bench b({default_drive(1)});
  EXPECT_EQ(b.write(1, 0x1016, 1, (0x7Fu << 16) | 100, 4), 0u);
  EXPECT_EQ(b.write(1, 0x1016, 2, (0x7Fu << 16) | 200, 4), 0x06040043u);
  EXPECT_EQ(b.write(1, 0x1016, 2, (0x10u << 16) | 200, 4), 0u);
  EXPECT_EQ(b.read(1, 0x1016, 0), 2u);
}

TEST(SimSdo, InjectedAbort) {
  auto p = default_drive(1);
  p.faults.sdo_abort_index = 0x6502;
  p.faults.sdo_abort_code = 0x06060000;
  Bench b({p});
  std::uint32_t v = 0;
  EXPECT_EQ(b.read(1, 0x6502, 0, v), 0x06060000u);
  EXPECT_EQ(b.read(1, 0x1000, 0, v), 0u);
}
