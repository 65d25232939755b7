#pragma once
// Cycle clocks of the real-time loop.
//
// PeriodicClock: sleeps with clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to the
// deadlines t0 + k * period. Deadlines stay on that grid forever (no drift: a late cycle
// never shifts the following ones). If the work of a cycle ends after the next deadline
// (an overrun), the deadlines already passed are skipped and counted as missed, and the
// clock waits for the first grid point still in the future.
//
// EventClock: the cycle is driven by an external event (a SYNC frame received). The
// caller blocks on its own source (e.g. Transport::wait_readable) and passes the event's
// time stamp; the clock measures the latency from the event to the start of the work
// and detects missing events from the gaps between them.
//
// Both: begin() returns the cycle's timing, end_compute() closes the cycle and returns
// its compute time. No heap, no locks, no exceptions; the only system call is
// clock_nanosleep in PeriodicClock::wait_next() (clock_gettime goes through the vDSO).
#include <cstdint>

namespace delta::rt {

/// Timing of one cycle. Times in ns on CLOCK_MONOTONIC.
struct CycleTiming {
  std::uint64_t cycle = 0;        ///< 0, 1, 2, ... (grid index for PeriodicClock)
  std::int64_t planned_ns = 0;    ///< deadline (periodic) or event time stamp (event)
  std::int64_t woke_ns = 0;       ///< when the thread actually started the cycle
  std::int64_t latency_ns = 0;    ///< woke_ns - planned_ns (>= 0 for the periodic clock)
  std::uint32_t missed = 0;       ///< deadlines or events skipped just before this cycle
  std::int64_t overrun_ns = 0;    ///< how late the previous cycle ended past this deadline
  int sleep_error = 0;            ///< errno of clock_nanosleep other than EINTR (0 = none)
};

class PeriodicClock {
 public:
  /// period_ns > 0.
  explicit PeriodicClock(std::int64_t period_ns) noexcept : period_(period_ns) {}

  /// Sets the first deadline to `first_deadline_ns` (default: one period from now).
  void start(std::int64_t first_deadline_ns = -1) noexcept;

  /// Sleeps until the next deadline and returns the cycle's timing. Call end_compute()
  /// when the cycle's work is done, before the next wait_next().
  CycleTiming wait_next() noexcept;

  /// Ends the current cycle: compute time = now - woke_ns of the last wait_next().
  std::int64_t end_compute() noexcept;

  std::int64_t period_ns() const noexcept { return period_; }
  std::int64_t next_deadline_ns() const noexcept { return next_; }
  std::uint64_t missed_total() const noexcept { return missed_total_; }

 private:
  std::int64_t period_;
  std::int64_t next_ = 0;    ///< deadline the next wait_next() sleeps to
  std::uint64_t index_ = 0;  ///< grid index of next_
  std::int64_t woke_ = 0;
  std::uint64_t missed_total_ = 0;
};

class EventClock {
 public:
  /// nominal_period_ns: the expected spacing of events (the SYNC period). A gap of
  /// more than 1.5 periods counts round(gap / period) - 1 missed events.
  explicit EventClock(std::int64_t nominal_period_ns) noexcept : period_(nominal_period_ns) {}

  /// Starts a cycle for an event stamped `event_ns` (e.g. the frame's receive time).
  CycleTiming begin(std::int64_t event_ns) noexcept;

  /// Ends the cycle: compute time = now - woke_ns of the last begin().
  std::int64_t end_compute() noexcept;

  std::int64_t period_ns() const noexcept { return period_; }
  std::uint64_t missed_total() const noexcept { return missed_total_; }

 private:
  std::int64_t period_;
  std::int64_t last_event_ = 0;
  std::uint64_t cycle_ = 0;
  std::int64_t woke_ = 0;
  std::uint64_t missed_total_ = 0;
  bool have_last_ = false;
};

}  // namespace delta::rt
