#include <gtest/gtest.h>

#include "delta/rt/clock.hpp"
#include "delta/rt/time.hpp"

using namespace delta::rt;

namespace {
void spin_until(std::int64_t t) {
  while (now_ns() < t) {
  }
}
}  // namespace

TEST(PeriodicClock, DeadlinesStayOnTheGridAndNeverWakeEarly) {
  constexpr std::int64_t kPeriod = 500'000;  // 2 kHz
  PeriodicClock c(kPeriod);
  const std::int64_t t0 = now_ns() + kPeriod;
  c.start(t0);
  std::uint64_t k = 0;  // expected grid index
  for (int i = 0; i < 20; ++i) {
    const CycleTiming t = c.wait_next();
    ASSERT_EQ(t.sleep_error, 0);
    // On a loaded machine a cycle may be preempted past a deadline; then the clock
    // skips (and counts) grid points, but never leaves the grid.
    k += t.missed;
    ASSERT_EQ(t.cycle, k);
    // Grid point k exactly: no drift, whatever the latency was.
    ASSERT_EQ(t.planned_ns, t0 + static_cast<std::int64_t>(k) * kPeriod);
    ++k;
    ASSERT_GE(t.latency_ns, 0);  // an absolute sleep never ends early
    ASSERT_EQ(t.latency_ns, t.woke_ns - t.planned_ns);
    ASSERT_GE(c.end_compute(), 0);
  }
}

TEST(PeriodicClock, OverrunSkipsPassedDeadlinesAndRealigns) {
  constexpr std::int64_t kPeriod = 1'000'000;
  PeriodicClock c(kPeriod);
  const std::int64_t t0 = now_ns() + kPeriod;
  c.start(t0);
  CycleTiming t = c.wait_next();
  EXPECT_EQ(t.missed, 0U);
  // This cycle's work runs 3.5 periods: deadlines t0+1, +2, +3 ms pass.
  spin_until(t.planned_ns + 3 * kPeriod + kPeriod / 2);
  const std::int64_t end = now_ns();
  c.end_compute();
  const CycleTiming n = c.wait_next();
  EXPECT_GE(n.missed, 3U);
  EXPECT_EQ(c.missed_total(), n.missed);
  // Back on the grid, at the first grid point after the late end.
  EXPECT_EQ(n.planned_ns, t0 + static_cast<std::int64_t>(1 + n.missed) * kPeriod);
  EXPECT_EQ(n.cycle, 1 + n.missed);
  EXPECT_GT(n.planned_ns, end);
  EXPECT_LE(n.planned_ns - kPeriod, n.woke_ns);  // the first grid point not yet passed
  EXPECT_GE(n.overrun_ns, end - (t0 + kPeriod));
  // And the following cycle continues on the same grid (normally missed == 0; more only
  // if this thread was preempted for a period on a loaded machine).
  c.end_compute();
  const CycleTiming m = c.wait_next();
  EXPECT_EQ(m.planned_ns, n.planned_ns + static_cast<std::int64_t>(1 + m.missed) * kPeriod);
  EXPECT_EQ(m.cycle, n.cycle + 1 + m.missed);
}

TEST(EventClock, CountsMissingEventsFromGaps) {
  constexpr std::int64_t kPeriod = 1'000'000;
  EventClock c(kPeriod);
  const std::int64_t base = now_ns() - 100 * kPeriod;
  CycleTiming t = c.begin(base);
  EXPECT_EQ(t.cycle, 0U);
  EXPECT_EQ(t.missed, 0U);
  EXPECT_EQ(t.planned_ns, base);
  EXPECT_EQ(t.latency_ns, t.woke_ns - base);
  EXPECT_GT(t.latency_ns, 0);
  c.end_compute();
  // Jitter within half a period is not a miss.
  t = c.begin(base + kPeriod + 400'000);
  EXPECT_EQ(t.missed, 0U);
  EXPECT_EQ(t.cycle, 1U);
  t = c.begin(base + 2 * kPeriod);
  EXPECT_EQ(t.missed, 0U);
  // Events 3 and 4 never came.
  t = c.begin(base + 5 * kPeriod);
  EXPECT_EQ(t.missed, 2U);
  EXPECT_EQ(t.cycle, 5U);
  EXPECT_EQ(t.overrun_ns, 2 * kPeriod);
  EXPECT_EQ(c.missed_total(), 2U);
}
