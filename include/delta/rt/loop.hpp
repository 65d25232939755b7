#pragma once
// The periodic real-time loop: sleep to the deadline, run the work, record the
// statistics, report overruns (rate-limited), beat the health heartbeat. The work is
// any callable `void(const CycleTiming&)`, inlined (no std::function, no heap).
#include <atomic>
#include <cstdint>

#include "delta/rt/clock.hpp"
#include "delta/rt/notify.hpp"
#include "delta/rt/reporter.hpp"
#include "delta/rt/stats.hpp"
#include "delta/rt/time.hpp"

namespace delta::rt {

struct LoopOptions {
  std::uint64_t max_cycles = 0;          ///< stop after this many cycles (0 = until stopped)
  std::int64_t first_deadline_ns = -1;   ///< -1: one period from now
  OverrunReporter* reporter = nullptr;   ///< optional
  LoopHealth* health = nullptr;          ///< optional: beat() after each cycle
};

/// Runs until `running` becomes false or max_cycles are done. Returns the cycles run.
template <typename Work>
std::uint64_t run_periodic(PeriodicClock& clock, CycleStats& stats, const std::atomic<bool>& running,
                           const LoopOptions& opt, Work&& work) noexcept {
  clock.start(opt.first_deadline_ns);
  std::uint64_t n = 0;
  while (running.load(std::memory_order_relaxed) && (opt.max_cycles == 0 || n < opt.max_cycles)) {
    const CycleTiming t = clock.wait_next();
    work(t);
    const std::int64_t compute = clock.end_compute();
    stats.record(t.latency_ns, compute, t.missed, t.overrun_ns);
    if (opt.reporter != nullptr) opt.reporter->on_cycle(t, t.woke_ns + compute);
    if (opt.health != nullptr) opt.health->beat();
    ++n;
  }
  return n;
}

}  // namespace delta::rt
