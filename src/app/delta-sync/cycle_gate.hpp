#pragma once
// The decision of delta-sync, without a bus: when the next SYNC is due.
//
// A cycle starts when a SYNC goes out (start()). The frames seen on the bus after it are
// fed to on_frame(); each awaited identifier counts once per cycle, and only with its
// expected data length when one is given (a short foreign frame on a PDO's identifier
// must not end the cycle before the real PDO arrived). poll() says whether, and why, the
// next SYNC is due:
//   - every awaited frame seen: Locked (the first complete cycle) or Complete;
//   - not locked (drives booting, or after a stall): FreeRun once free_period_ns passed;
//   - locked but incomplete at the cycle's bound: Lost (a frame went missing, e.g. on a
//     lossy line; the clock stays locked), or Stall once stall_cycles such cycles came in a
//     row (the clock returns to free-running until the next complete cycle).
// The bound of a locked cycle: stall_ns if lost_min_ns is 0 (then stall_cycles 1 is the
// historical rule: the first incomplete cycle is a stall); otherwise
//   clamp(lost_factor x the longest of the last kWindow complete cycles, lost_min_ns, stall_ns)
// so that a lost frame costs a few normal cycle lengths, however slow the machine is.
// A frame that is late beyond the bound (not lost) then counts for the next cycle.
// With min_cycle_ns > 0 a complete cycle is not closed before min_cycle_ns after its SYNC:
// lock-step then never runs faster than the configured period in wall-clock time, so that
// everything timed on the wall clock (heartbeats, their time-outs) meets the trajectory no
// later than on a real bus, however fast the machine is; a slow machine only slows it.
// The cycle length recorded (longest, the bound's window) is the time to the last frame.
// With free_wait, a free-running cycle (not locked) also waits for the awaited identifiers
// that have been seen in an earlier cycle (the drives' TPDOs once they answer SYNC), up to
// stall_ns: the SYNCs before the lock then come no faster than the drives answer them (a
// drive that advances its plant one cycle per SYNC never falls behind a queue of them);
// identifiers never seen yet (drives still booting, the node's RPDOs before enabling)
// do not hold the clock.
// Times are CLOCK_MONOTONIC nanoseconds. No allocation after construction, no exceptions.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "delta/canopen/frame.hpp"

namespace delta::lockstep {

/// An awaited identifier (11-bit) and its data length in bytes (-1: any length).
struct WaitId {
  std::uint32_t id = 0;
  int len = -1;
};

struct GateOptions {
  std::int64_t free_period_ns = 4'000'000;  ///< SYNC period while not locked
  std::int64_t stall_ns = 3'000'000'000;    ///< the longest a locked cycle waits
  std::int64_t lost_min_ns = 0;             ///< shortest bound of a locked cycle; 0: stall_ns always
  double lost_factor = 4.0;                 ///< bound = factor x the longest recent complete cycle
  std::uint32_t stall_cycles = 1;           ///< incomplete locked cycles in a row that make a stall
  std::int64_t min_cycle_ns = 0;            ///< a complete cycle lasts at least this long; 0: no pacing
  bool free_wait = false;                   ///< free-running: wait for the identifiers seen before
};

enum class Verdict : std::uint8_t {
  Wait,      ///< not yet
  Locked,    ///< first complete cycle: locked from now on
  Complete,  ///< a locked cycle with all its frames
  Lost,      ///< a locked cycle closed at its bound with frames missing (still locked)
  Stall,     ///< ... and the stall_cycles-th in a row: free-running again
  FreeRun,   ///< not locked: the free-running period passed
};

struct GateCounts {
  std::uint64_t cycles = 0;           ///< cycles started (SYNCs)
  std::uint64_t complete = 0;         ///< locked cycles with every frame (not the locking one)
  std::uint64_t locks = 0;
  std::uint64_t lost = 0;             ///< locked cycles closed at the bound (stalls included)
  std::uint64_t stalls = 0;
  std::uint64_t wrong_length = 0;     ///< frames on an awaited identifier with another length
  std::int64_t longest_ns = 0;        ///< longest complete locked cycle
  std::int64_t complete_ns = 0;       ///< time in complete locked cycles
  std::int64_t lost_ns = 0;           ///< time in locked cycles closed at the bound
};

class CycleGate {
 public:
  static constexpr std::size_t kMaxIds = 64;
  static constexpr std::size_t kWindow = 64;

  /// ids: 1..kMaxIds entries (more are ignored). Call start() before the first poll().
  CycleGate(std::span<const WaitId> ids, const GateOptions& opt) noexcept;

  /// A SYNC went out at `now`: a new cycle.
  void start(std::int64_t now) noexcept;
  /// A frame seen on the bus during the cycle (error and 29-bit frames are ignored).
  void on_frame(const canopen::CanFrame& f) noexcept;
  /// Whether the next SYNC is due at `now`, and why (updates the counts and the lock).
  Verdict poll(std::int64_t now) noexcept;
  /// When the current cycle ends at the latest if frames are missing.
  [[nodiscard]] std::int64_t deadline() const noexcept;
  /// The bound of a locked cycle as it stands (see the header).
  [[nodiscard]] std::int64_t bound_ns() const noexcept;
  /// free_wait: an identifier seen in an earlier cycle is still missing in this one.
  [[nodiscard]] bool free_pending() const noexcept;

  [[nodiscard]] bool locked() const noexcept { return locked_; }
  [[nodiscard]] std::size_t missing() const noexcept { return missing_; }
  [[nodiscard]] std::size_t size() const noexcept { return n_; }
  [[nodiscard]] const WaitId& id(std::size_t i) const noexcept { return ids_[i]; }
  /// Locked cycles closed at the bound without identifier i.
  [[nodiscard]] std::uint64_t missed(std::size_t i) const noexcept { return missed_[i]; }
  [[nodiscard]] const GateCounts& counts() const noexcept { return c_; }

 private:
  std::array<WaitId, kMaxIds> ids_{};
  std::array<bool, kMaxIds> seen_{};
  std::array<bool, kMaxIds> ever_{};  ///< seen in some cycle (free_wait)
  std::array<std::uint64_t, kMaxIds> missed_{};
  std::array<std::int64_t, kWindow> recent_{};  ///< durations of the last complete cycles
  std::size_t n_ = 0, missing_ = 0, recent_n_ = 0, recent_pos_ = 0;
  GateOptions o_;
  bool locked_ = false;
  std::uint32_t lost_in_row_ = 0;
  std::int64_t started_ = 0, recent_max_ = 0;
  std::int64_t completed_ = -1;  ///< when the cycle's last frame was first seen by poll(); -1: not yet
  GateCounts c_;
};

}  // namespace delta::lockstep
