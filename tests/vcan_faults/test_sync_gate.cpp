// The lock-step SYNC clock's per-cycle decision (src/app/delta-sync/cycle_gate.hpp), with
// synthetic times: locking, a frame lost on the line (bounded wait, the clock stays locked),
// stalls, the bound's scaling with the measured cycle length, and the length check on
// awaited identifiers.
#include <gtest/gtest.h>

#include <vector>

#include "cycle_gate.hpp"

namespace {

using delta::canopen::CanFrame;
using delta::lockstep::CycleGate;
using delta::lockstep::GateOptions;
using delta::lockstep::Verdict;
using delta::lockstep::WaitId;

constexpr std::int64_t kMs = 1'000'000;

CanFrame frame(std::uint32_t id, std::uint8_t len, std::uint8_t flags = 0) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  return f;
}

const std::vector<WaitId> kIds = {{0x181, 6}, {0x182, 6}, {0x201, 6}};

GateOptions lossy() {
  GateOptions o;
  o.free_period_ns = 100 * kMs;
  o.stall_ns = 200 * kMs;
  o.lost_min_ns = 10 * kMs;
  o.lost_factor = 4.0;
  o.stall_cycles = 3;
  return o;
}

/// A cycle from `t` whose frames all arrive `d` later; returns the verdict at t + d.
Verdict full_cycle(CycleGate& g, std::int64_t t, std::int64_t d) {
  g.start(t);
  EXPECT_EQ(g.poll(t + d / 2), Verdict::Wait);
  for (const WaitId& w : kIds) g.on_frame(frame(w.id, static_cast<std::uint8_t>(w.len)));
  return g.poll(t + d);
}

TEST(SyncGate, FreeRunsUntilTheFirstCompleteCycleThenLocks) {
  CycleGate g(kIds, lossy());
  g.start(0);
  EXPECT_FALSE(g.locked());
  g.on_frame(frame(0x181, 6));  // the drives are not all up yet
  EXPECT_EQ(g.poll(99 * kMs), Verdict::Wait);
  EXPECT_EQ(g.poll(100 * kMs), Verdict::FreeRun);
  EXPECT_FALSE(g.locked());
  EXPECT_EQ(full_cycle(g, 100 * kMs, 5 * kMs), Verdict::Locked);
  EXPECT_TRUE(g.locked());
  EXPECT_EQ(full_cycle(g, 200 * kMs, 5 * kMs), Verdict::Complete);
  EXPECT_EQ(g.counts().locks, 1u);
  EXPECT_EQ(g.counts().complete, 1u);
  EXPECT_EQ(g.counts().cycles, 3u);
  EXPECT_EQ(g.counts().longest_ns, 5 * kMs);
}

TEST(SyncGate, ALostFrameClosesTheCycleAtTheBoundAndTheClockStaysLocked) {
  CycleGate g(kIds, lossy());
  std::int64_t t = 0;
  ASSERT_EQ(full_cycle(g, t, 5 * kMs), Verdict::Locked);
  t += 5 * kMs;
  ASSERT_EQ(full_cycle(g, t, 5 * kMs), Verdict::Complete);
  t += 5 * kMs;
  // 4 x the longest complete cycle (5 ms) = 20 ms, above the 10 ms floor.
  EXPECT_EQ(g.bound_ns(), 20 * kMs);
  g.start(t);
  g.on_frame(frame(0x181, 6));
  g.on_frame(frame(0x201, 6));  // 0x182 lost on the line
  EXPECT_EQ(g.deadline(), t + 20 * kMs);
  EXPECT_EQ(g.poll(t + 20 * kMs - 1), Verdict::Wait);
  EXPECT_EQ(g.poll(t + 20 * kMs), Verdict::Lost);
  EXPECT_TRUE(g.locked());
  EXPECT_EQ(g.counts().lost, 1u);
  EXPECT_EQ(g.missed(0), 0u);
  EXPECT_EQ(g.missed(1), 1u);
  EXPECT_EQ(g.missed(2), 0u);
  EXPECT_EQ(g.counts().lost_ns, 20 * kMs);
  EXPECT_EQ(g.counts().complete_ns, 5 * kMs);  // the locking cycle is not counted
  // the next cycle is whole again: still locked, no stall
  t += 20 * kMs;
  EXPECT_EQ(full_cycle(g, t, 5 * kMs), Verdict::Complete);
  EXPECT_EQ(g.counts().stalls, 0u);
  EXPECT_EQ(g.counts().locks, 1u);
}

TEST(SyncGate, LostCyclesInARowAreAStallThenItFreeRunsAndRelocks) {
  CycleGate g(kIds, lossy());
  std::int64_t t = 0;
  ASSERT_EQ(full_cycle(g, t, 5 * kMs), Verdict::Locked);
  t += 5 * kMs;
  // the node is gone: no RPDO any more (3 lost cycles make a stall)
  for (int k = 0; k < 3; ++k) {
    g.start(t);
    g.on_frame(frame(0x181, 6));
    g.on_frame(frame(0x182, 6));
    t = g.deadline();
    EXPECT_EQ(g.poll(t), k < 2 ? Verdict::Lost : Verdict::Stall) << k;
  }
  EXPECT_FALSE(g.locked());
  EXPECT_EQ(g.counts().stalls, 1u);
  EXPECT_EQ(g.counts().lost, 3u);
  EXPECT_EQ(g.missed(2), 3u);
  // free-running at the free period again, until a complete cycle locks it
  g.start(t);
  EXPECT_EQ(g.deadline(), t + 100 * kMs);
  EXPECT_EQ(g.poll(t + 100 * kMs), Verdict::FreeRun);
  t += 100 * kMs;
  EXPECT_EQ(full_cycle(g, t, 5 * kMs), Verdict::Locked);
  EXPECT_EQ(g.counts().locks, 2u);
}

TEST(SyncGate, TheBoundFollowsTheLongestRecentCycleWithinItsLimits) {
  CycleGate g(kIds, lossy());
  std::int64_t t = 0;
  ASSERT_EQ(full_cycle(g, t, 1 * kMs), Verdict::Locked);
  EXPECT_EQ(g.bound_ns(), 10 * kMs);  // 4 ms < the 10 ms floor
  t += kMs;
  ASSERT_EQ(full_cycle(g, t, 8 * kMs), Verdict::Complete);  // within the 10 ms bound
  EXPECT_EQ(g.bound_ns(), 32 * kMs);
  t += 8 * kMs;
  ASSERT_EQ(full_cycle(g, t, 30 * kMs), Verdict::Complete);
  EXPECT_EQ(g.bound_ns(), 120 * kMs);
  t += 30 * kMs;
  ASSERT_EQ(full_cycle(g, t, 80 * kMs), Verdict::Complete);
  EXPECT_EQ(g.bound_ns(), 200 * kMs);  // capped at the stall bound
  t += 80 * kMs;
  // the slow cycles leave the window after kWindow faster ones
  for (std::size_t k = 0; k < CycleGate::kWindow; ++k, t += 2 * kMs) ASSERT_EQ(full_cycle(g, t, 2 * kMs), Verdict::Complete);
  EXPECT_EQ(g.bound_ns(), 10 * kMs);
  ASSERT_EQ(full_cycle(g, t, 3 * kMs), Verdict::Complete);
  EXPECT_EQ(g.bound_ns(), 12 * kMs);
}

TEST(SyncGate, WithoutALostBoundTheFirstIncompleteCycleIsAStallAtTheStallTime) {
  GateOptions o = lossy();
  o.lost_min_ns = 0;
  o.stall_cycles = 1;
  CycleGate g(kIds, o);
  ASSERT_EQ(full_cycle(g, 0, 5 * kMs), Verdict::Locked);
  g.start(5 * kMs);
  EXPECT_EQ(g.bound_ns(), 200 * kMs);
  EXPECT_EQ(g.poll(205 * kMs - 1), Verdict::Wait);
  EXPECT_EQ(g.poll(205 * kMs), Verdict::Stall);
  EXPECT_FALSE(g.locked());
}

TEST(SyncGate, AForeignFrameOfAnotherLengthOnAnAwaitedIdDoesNotEndTheCycle) {
  CycleGate g(kIds, lossy());
  ASSERT_EQ(full_cycle(g, 0, 5 * kMs), Verdict::Locked);
  g.start(5 * kMs);
  g.on_frame(frame(0x181, 6));
  g.on_frame(frame(0x201, 6));
  g.on_frame(frame(0x182, 2));  // a short foreign frame on drive 2's TPDO identifier
  g.on_frame(frame(0x182, 8));  // and a long one
  EXPECT_EQ(g.missing(), 1u);
  EXPECT_EQ(g.poll(6 * kMs), Verdict::Wait);
  EXPECT_EQ(g.counts().wrong_length, 2u);
  g.on_frame(frame(0x182, 6));  // the real TPDO
  EXPECT_EQ(g.poll(7 * kMs), Verdict::Complete);
}

TEST(SyncGate, AnIdWithoutALengthCountsAnyLengthButNotErrorOrExtendedFrames) {
  const std::vector<WaitId> ids = {{0x181, -1}};
  CycleGate g(ids, lossy());
  g.start(0);
  g.on_frame(frame(0x181, 0, CanFrame::kErr));
  g.on_frame(frame(0x181, 8, CanFrame::kExt));
  EXPECT_EQ(g.missing(), 1u);
  g.on_frame(frame(0x181, 3));
  EXPECT_EQ(g.poll(kMs), Verdict::Locked);
}

TEST(SyncGate, AFrameSeenTwiceInACycleCountsOnce) {
  CycleGate g(kIds, lossy());
  g.start(0);
  g.on_frame(frame(0x181, 6));
  g.on_frame(frame(0x181, 6));  // duplicated on the line
  g.on_frame(frame(0x182, 6));
  EXPECT_EQ(g.missing(), 1u);
  EXPECT_EQ(g.poll(kMs), Verdict::Wait);
}

// Paced: a cycle whose frames are all there after 1 ms is closed only at the minimum
// cycle (4 ms after its SYNC): never faster than real time. A slower cycle is closed when
// its last frame comes; the recorded cycle length is the time to the last frame.
TEST(SyncGate, APacedCycleLastsAtLeastTheMinimumCycle) {
  GateOptions o = lossy();
  o.min_cycle_ns = 4 * kMs;
  CycleGate g(kIds, o);
  g.start(0);
  for (const WaitId& w : kIds) g.on_frame(frame(w.id, static_cast<std::uint8_t>(w.len)));
  EXPECT_EQ(g.poll(1 * kMs), Verdict::Wait);
  EXPECT_EQ(g.deadline(), 4 * kMs);
  EXPECT_EQ(g.poll(3 * kMs), Verdict::Wait);
  EXPECT_EQ(g.poll(4 * kMs), Verdict::Locked);
  EXPECT_EQ(full_cycle(g, 4 * kMs, 6 * kMs), Verdict::Complete);  // 6 ms > 4 ms: at once
  g.start(10 * kMs);
  for (const WaitId& w : kIds) g.on_frame(frame(w.id, static_cast<std::uint8_t>(w.len)));
  EXPECT_EQ(g.poll(11 * kMs), Verdict::Wait);
  EXPECT_EQ(g.poll(14 * kMs), Verdict::Complete);
  EXPECT_EQ(g.counts().longest_ns, 6 * kMs);  // not the paced 4 ms of the last one
  EXPECT_EQ(g.counts().complete, 2u);
  // Without pacing the same cycle is closed at once.
  CycleGate u(kIds, lossy());
  u.start(0);
  for (const WaitId& w : kIds) u.on_frame(frame(w.id, static_cast<std::uint8_t>(w.len)));
  EXPECT_EQ(u.poll(1 * kMs), Verdict::Locked);
}

// free_wait: before the lock a free-running cycle waits, after its period, for the
// identifiers seen in an earlier cycle (up to the stall time); identifiers never seen do
// not hold it (drives still booting).
TEST(SyncGate, FreeWaitHoldsTheFreeRunningClockForFramesSeenBefore) {
  GateOptions o = lossy();
  o.free_wait = true;
  CycleGate g(kIds, o);
  g.start(0);
  EXPECT_EQ(g.poll(100 * kMs), Verdict::FreeRun);  // nothing seen ever: the period alone
  g.start(100 * kMs);
  g.on_frame(frame(0x181, 6));  // drive 1 answers from now on; 0x182, 0x201 not yet
  EXPECT_EQ(g.poll(200 * kMs), Verdict::FreeRun);
  g.start(200 * kMs);  // this time drive 1's frame is late
  EXPECT_EQ(g.poll(300 * kMs), Verdict::Wait);
  EXPECT_EQ(g.deadline(), 400 * kMs);  // start + stall
  g.on_frame(frame(0x181, 6));
  EXPECT_EQ(g.poll(350 * kMs), Verdict::FreeRun);
  g.start(350 * kMs);  // it never comes: the stall time ends the cycle
  EXPECT_EQ(g.poll(549 * kMs), Verdict::Wait);
  EXPECT_EQ(g.poll(550 * kMs), Verdict::FreeRun);
  // without free_wait the same late frame does not hold the clock
  CycleGate u(kIds, lossy());
  u.start(0);
  u.on_frame(frame(0x181, 6));
  EXPECT_EQ(u.poll(100 * kMs), Verdict::FreeRun);
  u.start(100 * kMs);
  EXPECT_EQ(u.poll(200 * kMs), Verdict::FreeRun);
}

}  // namespace
