// The fault schedule of delta-canbridge (tools/faults/fault_line.hpp), natively:
// deterministic for a seed, each fault doing what it says and nothing else.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "fault_line.hpp"

namespace {

using delta::faults::CanFrame;
using delta::faults::FaultLine;
using delta::faults::LineOptions;

constexpr std::int64_t kMs = 1'000'000;

CanFrame frame(std::uint32_t id, std::uint32_t seq) {
  CanFrame f;
  f.id = id;
  f.len = 4;
  delta::canopen::put_u32(f.data.data(), seq);
  return f;
}
std::uint32_t seq_of(const CanFrame& f) { return delta::canopen::get_u32(f.data.data()); }

/// Pushes n frames (id 0x181, payload = sequence number), one per ms, popping as it goes;
/// drains at the end. Returns the sequence numbers that came out, in order.
std::vector<std::uint32_t> run(FaultLine& l, std::uint32_t n, std::uint32_t id = 0x181) {
  std::vector<std::uint32_t> out;
  std::array<CanFrame, 64> buf{};
  std::int64_t t = 0;
  for (std::uint32_t i = 0; i < n; ++i, t += kMs) {
    l.push(frame(id, i), t);
    for (std::size_t k; (k = l.pop_due(t, buf.data(), buf.size())) > 0;)
      for (std::size_t j = 0; j < k; ++j) out.push_back(seq_of(buf[j]));
  }
  t += 1000 * kMs;
  for (std::size_t k; (k = l.pop_due(t, buf.data(), buf.size())) > 0;)
    for (std::size_t j = 0; j < k; ++j) out.push_back(seq_of(buf[j]));
  return out;
}

TEST(FaultLine, NoFaultsForwardsEverythingInOrderAtOnce) {
  FaultLine l(LineOptions{}, 0);
  std::array<CanFrame, 4> buf{};
  l.push(frame(0x181, 7), 5 * kMs);
  ASSERT_EQ(l.pop_due(5 * kMs, buf.data(), buf.size()), 1u);
  EXPECT_EQ(seq_of(buf[0]), 7u);
  const auto out = run(l, 100);
  ASSERT_EQ(out.size(), 100u);
  for (std::uint32_t i = 0; i < 100; ++i) EXPECT_EQ(out[i], i);
  EXPECT_EQ(l.counts().dropped(), 0u);
}

TEST(FaultLine, RandomLossIsReproducibleForASeedAndNearItsRate) {
  LineOptions o;
  o.drop_p = 0.10;
  o.seed = 42;
  FaultLine a(o, 0), b(o, 0);
  const auto ra = run(a, 20000), rb = run(b, 20000);
  EXPECT_EQ(ra, rb);
  const double lost = 1.0 - static_cast<double>(ra.size()) / 20000.0;
  // binomial: sd = sqrt(0.1 * 0.9 / 20000) = 0.0021; 5 sd
  EXPECT_NEAR(lost, 0.10, 0.0106);
  EXPECT_EQ(a.counts().dropped_random, 20000u - ra.size());
  o.seed = 43;
  FaultLine c(o, 0);
  EXPECT_NE(run(c, 20000), ra);
  // what is left keeps its order
  for (std::size_t i = 1; i < ra.size(); ++i) EXPECT_LT(ra[i - 1], ra[i]);
}

TEST(FaultLine, OnePercent) {
  LineOptions o;
  o.drop_p = 0.01;
  o.seed = 7;
  FaultLine l(o, 0);
  const auto out = run(l, 50000);
  const double lost = 1.0 - static_cast<double>(out.size()) / 50000.0;
  EXPECT_NEAR(lost, 0.01, 5 * std::sqrt(0.01 * 0.99 / 50000.0));
  EXPECT_GT(l.counts().dropped_random, 0u);
}

TEST(FaultLine, BurstDropsKConsecutiveOutOfEveryM) {
  LineOptions o;
  o.burst_len = 3;
  o.burst_every = 10;
  FaultLine l(o, 0);
  const auto out = run(l, 100);
  ASSERT_EQ(out.size(), 70u);
  for (std::uint32_t s : out) EXPECT_GE(s % 10, 3u) << s;
  EXPECT_EQ(l.counts().dropped_burst, 30u);
}

TEST(FaultLine, DelayHoldsFramesBackAndKeepsOrder) {
  LineOptions o;
  o.delay_ns = 3 * kMs;
  FaultLine l(o, 0);
  std::array<CanFrame, 8> buf{};
  l.push(frame(0x181, 1), 10 * kMs);
  l.push(frame(0x181, 2), 11 * kMs);
  EXPECT_EQ(l.pop_due(12 * kMs, buf.data(), buf.size()), 0u);
  EXPECT_EQ(l.next_due_ns(), 13 * kMs);
  ASSERT_EQ(l.pop_due(13 * kMs, buf.data(), buf.size()), 1u);
  EXPECT_EQ(seq_of(buf[0]), 1u);
  ASSERT_EQ(l.pop_due(14 * kMs, buf.data(), buf.size()), 1u);
  EXPECT_EQ(seq_of(buf[0]), 2u);
  EXPECT_EQ(l.counts().delayed, 2u);
  EXPECT_EQ(l.next_due_ns(), -1);
}

TEST(FaultLine, DuplicatesComeBackToBack) {
  LineOptions o;
  o.dup_p = 1.0;
  FaultLine l(o, 0);
  const auto out = run(l, 5);
  EXPECT_EQ(out, (std::vector<std::uint32_t>{0, 0, 1, 1, 2, 2, 3, 3, 4, 4}));
  EXPECT_EQ(l.counts().duplicated, 5u);
}

TEST(FaultLine, ReorderSwapsNeighbours) {
  LineOptions o;
  o.reorder_p = 1.0;
  FaultLine l(o, 0);
  const auto out = run(l, 6);
  EXPECT_EQ(out, (std::vector<std::uint32_t>{1, 0, 3, 2, 5, 4}));
  EXPECT_EQ(l.counts().reordered, 3u);
}

TEST(FaultLine, AHeldFrameLeavesAloneAfterTheHoldTime) {
  LineOptions o;
  o.reorder_p = 1.0;
  o.reorder_hold_max_ns = 5 * kMs;
  FaultLine l(o, 0);
  std::array<CanFrame, 8> buf{};
  l.push(frame(0x181, 9), 0);
  EXPECT_EQ(l.pop_due(4 * kMs, buf.data(), buf.size()), 0u);
  EXPECT_EQ(l.next_due_ns(), 5 * kMs);
  ASSERT_EQ(l.pop_due(5 * kMs, buf.data(), buf.size()), 1u);
  EXPECT_EQ(seq_of(buf[0]), 9u);
}

TEST(FaultLine, DecisionsDoNotDependOnTheOtherOptions) {
  // The same seed loses the same frames whether or not duplicates are also injected.
  LineOptions o;
  o.drop_p = 0.2;
  o.seed = 5;
  FaultLine a(o, 0);
  o.dup_p = 0.3;
  FaultLine b(o, 0);
  auto ra = run(a, 2000), rb = run(b, 2000);
  rb.erase(std::unique(rb.begin(), rb.end()), rb.end());
  EXPECT_EQ(ra, rb);
  EXPECT_GT(b.counts().duplicated, 0u);
}

TEST(FaultLine, FaultsStartAfterTheSyncCountAndOnlyOnSubjectIds) {
  LineOptions o;
  o.drop_p = 1.0;
  o.start_after_syncs = 2;
  o.ids = delta::faults::parse_id_ranges("0x181-0x184");
  FaultLine l(o, 0);
  std::array<CanFrame, 8> buf{};
  auto through = [&](std::uint32_t id, std::int64_t t) {
    l.push(frame(id, 0), t);
    return l.pop_due(t, buf.data(), buf.size());
  };
  EXPECT_EQ(through(0x181, 0), 1u);  // before any SYNC
  EXPECT_EQ(through(0x080, 1), 1u);
  EXPECT_EQ(through(0x181, 2), 1u);  // one SYNC passed
  EXPECT_EQ(through(0x080, 3), 1u);
  EXPECT_FALSE(l.active());
  EXPECT_EQ(through(0x181, 4), 0u);  // two SYNCs: faults on
  EXPECT_TRUE(l.active());
  EXPECT_EQ(through(0x701, 5), 1u);  // not a subject id
  EXPECT_EQ(through(0x185, 6), 1u);
  EXPECT_EQ(through(0x184, 7), 0u);
  EXPECT_EQ(l.counts().subject, 2u);  // 0x181 and 0x184 once active
}

TEST(FaultLine, StartTime) {
  LineOptions o;
  o.drop_p = 1.0;
  o.start_after_ns = 100 * kMs;
  FaultLine l(o, 1000 * kMs);
  std::array<CanFrame, 8> buf{};
  l.push(frame(0x181, 0), 1099 * kMs);
  EXPECT_EQ(l.pop_due(1099 * kMs, buf.data(), buf.size()), 1u);
  l.push(frame(0x181, 1), 1100 * kMs);
  EXPECT_EQ(l.pop_due(1100 * kMs, buf.data(), buf.size()), 0u);
}

TEST(FaultLine, RefusesBadOptions) {
  LineOptions o;
  o.drop_p = 1.5;
  EXPECT_THROW(FaultLine(o, 0), std::invalid_argument);
  o = {};
  o.burst_len = 5;
  o.burst_every = 3;
  EXPECT_THROW(FaultLine(o, 0), std::invalid_argument);
  o = {};
  o.delay_ns = -1;
  EXPECT_THROW(FaultLine(o, 0), std::invalid_argument);
  EXPECT_THROW(delta::faults::parse_id_ranges("0x200-0x100"), std::invalid_argument);
  EXPECT_THROW(delta::faults::parse_id_ranges("zz"), std::invalid_argument);
  const auto r = delta::faults::parse_id_ranges("0x080,0x181-0x184");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[1].lo, 0x181u);
  EXPECT_EQ(r[1].hi, 0x184u);
}

}  // namespace

namespace {

TEST(FaultLine, WaitsForArmAndCountsTheStartTimeFromIt) {
  LineOptions o;
  o.drop_p = 1.0;
  o.wait_for_arm = true;
  o.start_after_ns = 10 * kMs;
  FaultLine l(o, 0);
  std::array<CanFrame, 8> buf{};
  l.push(frame(0x181, 0), 500 * kMs);
  EXPECT_EQ(l.pop_due(500 * kMs, buf.data(), buf.size()), 1u);  // not armed: passes
  l.arm(600 * kMs);
  l.push(frame(0x181, 1), 605 * kMs);
  EXPECT_EQ(l.pop_due(605 * kMs, buf.data(), buf.size()), 1u);  // armed, 5 ms < 10 ms
  l.push(frame(0x181, 2), 610 * kMs);
  EXPECT_EQ(l.pop_due(610 * kMs, buf.data(), buf.size()), 0u);  // faults on
  EXPECT_EQ(l.counts().dropped_random, 1u);
}

}  // namespace
