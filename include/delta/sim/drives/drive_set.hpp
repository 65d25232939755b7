#pragma once
// Several simulated drives and one plant in one process, on one Transport.
//
// Drive i of the set drives axis i of the plant. All drives share the substep length:
// dt = T / N with T the SYNC period (0x1006 of the first drive) and
// N = max(1, round(T * internal_rate_hz of the first drive)).
//
// Two ways to advance the motion:
//  - RealTime: advance_to(now) runs the substeps due by the monotonic clock (a thread
//    calls poll() and advance_to() in a loop; see run() below). SYNC frames only latch
//    set-points and trigger TPDOs.
//  - LockStep: the motion advances exactly one cycle (N substeps) per received SYNC,
//    right after every drive has handled that SYNC (TPDOs sent with the state at the
//    SYNC, RPDOs received before it applied). Nothing else moves the plant. The contract:
//    given the same sequence of frames, the same TPDO content comes back, bit for bit,
//    however slow or loaded the machine is. Frames queued behind a SYNC in the same
//    receive batch are handled after that cycle's advance, exactly as if they had
//    arrived later. The communication timers (heartbeat producer and consumer, event
//    timers, fault injection) still use the `now_ns` given to poll(); tests pass a
//    simulated clock for full determinism, the tool passes the monotonic clock so that
//    heartbeats keep flowing while the master boots. Consequence: when the master (and
//    with it the SYNC) goes away, a heartbeat time-out is still detected and reported,
//    but the quick stop ramp only runs in real-time mode; in lock-step the motion stays
//    frozen where the last SYNC left it.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include "delta/io/transport.hpp"
#include "delta/sim/drives/drive_params.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/drives/sim_drive.hpp"

namespace delta::sim::drives {

enum class Advance : std::uint8_t { RealTime, LockStep };

class DriveSet final : private FrameSink {
 public:
  static constexpr std::size_t kMaxDrives = 8;
  static constexpr std::size_t kRxBatch = 64;

  /// `n` drives (at most kMaxDrives and plant.axes()); allocates here, never later.
  DriveSet(io::Transport& bus, Plant& plant, const DriveParams* params, std::size_t n,
           Advance mode);

  /// Sense the initial plant state and power on every drive (boot-up frames).
  void start(std::int64_t now_ns) noexcept;
  /// Receive and handle every pending frame, then run the timers at now_ns. In
  /// lock-step, each SYNC advances the motion one cycle. Returns frames received.
  std::size_t poll(std::int64_t now_ns) noexcept;
  /// Real-time mode: run the substeps due up to now_ns (at most two cycles' worth;
  /// the rest is skipped and counted as overrun). Returns substeps run.
  std::size_t advance_to(std::int64_t now_ns) noexcept;
  /// One cycle of N substeps (what a SYNC does in lock-step).
  void advance_cycle() noexcept;

  [[nodiscard]] std::size_t size() const noexcept { return drives_.size(); }
  [[nodiscard]] SimDrive& drive(std::size_t i) noexcept { return drives_[i]; }
  [[nodiscard]] const SimDrive& drive(std::size_t i) const noexcept { return drives_[i]; }
  [[nodiscard]] Plant& plant() noexcept { return plant_; }
  [[nodiscard]] Advance mode() const noexcept { return mode_; }
  [[nodiscard]] std::size_t substeps_per_cycle() const noexcept;
  [[nodiscard]] double substep_s() const noexcept;
  [[nodiscard]] std::uint64_t cycles() const noexcept { return cycles_; }      ///< lock-step advances
  [[nodiscard]] std::uint64_t substeps() const noexcept { return substeps_; }
  [[nodiscard]] std::uint64_t overruns() const noexcept { return overruns_; }  ///< skipped substeps
  [[nodiscard]] std::uint64_t tx_dropped() const noexcept { return tx_dropped_; }
  /// False if a drive has a holding brake (DriveParams::brake) and the plant has no brakes.
  [[nodiscard]] bool brakes_supported() const noexcept { return brakes_ok_; }
  /// Block on the transport until a frame arrives or timeout_ns passes.
  bool bus_wait(std::int64_t timeout_ns) noexcept { return bus_.wait_readable(timeout_ns); }
  /// Next time advance_to() has work (real-time mode).
  [[nodiscard]] std::int64_t next_substep_ns() const noexcept;

 private:
  void emit(const CanFrame& f) noexcept override;
  void one_substep(double dt) noexcept;

  io::Transport& bus_;
  Plant& plant_;
  Advance mode_;
  std::vector<SimDrive> drives_;
  std::vector<double> tau_;
  std::int64_t motion_ns_ = 0;  ///< real-time mode: time the motion has reached
  bool started_ = false;
  std::uint64_t cycles_ = 0;
  std::uint64_t substeps_ = 0;
  std::uint64_t overruns_ = 0;
  std::uint64_t tx_dropped_ = 0;
  bool any_brake_ = false;  ///< a drive has a holding brake
  bool brakes_ok_ = true;
};

/// Monotonic clock [ns] (CLOCK_MONOTONIC).
std::int64_t monotonic_ns() noexcept;

/// The loop of a process that hosts a drive set: poll, advance (real time), sleep on
/// the transport until the next substep or 1 ms, until `stop` becomes true. Calls
/// start() first. `on_poll`, if given, runs after each poll (logging, outside the set).
void run(DriveSet& set, const std::atomic<bool>& stop, void (*on_poll)(DriveSet&, void*) = nullptr,
         void* user = nullptr);

/// run() on a thread of its own, for processes that host the drives next to other code
/// (e.g. a master on another loopback port). Stops and joins in the destructor. The
/// drive set must not be touched by other threads while it runs; read it after stop().
class DriveSetThread {
 public:
  explicit DriveSetThread(DriveSet& set);
  ~DriveSetThread();
  DriveSetThread(const DriveSetThread&) = delete;
  DriveSetThread& operator=(const DriveSetThread&) = delete;
  void stop();

 private:
  std::atomic<bool> stop_{false};
  std::thread th_;
};

}  // namespace delta::sim::drives
