// The lock-step SYNC clock's per-cycle decision (cycle_gate.hpp has the rules).
#include "cycle_gate.hpp"

#include <algorithm>
#include <cmath>

namespace delta::lockstep {

CycleGate::CycleGate(std::span<const WaitId> ids, const GateOptions& opt) noexcept : o_(opt) {
  n_ = std::min(ids.size(), kMaxIds);
  std::copy_n(ids.begin(), n_, ids_.begin());
  if (o_.stall_cycles == 0) o_.stall_cycles = 1;
  missing_ = n_;
}

void CycleGate::start(std::int64_t now) noexcept {
  ++c_.cycles;
  started_ = now;
  completed_ = -1;
  seen_.fill(false);
  missing_ = n_;
}

void CycleGate::on_frame(const canopen::CanFrame& f) noexcept {
  if ((f.flags & (canopen::CanFrame::kErr | canopen::CanFrame::kExt)) != 0) return;
  for (std::size_t i = 0; i < n_; ++i) {
    if (ids_[i].id != f.id) continue;
    if (ids_[i].len >= 0 && ids_[i].len != static_cast<int>(f.len)) {
      ++c_.wrong_length;
      continue;
    }
    if (!seen_[i]) {
      seen_[i] = true;
      ever_[i] = true;
      --missing_;
    }
  }
}

std::int64_t CycleGate::bound_ns() const noexcept {
  if (o_.lost_min_ns <= 0) return o_.stall_ns;
  const double scaled = o_.lost_factor * static_cast<double>(recent_max_);
  const std::int64_t b =
      std::isfinite(scaled) && scaled < static_cast<double>(o_.stall_ns) ? static_cast<std::int64_t>(scaled) : o_.stall_ns;
  return std::clamp(b, std::min(o_.lost_min_ns, o_.stall_ns), o_.stall_ns);
}

bool CycleGate::free_pending() const noexcept {
  if (!o_.free_wait) return false;
  for (std::size_t i = 0; i < n_; ++i)
    if (ever_[i] && !seen_[i]) return true;
  return false;
}

std::int64_t CycleGate::deadline() const noexcept {
  if (missing_ == 0) return started_ + o_.min_cycle_ns;
  if (locked_) return started_ + bound_ns();
  // free-running: the period, then (free_wait) the identifiers seen before, at most stall_ns
  const std::int64_t period_end = started_ + o_.free_period_ns;
  return free_pending() ? std::max(period_end, started_ + o_.stall_ns) : period_end;
}

Verdict CycleGate::poll(std::int64_t now) noexcept {
  if (missing_ == 0) {
    if (completed_ < 0) completed_ = now;
    if (now - started_ < o_.min_cycle_ns) return Verdict::Wait;
    const std::int64_t d = completed_ - started_;
    recent_[recent_pos_] = d;
    recent_pos_ = (recent_pos_ + 1) % kWindow;
    recent_n_ = std::min(recent_n_ + 1, kWindow);
    recent_max_ = *std::max_element(recent_.begin(), recent_.begin() + static_cast<std::ptrdiff_t>(recent_n_));
    lost_in_row_ = 0;
    if (!locked_) {
      locked_ = true;
      ++c_.locks;
      return Verdict::Locked;
    }
    ++c_.complete;
    c_.complete_ns += d;
    c_.longest_ns = std::max(c_.longest_ns, d);
    return Verdict::Complete;
  }
  if (!locked_) {
    if (now < started_ + o_.free_period_ns) return Verdict::Wait;
    if (free_pending() && now < started_ + o_.stall_ns) return Verdict::Wait;
    return Verdict::FreeRun;
  }
  if (now < deadline()) return Verdict::Wait;
  ++c_.lost;
  c_.lost_ns += now - started_;
  for (std::size_t i = 0; i < n_; ++i)
    if (!seen_[i]) ++missed_[i];
  if (++lost_in_row_ >= o_.stall_cycles) {
    lost_in_row_ = 0;
    locked_ = false;
    ++c_.stalls;
    return Verdict::Stall;
  }
  return Verdict::Lost;
}

}  // namespace delta::lockstep
