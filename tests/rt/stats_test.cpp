#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "delta/rt/stats.hpp"

using namespace delta::rt;

TEST(CycleStats, RecordsLatencyComputeAndOverruns) {
  auto st = std::make_unique<CycleStats>();
  for (int i = 1; i <= 100; ++i) st->record(i, 10 * i);
  st->record(5, 5, 3, 2500);
  st->record(5, 5, 1, 700);
  auto snap = std::make_unique<StatsSnapshot>();
  st->snapshot(*snap);
  EXPECT_EQ(snap->cycles, 102U);
  EXPECT_EQ(snap->overruns, 2U);
  EXPECT_EQ(snap->missed, 4U);
  EXPECT_EQ(snap->worst_overrun_ns, 2500);
  EXPECT_EQ(snap->latency.max(), 100);
  EXPECT_EQ(snap->compute.max(), 1000);
  // 102 samples (1..100 and 5 twice more): the 51st smallest is 49; exact below 256 ns.
  EXPECT_EQ(snap->latency.quantile(0.5), 49);
  st->reset();
  st->snapshot(*snap);
  EXPECT_EQ(snap->cycles, 0U);
  EXPECT_EQ(snap->latency.count(), 0U);
}

// The writer records latency == compute == i; a torn snapshot would show the two
// histograms (or the counters) out of step.
TEST(CycleStats, SnapshotsFromAnotherThreadAreNeverTorn) {
  auto st = std::make_unique<CycleStats>();
  std::atomic<bool> done{false};
  constexpr int kN = 200000;
  std::thread writer([&] {
    for (int i = 0; i < kN; ++i) st->record(i % 5000, i % 5000, (i % 97 == 0) ? 1U : 0U, i % 5000);
    done = true;
  });
  auto snap = std::make_unique<StatsSnapshot>();
  int taken = 0;
  while (!done.load() || taken < 5) {
    st->snapshot(*snap);
    ++taken;
    ASSERT_EQ(snap->latency.count(), snap->cycles);
    ASSERT_EQ(snap->compute.count(), snap->cycles);
    ASSERT_EQ(snap->latency.sum(), snap->compute.sum());
    ASSERT_EQ(snap->latency.max(), snap->compute.max());
    std::uint64_t n = 0;
    for (auto c : snap->latency.counts()) n += c;
    ASSERT_EQ(n, snap->cycles);
    ASSERT_EQ(snap->latency.counts(), snap->compute.counts());
    ASSERT_EQ(snap->overruns, snap->missed);
    if (done.load() && taken >= 5) break;
  }
  writer.join();
  st->snapshot(*snap);
  EXPECT_EQ(snap->cycles, static_cast<std::uint64_t>(kN));
  EXPECT_EQ(snap->overruns, static_cast<std::uint64_t>((kN + 96) / 97));
}
