#include "delta/rt/reporter.hpp"

namespace delta::rt {

void OverrunReporter::on_cycle(const CycleTiming& t, std::int64_t now_ns) noexcept {
  const bool due = !reported_ || now_ns - last_report_ >= interval_;
  if (t.missed > 0) {
    ++total_;
    if (due && pending_ == 0) {
      // First overrun after a quiet interval: say it now.
      rt_log(q_, LogLevel::Warn, kCodeOverrun,
             "cycle overrun: deadline missed by {} ns, {} cycle(s) skipped (cycle {}, {} overrun(s) in total)",
             t.overrun_ns, t.missed, t.cycle, total_);
      ++pushed_;
      reported_ = true;
      last_report_ = now_ns;
      return;
    }
    ++pending_;
    pending_missed_ += t.missed;
    if (t.overrun_ns > pending_worst_) pending_worst_ = t.overrun_ns;
  }
  if (pending_ > 0 && due) {
    rt_log(q_, LogLevel::Warn, kCodeOverrunSummary,
           "cycle overruns: {} in the last {} ms, {} cycle(s) skipped, worst {} ns late",
           pending_, (now_ns - last_report_) / 1'000'000, pending_missed_, pending_worst_);
    ++pushed_;
    pending_ = 0;
    pending_missed_ = 0;
    pending_worst_ = 0;
    last_report_ = now_ns;
  }
}

}  // namespace delta::rt
