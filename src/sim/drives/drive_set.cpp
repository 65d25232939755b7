#include "delta/sim/drives/drive_set.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <ctime>

namespace delta::sim::drives {

DriveSet::DriveSet(io::Transport& bus, Plant& plant, const DriveParams* params, std::size_t n,
                   Advance mode)
    : bus_(bus), plant_(plant), mode_(mode) {
  n = std::min({n, kMaxDrives, plant.axes()});
  drives_.reserve(n);
  for (std::size_t i = 0; i < n; ++i) drives_.emplace_back(params[i]);
  tau_.assign(plant.axes(), 0.0);
  // Holding brakes engaged from power-on (the drives are off).
  for (std::size_t i = 0; i < n; ++i)
    if (params[i].brake) {
      any_brake_ = true;
      brakes_ok_ = plant_.set_brake(i, true) && brakes_ok_;
    }
}

std::size_t DriveSet::substeps_per_cycle() const noexcept {
  if (drives_.empty()) return 1;
  const double t = drives_[0].cycle_period_s() * drives_[0].params().internal_rate_hz;
  return static_cast<std::size_t>(std::max(1LL, std::llround(t)));
}

double DriveSet::substep_s() const noexcept {
  if (drives_.empty()) return 1e-3;
  return drives_[0].cycle_period_s() / static_cast<double>(substeps_per_cycle());
}

void DriveSet::emit(const CanFrame& f) noexcept {
  if (bus_.send(f) != io::SendResult::Ok) ++tx_dropped_;
}

void DriveSet::start(std::int64_t now_ns) noexcept {
  for (std::size_t i = 0; i < drives_.size(); ++i) drives_[i].sense(plant_.joint(i));
  for (auto& d : drives_) d.start(now_ns, *this);
  motion_ns_ = now_ns;
  started_ = true;
}

void DriveSet::one_substep(double dt) noexcept {
  for (std::size_t i = 0; i < drives_.size(); ++i) tau_[i] = drives_[i].substep(dt, *this);
  if (any_brake_)
    for (std::size_t i = 0; i < drives_.size(); ++i)
      if (drives_[i].params().brake) (void)plant_.set_brake(i, drives_[i].brake_engaged());
  plant_.step(dt, tau_.data());
  for (std::size_t i = 0; i < drives_.size(); ++i) drives_[i].sense(plant_.joint(i));
  ++substeps_;
}

void DriveSet::advance_cycle() noexcept {
  const std::size_t n = substeps_per_cycle();
  const double dt = substep_s();
  for (std::size_t k = 0; k < n; ++k) one_substep(dt);
  ++cycles_;
}

std::size_t DriveSet::poll(std::int64_t now_ns) noexcept {
  std::array<CanFrame, kRxBatch> rx;
  std::size_t total = 0;
  for (;;) {
    const std::size_t got = bus_.receive(rx.data(), rx.size());
    for (std::size_t k = 0; k < got; ++k) {
      const CanFrame& f = rx[k];
      for (auto& d : drives_) d.handle(f, now_ns, *this);
      if (mode_ == Advance::LockStep && f.id == canopen::kSyncId && f.len <= 1 &&
          (f.flags & (CanFrame::kErr | CanFrame::kRtr | CanFrame::kExt)) == 0)
        advance_cycle();
    }
    total += got;
    if (got < rx.size()) break;
  }
  for (auto& d : drives_) d.tick(now_ns, *this);
  return total;
}

std::int64_t DriveSet::next_substep_ns() const noexcept {
  return motion_ns_ + static_cast<std::int64_t>(std::llround(substep_s() * 1e9));
}

std::size_t DriveSet::advance_to(std::int64_t now_ns) noexcept {
  if (mode_ != Advance::RealTime || !started_) return 0;
  const double dt = substep_s();
  const auto dt_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  const std::int64_t max_steps = 2 * static_cast<std::int64_t>(substeps_per_cycle());
  std::int64_t due = (now_ns - motion_ns_) / dt_ns;
  if (due <= 0) return 0;
  if (due > max_steps) {
    overruns_ += static_cast<std::uint64_t>(due - max_steps);
    motion_ns_ += (due - max_steps) * dt_ns;
    due = max_steps;
  }
  for (std::int64_t k = 0; k < due; ++k) one_substep(dt);
  motion_ns_ += due * dt_ns;
  return static_cast<std::size_t>(due);
}

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

void run(DriveSet& set, const std::atomic<bool>& stop, void (*on_poll)(DriveSet&, void*),
         void* user) {
  set.start(monotonic_ns());
  while (!stop.load(std::memory_order_relaxed)) {
    const std::int64_t now = monotonic_ns();
    set.poll(now);
    if (on_poll) on_poll(set, user);
    set.advance_to(monotonic_ns());
    std::int64_t wait = 1'000'000;  // timers need a millisecond resolution
    if (set.mode() == Advance::RealTime)
      wait = std::clamp<std::int64_t>(set.next_substep_ns() - monotonic_ns(), 0, wait);
    set.bus_wait(wait);
  }
}

DriveSetThread::DriveSetThread(DriveSet& set) : th_([this, &set] { run(set, stop_); }) {}

DriveSetThread::~DriveSetThread() { stop(); }

void DriveSetThread::stop() {
  stop_.store(true);
  if (th_.joinable()) th_.join();
}

}  // namespace delta::sim::drives
