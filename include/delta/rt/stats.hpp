#pragma once
// Cycle statistics of the real-time loop: wake-up latency and compute time as
// log-linear histograms, overruns and missed cycles. One writer (the real-time thread)
// records without allocation, locks or system calls; any number of readers take a
// consistent snapshot through a seqlock (the writer never waits for a reader; a reader
// retries if the writer was active while it copied).
#include <array>
#include <atomic>
#include <cstdint>

#include "delta/rt/histogram.hpp"

namespace delta::rt {

/// A consistent copy of CycleStats, for reporting (not for the real-time thread: it is
/// large, about 70 KiB, so keep it off small stacks).
struct StatsSnapshot {
  std::uint64_t cycles = 0;        ///< cycles recorded
  std::uint64_t overruns = 0;      ///< cycles that ended after the next deadline
  std::uint64_t missed = 0;        ///< deadlines skipped in total (>= overruns)
  std::int64_t worst_overrun_ns = 0;  ///< largest lateness past a deadline [ns]
  Histogram latency;               ///< wake-up latency: actual - planned [ns]
  Histogram compute;               ///< compute time per cycle [ns]
};

class CycleStats {
 public:
  /// Record one cycle (writer thread only). latency_ns: wake-up minus planned time;
  /// compute_ns: time from wake-up to the end of the work; missed: deadlines skipped
  /// before this cycle (0 normally); overrun_ns: how late past the deadline the
  /// previous cycle ended (0 normally).
  void record(std::int64_t latency_ns, std::int64_t compute_ns, std::uint32_t missed = 0,
              std::int64_t overrun_ns = 0) noexcept;

  /// Copy everything consistently. Returns the number of retries the copy needed.
  unsigned snapshot(StatsSnapshot& out) const noexcept;

  /// Reset to empty (writer thread, or while no writer is running).
  void reset() noexcept;

  /// Cheap counters, individually atomic (not mutually consistent).
  std::uint64_t cycles() const noexcept { return cycles_.load(std::memory_order_relaxed); }
  std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }

 private:
  struct AtomicHist {
    std::array<std::atomic<std::uint64_t>, hist::kBuckets> counts{};
    std::atomic<std::uint64_t> count{0};
    std::atomic<std::int64_t> min{0};
    std::atomic<std::int64_t> max{0};
    std::atomic<double> sum{0.0};
    void record(std::int64_t v) noexcept;
    void copy_to(Histogram& h) const noexcept;
    void clear() noexcept;
  };

  alignas(64) std::atomic<std::uint64_t> seq_{0};
  std::atomic<std::uint64_t> cycles_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> missed_{0};
  std::atomic<std::int64_t> worst_overrun_{0};
  AtomicHist latency_;
  AtomicHist compute_;
};

}  // namespace delta::rt
