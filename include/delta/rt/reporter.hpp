#pragma once
// Rate-limited overrun reporting from the real-time thread. An overrun is reported
// once, at once; further overruns within the interval are only counted and go out as
// one record ("N overruns in the last T ms") when the interval has passed. Records go
// through the log queue (see log.hpp): no allocation, no blocking, no system call.
#include <cstdint>

#include "delta/rt/clock.hpp"
#include "delta/rt/log.hpp"

namespace delta::rt {

/// Event codes of the real-time layer (shown as [code N] in the log).
enum : std::uint16_t {
  kCodeOverrun = 4101,        ///< a deadline was missed
  kCodeOverrunSummary = 4102, ///< overruns counted since the last report
};

class OverrunReporter {
 public:
  explicit OverrunReporter(LogQueue& q, std::int64_t min_interval_ns = 1'000'000'000) noexcept
      : q_(q), interval_(min_interval_ns) {}

  /// Call once per cycle with the clock's timing and the current time [ns].
  void on_cycle(const CycleTiming& t, std::int64_t now_ns) noexcept;

  std::uint64_t total_overruns() const noexcept { return total_; }
  std::uint64_t records_pushed() const noexcept { return pushed_; }

 private:
  LogQueue& q_;
  std::int64_t interval_;
  std::int64_t last_report_ = 0;
  bool reported_ = false;
  std::uint64_t pending_ = 0;       // overruns not yet reported
  std::uint64_t pending_missed_ = 0;
  std::int64_t pending_worst_ = 0;
  std::uint64_t total_ = 0;
  std::uint64_t pushed_ = 0;
};

}  // namespace delta::rt
