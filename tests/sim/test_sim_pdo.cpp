// Simulated drive: PDO mapping rules, SYNC-synchronous RPDOs, TPDO content.
#include <cmath>
#include <numbers>

#include "sim_bench.hpp"

using namespace simtest;

namespace {
constexpr std::uint32_t kInvalid = 0x80000000u;
}

TEST(SimPdo, MappingOnlyWhilePdoInvalidAndCountZero) {
  Bench b({default_drive(1)});
  // TPDO1 is valid by default: its mapping may not change.
  EXPECT_EQ(b.write(1, 0x1A00, 0, 0, 1), co::kAbortUnsupportedAccess);
  EXPECT_EQ(b.write(1, 0x1A00, 1, 0x60640020, 4), co::kAbortUnsupportedAccess);
  ASSERT_EQ(b.write(1, 0x1800, 1, 0x181 | kInvalid, 4), 0u);
  // Count still 1: entries are locked.
  EXPECT_EQ(b.write(1, 0x1A00, 1, 0x60640020, 4), co::kAbortUnsupportedAccess);
  ASSERT_EQ(b.write(1, 0x1A00, 0, 0, 1), 0u);
  EXPECT_EQ(b.write(1, 0x1A00, 1, 0x60640020, 4), 0u);
  // Not mappable: no object, wrong direction, wrong bit length, not mappable at all.
  EXPECT_EQ(b.write(1, 0x1A00, 2, 0x20000020, 4), co::kAbortNoMap);
  EXPECT_EQ(b.write(1, 0x1A00, 2, 0x60400010, 4), co::kAbortNoMap);   // controlword: RPDO only
  EXPECT_EQ(b.write(1, 0x1A00, 2, 0x60640010, 4), co::kAbortNoMap);   // 32-bit object as 16
  EXPECT_EQ(b.write(1, 0x1A00, 2, 0x60650020, 4), co::kAbortNoMap);   // window: SDO only
  EXPECT_EQ(b.write(1, 0x1600 + 0, 1, 0x60410010, 4), co::kAbortUnsupportedAccess);  // RPDO1 valid
  // Too many bits: 0x6064 (32) + 0x606C (32) + 0x6041 (16) = 80 > 64.
  ASSERT_EQ(b.write(1, 0x1A00, 2, 0x606C0020, 4), 0u);
  ASSERT_EQ(b.write(1, 0x1A00, 3, 0x60410010, 4), 0u);
  EXPECT_EQ(b.write(1, 0x1A00, 0, 3, 1), co::kAbortMapLength);
  EXPECT_EQ(b.write(1, 0x1A00, 0, 9, 1), co::kAbortMapLength);
  // An entry left behind that does not resolve is refused when counted.
  EXPECT_EQ(b.write(1, 0x1A00, 0, 2, 1), 0u);
  EXPECT_EQ(b.read(1, 0x1A00, 0), 2u);
}

TEST(SimPdo, CobIdChangesOnlyWhileInvalid) {
  Bench b({default_drive(1)});
  EXPECT_EQ(b.write(1, 0x1800, 1, 0x40000191, 4), co::kAbortValueRange);  // valid, other id
  EXPECT_EQ(b.write(1, 0x1800, 1, 0x40000181, 4), 0u);                    // same id: fine
  EXPECT_EQ(b.write(1, 0x1800, 1, 0x191 | kInvalid, 4), 0u);              // invalidate + change
  EXPECT_EQ(b.write(1, 0x1800, 1, 0x40000191, 4), 0u);                    // validate the new id
  EXPECT_EQ(b.write(1, 0x1801, 1, 0x20000281, 4), co::kAbortValueRange);  // 29-bit frames
  EXPECT_EQ(b.write(1, 0x1801, 1, 0x080, 4), co::kAbortValueRange);       // the SYNC id
  EXPECT_EQ(b.write(1, 0x1801, 2, 241, 1), co::kAbortValueRange);         // reserved type
  EXPECT_EQ(b.write(1, 0x1801, 2, 252, 1), co::kAbortValueRange);         // RTR only
  EXPECT_EQ(b.write(1, 0x1401, 2, 255, 1), 0u);
  EXPECT_EQ(b.write(1, 0x1800, 3, 10, 2), co::kAbortValueRange);  // inhibit while valid
  std::uint32_t v = 0;
  EXPECT_EQ(b.read(1, 0x1800, 4, v), co::kAbortNoSubindex);
}

TEST(SimPdo, NoPdoOutsideOperational) {
  Bench b({default_drive(1)});
  EXPECT_TRUE(b.sync().empty());  // pre-operational: SYNC but no TPDO
  b.nmt(co::NmtCommand::Start);
  const auto f = b.sync();
  ASSERT_EQ(f.size(), 1u);  // default TPDO1: statusword
  EXPECT_EQ(f[0].id, 0x181u);
  EXPECT_EQ(f[0].len, 2);
  EXPECT_EQ(c4::decode_state(co::get_u16(&f[0].data[0])), c4::State::SwitchOnDisabled);
}

TEST(SimPdo, TpdoContentFollowsTheMapping) {
  auto p = default_drive(2);
  p.zero_offset_counts = 1000;
  p.direction = -1;
  sd::InertiaAxis ax;
  ax.q0 = 0.25;    // rad
  ax.qd0 = -1.5;   // rad/s (free motion, no torque: constant velocity)
  Bench b({p}, sd::Advance::LockStep, {ax});
  b.map_standard(2);
  b.map_pdo(2, false, 2, {0x60610008, 0x60F40020, 0x10010008}, 2);  // every 2nd SYNC
  b.nmt(co::NmtCommand::Start);
  const double k = -1.0 * 10.0 * 131072.0 / (2.0 * std::numbers::pi);
  auto f = b.sync();
  const CanFrame* t1 = Bench::find(f, 0x182);
  const CanFrame* t2 = Bench::find(f, 0x282);
  ASSERT_NE(t1, nullptr);
  ASSERT_NE(t2, nullptr);
  EXPECT_EQ(Bench::find(f, 0x382), nullptr);
  EXPECT_EQ(t1->len, 6);
  EXPECT_EQ(t2->len, 6);
  EXPECT_EQ(co::get_i32(&t1->data[2]), static_cast<std::int32_t>(std::llround(1000 + k * 0.25)));
  EXPECT_EQ(co::get_i32(&t2->data[0]), static_cast<std::int32_t>(std::llround(k * -1.5)));
  EXPECT_EQ(co::get_i16(&t2->data[4]), 0);
  // After one cycle (lock-step: 2 ms of motion per SYNC) the position has moved.
  f = b.sync();
  t1 = Bench::find(f, 0x182);
  ASSERT_NE(t1, nullptr);
  EXPECT_EQ(co::get_i32(&t1->data[2]),
            static_cast<std::int32_t>(std::llround(1000 + k * (0.25 - 1.5 * 0.002))));
  const CanFrame* t3 = Bench::find(f, 0x382);
  ASSERT_NE(t3, nullptr);
  EXPECT_EQ(t3->len, 6);
  EXPECT_EQ(static_cast<std::int8_t>(t3->data[0]), 0);
  EXPECT_EQ(Bench::find(b.sync(), 0x382), nullptr);
  EXPECT_NE(Bench::find(b.sync(), 0x382), nullptr);
}

TEST(SimPdo, RpdoTakesEffectAtTheNextSync) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  b.nmt(co::NmtCommand::Start);
  b.sync();
  b.exchange({Bench::rpdo1(1, c4::kCwShutdown, 0)});
  EXPECT_EQ(b.set.drive(0).state(), c4::State::SwitchOnDisabled);  // not yet
  EXPECT_EQ(b.read(1, c4::kControlword, 0), 0u);
  auto f = b.sync();
  // The TPDO of this SYNC still shows the old state: actual values are sampled first.
  ASSERT_NE(Bench::find(f, 0x181), nullptr);
  EXPECT_EQ(c4::decode_state(co::get_u16(&Bench::find(f, 0x181)->data[0])), c4::State::SwitchOnDisabled);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::ReadyToSwitchOn);
  f = b.sync();
  EXPECT_EQ(c4::decode_state(co::get_u16(&Bench::find(f, 0x181)->data[0])), c4::State::ReadyToSwitchOn);
  // Only the last RPDO before the SYNC counts.
  b.exchange({Bench::rpdo1(1, c4::kCwSwitchOn, 0), Bench::rpdo1(1, c4::kCwDisableVoltage, 0)});
  b.sync();
  EXPECT_EQ(b.set.drive(0).state(), c4::State::SwitchOnDisabled);
}

TEST(SimPdo, EventDrivenRpdoActsAtOnce) {
  Bench b({default_drive(1)});
  b.map_pdo(1, true, 0, {0x60400010}, 255);
  b.nmt(co::NmtCommand::Start);
  b.exchange({Bench::rpdo1(1, c4::kCwShutdown, 0)});
  EXPECT_EQ(b.set.drive(0).state(), c4::State::ReadyToSwitchOn);
}

TEST(SimPdo, ShortRpdoIsDroppedWithEmcy) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  b.nmt(co::NmtCommand::Start);
  CanFrame f = Bench::rpdo1(1, c4::kCwShutdown, 0);
  f.len = 4;
  const auto out = b.exchange({f});
  const CanFrame* e = Bench::find(out, 0x081);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(co::parse_emcy(*e)->error_code, 0x8210);
  b.sync();
  EXPECT_EQ(b.set.drive(0).state(), c4::State::SwitchOnDisabled);
  EXPECT_EQ(b.set.drive(0).counters().rpdo_length_errors, 1u);
}

TEST(SimPdo, EventTimerTpdo) {
  Bench b({default_drive(1)});
  ASSERT_EQ(b.write(1, 0x1800, 1, 0x181 | kInvalid, 4), 0u);
  ASSERT_EQ(b.write(1, 0x1800, 2, 255, 1), 0u);
  ASSERT_EQ(b.write(1, 0x1800, 5, 10, 2), 0u);
  ASSERT_EQ(b.write(1, 0x1800, 1, 0x40000181, 4), 0u);
  b.nmt(co::NmtCommand::Start);
  std::size_t n = 0;
  for (const auto& f : b.wait_ms(100)) n += f.id == 0x181;
  EXPECT_EQ(n, 10u);
  EXPECT_TRUE(b.sync().empty());  // not a synchronous PDO any more
}

TEST(SimPdo, FdPdosOnRequest) {
  auto p = default_drive(1);
  p.fd_pdos = true;
  Bench b({p});
  b.map_standard(1);
  b.nmt(co::NmtCommand::Start);
  // An FD RPDO is taken like a classic one.
  CanFrame r = Bench::rpdo1(1, c4::kCwShutdown, 0);
  r.flags = CanFrame::kFd | CanFrame::kBrs;
  b.exchange({r});
  const auto f = b.sync();
  const CanFrame* t1 = Bench::find(f, 0x181);
  ASSERT_NE(t1, nullptr);
  EXPECT_TRUE(t1->fd());
  EXPECT_NE(t1->flags & CanFrame::kBrs, 0);
  EXPECT_EQ(t1->len, 6);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::ReadyToSwitchOn);
  // Everything else stays classic.
  std::uint32_t v = 0;
  EXPECT_EQ(b.read(1, 0x1000, 0, v), 0u);
}

TEST(SimPdo, EventDrivenTpdoOnChangeNotSoonerThanItsInhibitTime) {
  Bench b({default_drive(1)});
  // TPDO1 = statusword, event-driven, inhibit 10 ms, no event timer.
  ASSERT_EQ(b.write(1, 0x1800, 1, 0x181 | kInvalid, 4), 0u);
  ASSERT_EQ(b.write(1, 0x1800, 2, 255, 1), 0u);
  ASSERT_EQ(b.write(1, 0x1800, 3, 100, 2), 0u);
  ASSERT_EQ(b.write(1, 0x1800, 1, 0x40000181, 4), 0u);
  std::vector<std::pair<int, CanFrame>> seen;  // (ms, frame)
  int ms = 0;
  auto note = [&](const std::vector<CanFrame>& fs) {
    for (const auto& f : fs)
      if (f.id == 0x181) seen.emplace_back(ms, f);
  };
  note(b.exchange({co::make_nmt(co::NmtCommand::Start, 1)}));
  auto wait1 = [&] {
    ++ms;  // wait_ms advances the clock before it polls
    note(b.wait_ms(1));
  };
  while (ms < 50) wait1();
  ASSERT_EQ(seen.size(), 1u);  // its first transmission, then nothing while the statusword stays
  EXPECT_EQ(seen[0].first, 0);
  // Shutdown, then switch on 1 ms later: two changes inside one inhibit time give two
  // frames 10 ms apart, the second with the latest state.
  note(b.exchange({co::make_sdo_download(1, c4::kControlword, 0, c4::kCwShutdown, 2)}));
  wait1();
  note(b.exchange({co::make_sdo_download(1, c4::kControlword, 0, c4::kCwSwitchOn, 2)}));
  for (int k = 0; k < 30; ++k) wait1();
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_EQ(c4::decode_state(co::get_u16(&seen[1].second.data[0])), c4::State::ReadyToSwitchOn);
  EXPECT_EQ(c4::decode_state(co::get_u16(&seen[2].second.data[0])), c4::State::SwitchedOn);
  EXPECT_EQ(seen[1].first, 50);
  EXPECT_EQ(seen[2].first - seen[1].first, 10);
  EXPECT_TRUE(b.sync().empty());
}
