// The allocation guard and the system call guard, each with positive and negative
// cases, and the proof that a real-time cycle (clock, statistics, log hand-off, CAN-like
// socket I/O) allocates nothing and makes no system call but the I/O and the sleep.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <memory>
#include <vector>

#include "delta/rt/alloc_guard.hpp"
#include "delta/rt/clock.hpp"
#include "delta/rt/log.hpp"
#include "delta/rt/loop.hpp"
#include "delta/rt/reporter.hpp"
#include "delta/rt/stats.hpp"
#include "delta/rt/syscall_guard.hpp"

using namespace delta::rt;

namespace {
// Keeps the compiler from removing an allocation it can see is unused.
void* volatile g_sink;
void escape(void* p) { g_sink = p; }
}  // namespace

TEST(AllocGuard, HooksAreLinked) { EXPECT_TRUE(alloc_hooks_installed()); }

TEST(AllocGuard, PlainComputationAllocatesNothing) {
  std::array<double, 64> a{};
  NoAllocScope scope;
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = static_cast<double>(i) * 0.5;
  double s = 0;
  for (double x : a) s += x;
  escape(&s);
  EXPECT_EQ(scope.allocations(), 0U);
  EXPECT_EQ(scope.frees(), 0U);
}

TEST(AllocGuard, CatchesMallocAndNewInsideTheScope) {
  const std::uint64_t v0 = alloc_violations();
  const AllocCounters c0 = thread_alloc_counters();
  std::uint64_t allocs = 0, frees = 0;
  {
    NoAllocScope scope;
    void* p = std::malloc(64);
    escape(p);
    std::free(p);
    auto* v = new std::vector<int>(10);  // the vector and its buffer
    escape(v);
    delete v;
    allocs = scope.allocations();
    frees = scope.frees();
  }
  EXPECT_EQ(allocs, 3U);
  EXPECT_EQ(frees, 3U);
  EXPECT_EQ(alloc_violations() - v0, 6U);
  const AllocCounters c1 = thread_alloc_counters();
  EXPECT_EQ(c1.allocations - c0.allocations, 3U);
  EXPECT_GE(c1.bytes - c0.bytes, 64U + sizeof(std::vector<int>) + 10 * sizeof(int));
}

TEST(AllocGuard, EveryEntryPointIsCounted) {
  NoAllocScope scope;
  void* p = std::calloc(4, 8);
  escape(p);
  p = std::realloc(p, 256);
  escape(p);
  std::free(p);
  p = std::aligned_alloc(64, 128);
  escape(p);
  std::free(p);
  void* q = nullptr;
  ASSERT_EQ(posix_memalign(&q, 64, 100), 0);
  escape(q);
  std::free(q);
  auto* a = new (std::align_val_t{128}) double[4];
  escape(a);
  ::operator delete[](a, std::align_val_t{128});
  auto* n = new (std::nothrow) int[3];
  escape(n);
  delete[] n;
  EXPECT_EQ(scope.allocations(), 6U);
  EXPECT_EQ(scope.frees(), 5U);  // realloc moves, it does not free through free()
}

TEST(AllocGuard, OutsideTheScopeIsNotAViolation) {
  const std::uint64_t v0 = alloc_violations();
  { NoAllocScope scope; }
  auto p = std::make_unique<int>(5);
  escape(p.get());
  EXPECT_EQ(alloc_violations(), v0);
}

TEST(AllocGuardDeathTest, AbortModeStopsAtTheFirstAllocation) {
  EXPECT_DEATH(
      {
        NoAllocScope scope(NoAllocScope::Mode::Abort);
        escape(std::malloc(16));
      },
      "heap allocation inside a no-allocation scope");
}

TEST(SyscallGuard, TrapsGetpid) {
  long pid = 0;
  const GuardedRun r = run_guarded(can_io_syscalls(), [&] { pid = getpid(); });
  ASSERT_TRUE(r.installed) << r.error;
  EXPECT_EQ(r.trapped, 1U) << r.describe();
  EXPECT_TRUE(r.contains(SYS_getpid));
  EXPECT_EQ(pid, -ENOSYS);  // the call was not made
  EXPECT_EQ(r.describe(), "getpid(39)");
  EXPECT_GT(getpid(), 0);   // the main thread is not filtered
}

TEST(SyscallGuard, AllowedCallsPassAndOnlyTheAllowList) {
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0, sv), 0);
  ssize_t sent = -1, got = -1;
  const int only_write[] = {SYS_write};
  const GuardedRun r = run_guarded(only_write, [&] {
    const char msg[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    sent = write(sv[0], msg, sizeof(msg));     // allowed
    char buf[8];
    got = read(sv[1], buf, sizeof(buf));       // not in this list
  });
  ASSERT_TRUE(r.installed) << r.error;
  EXPECT_EQ(sent, 8);
  EXPECT_EQ(got, -1);
  EXPECT_EQ(r.trapped, 1U) << r.describe();
  EXPECT_TRUE(r.contains(SYS_read));
  close(sv[0]);
  close(sv[1]);
}

TEST(SyscallGuard, SeesAllocationsToo) {
  const GuardedRun r = run_guarded(can_io_syscalls(), [] { escape(std::malloc(100)); });
  ASSERT_TRUE(r.installed) << r.error;
  EXPECT_GE(r.allocations, 1U);
}

// The cycle of the controller, minus the model: periodic absolute sleep, CAN-like
// frame I/O on a socket (the same system calls SocketCAN uses), statistics, a log
// record and the overrun reporter. Everything is set up before the guarded part.
TEST(CycleProof, NoAllocationAndNoSystemCallButIoAndSleep) {
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0, sv), 0);
  auto stats = std::make_unique<CycleStats>();
  auto logq = std::make_unique<LogQueue>();
  OverrunReporter reporter(*logq);
  LoopHealth health;
  PeriodicClock clock(500'000);  // 2 kHz
  std::atomic<bool> running{true};
  std::uint64_t cycles = 0, frames = 0, runs = 0, logged = 0;

  const GuardedRun r = run_guarded(can_io_syscalls(), [&] {
    LoopOptions opt;
    opt.max_cycles = 40;
    opt.reporter = &reporter;
    opt.health = &health;
    cycles = run_periodic(clock, *stats, running, opt, [&](const CycleTiming& t) {
      // Write setpoints, read feedback (non-blocking), the way the cycle uses the bus.
      std::uint8_t frame[16] = {};
      frame[0] = static_cast<std::uint8_t>(t.cycle);
      (void)write(sv[0], frame, sizeof(frame));
      (void)sendto(sv[0], frame, sizeof(frame), MSG_DONTWAIT, nullptr, 0);
      pollfd p{sv[1], POLLIN, 0};
      (void)poll(&p, 1, 0);
      std::uint8_t in[16];
      if (read(sv[1], in, sizeof(in)) == 16) ++frames;
      if (recv(sv[1], in, sizeof(in), MSG_DONTWAIT) == 16) ++frames;
      if (++runs % 10 == 0 && rt_log(*logq, LogLevel::Debug, 1, "cycle {} latency {} ns", t.cycle, t.latency_ns))
        ++logged;
    });
  });
  ASSERT_TRUE(r.installed) << r.error;
  EXPECT_EQ(r.trapped, 0U) << "system calls in the cycle: " << r.describe();
  EXPECT_EQ(r.allocations, 0U);
  EXPECT_EQ(cycles, 40U);
  EXPECT_EQ(frames, 80U);
  EXPECT_EQ(health.heartbeat.load(), 40U);
  StatsSnapshot* snap = new StatsSnapshot;
  stats->snapshot(*snap);
  EXPECT_EQ(snap->cycles, 40U);
  EXPECT_EQ(logged, 4U);
  // Plus an overrun record if the loaded machine preempted the test thread past a deadline.
  EXPECT_EQ(logq->size(), logged + reporter.records_pushed());
  delete snap;
  close(sv[0]);
  close(sv[1]);
}

// The same cycle with a forbidden call slipped in is caught, with its number.
TEST(CycleProof, AForbiddenCallInTheCycleIsCaught) {
  auto stats = std::make_unique<CycleStats>();
  PeriodicClock clock(500'000);
  std::atomic<bool> running{true};
  const GuardedRun r = run_guarded(can_io_syscalls(), [&] {
    LoopOptions opt;
    opt.max_cycles = 5;
    int runs = 0;
    run_periodic(clock, *stats, running, opt, [&](const CycleTiming&) {
      if (++runs == 3) (void)syscall(SYS_gettid);
    });
  });
  ASSERT_TRUE(r.installed) << r.error;
  EXPECT_EQ(r.trapped, 1U) << r.describe();
  EXPECT_TRUE(r.contains(SYS_gettid));
}

// The clock's own sleep is a system call: with an empty allow-list it is trapped.
TEST(CycleProof, TheSleepIsASystemCallTheFilterSees) {
  PeriodicClock clock(200'000);
  const GuardedRun r = run_guarded(std::span<const int>{}, [&] {
    clock.start();
    clock.wait_next();
  });
  ASSERT_TRUE(r.installed) << r.error;
  EXPECT_TRUE(r.contains(SYS_clock_nanosleep)) << r.describe();
}
