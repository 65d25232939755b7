#include "delta/rt/clock.hpp"

#include <cerrno>
#include <ctime>

#include "delta/rt/time.hpp"

namespace delta::rt {

void PeriodicClock::start(std::int64_t first_deadline_ns) noexcept {
  next_ = first_deadline_ns >= 0 ? first_deadline_ns : now_ns() + period_;
  index_ = 0;
  woke_ = 0;
  missed_total_ = 0;
}

CycleTiming PeriodicClock::wait_next() noexcept {
  CycleTiming t;
  // Overrun: the previous cycle ended at or after this deadline. Skip every grid point
  // already passed and sleep to the first one in the future (stays on the grid).
  const std::int64_t now = now_ns();
  if (woke_ != 0 && now >= next_) {
    const std::int64_t late = now - next_;
    const auto skip = static_cast<std::uint64_t>(late / period_) + 1;
    t.overrun_ns = late;
    t.missed = static_cast<std::uint32_t>(skip);
    missed_total_ += skip;
    index_ += skip;
    next_ += static_cast<std::int64_t>(skip) * period_;
  }
  const timespec ts = to_timespec(next_);
  int rc;
  do {
    rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  } while (rc == EINTR);
  t.sleep_error = rc;
  t.cycle = index_;
  t.planned_ns = next_;
  woke_ = now_ns();
  t.woke_ns = woke_;
  t.latency_ns = woke_ - next_;
  ++index_;
  next_ += period_;
  return t;
}

std::int64_t PeriodicClock::end_compute() noexcept { return now_ns() - woke_; }

CycleTiming EventClock::begin(std::int64_t event_ns) noexcept {
  CycleTiming t;
  woke_ = now_ns();
  if (have_last_) {
    const std::int64_t gap = event_ns - last_event_;
    // Gaps beyond 1.5 periods: round(gap / period) - 1 events are missing.
    if (2 * gap > 3 * period_) {
      const std::int64_t n = (gap + period_ / 2) / period_ - 1;
      t.missed = static_cast<std::uint32_t>(n);
      t.overrun_ns = gap - period_;
      missed_total_ += static_cast<std::uint64_t>(n);
      cycle_ += static_cast<std::uint64_t>(n);
    }
  }
  have_last_ = true;
  last_event_ = event_ns;
  t.cycle = cycle_++;
  t.planned_ns = event_ns;
  t.woke_ns = woke_;
  t.latency_ns = woke_ - event_ns;
  return t;
}

std::int64_t EventClock::end_compute() noexcept { return now_ns() - woke_; }

}  // namespace delta::rt
