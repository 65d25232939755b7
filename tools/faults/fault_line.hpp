#pragma once
// One direction of delta-canbridge: the fault schedule between a receiving and a sending
// CAN interface. Pure: no sockets, no clock of its own (the caller passes now_ns), no
// allocation after construction. Deterministic: the same seed, options and frame sequence
// give the same decisions, whatever the timing (times only decide WHEN a frame leaves).
//
// For each frame pushed (in arrival order):
//   1. Frames that are not subject to faults (before arm() when `wait_for_arm` is set,
//      before `start_after_ns` (counted from arm() then), before `start_after_syncs` SYNCs
//      have passed, or with an identifier outside `ids`) are
//      forwarded unchanged, after `delay_ns` only if `delay_all` is set.
//   2. A subject frame gets index i = 0, 1, 2, ... (subject frames only). Three uniform
//      numbers u_drop, u_dup, u_reorder in [0, 1) are drawn for EVERY subject frame, in
//      this order, so one option's decisions do not depend on the others' settings.
//   3. Burst: if burst_every > 0 and (i mod burst_every) < burst_len, the frame is dropped
//      (K = burst_len consecutive subject frames lost out of every M = burst_every).
//   4. Random loss: u_drop < drop_p drops it.
//   5. Duplicate: u_dup < dup_p sends it twice (back to back).
//   6. Reorder (swap neighbours): if a frame is held, this frame goes first and the held
//      one right after it. Otherwise u_reorder < reorder_p holds this frame until the next
//      frame passes (or until `reorder_hold_max_ns`, then it leaves alone).
//   7. Delay: everything forwarded from a subject frame leaves delay_ns after it came in.
// Constant delay keeps the order; reordering comes only from step 6.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "delta/canopen/frame.hpp"

namespace delta::faults {

using canopen::CanFrame;

/// An identifier range [lo, hi] (11-bit identifiers, inclusive).
struct IdRange {
  std::uint32_t lo = 0, hi = 0x7FF;
};

struct LineOptions {
  std::uint64_t seed = 1;
  double drop_p = 0.0;                 ///< probability of losing a subject frame, 0..1
  std::uint32_t burst_len = 0;         ///< K: frames lost in a row ...
  std::uint32_t burst_every = 0;       ///< ... out of every M subject frames (0: no bursts)
  std::int64_t delay_ns = 0;           ///< added latency of subject frames [ns]
  bool delay_all = false;              ///< delay also the frames not subject to faults
  double dup_p = 0.0;                  ///< probability of sending a subject frame twice
  double reorder_p = 0.0;              ///< probability of swapping a subject frame with the next
  std::int64_t reorder_hold_max_ns = 20'000'000;  ///< a held frame leaves alone after this
  std::int64_t start_after_ns = 0;     ///< faults only from this time on (relative to start_ns)
  std::uint64_t start_after_syncs = 0; ///< ... and only after this many SYNCs (id 0x080) passed
  bool wait_for_arm = false;           ///< faults only after arm() (the bridge: SIGUSR1)
  std::vector<IdRange> ids;            ///< subject identifiers (empty: all)
};

/// What happened on one line, for the exit summary.
struct LineCounts {
  std::uint64_t in = 0;           ///< frames pushed
  std::uint64_t subject = 0;      ///< of them subject to faults
  std::uint64_t out = 0;          ///< frames handed out by pop_due (duplicates included)
  std::uint64_t dropped_random = 0;
  std::uint64_t dropped_burst = 0;
  std::uint64_t duplicated = 0;   ///< extra copies sent
  std::uint64_t reordered = 0;    ///< swaps done
  std::uint64_t delayed = 0;      ///< frames held back by delay_ns > 0
  std::uint64_t overflow = 0;     ///< frames lost because the queue was full
  std::uint64_t syncs = 0;        ///< SYNC frames seen
  [[nodiscard]] std::uint64_t dropped() const { return dropped_random + dropped_burst + overflow; }
};

/// splitmix64: a small, portable generator (the same numbers on every platform and
/// standard library, unlike std::uniform_real_distribution).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1) with 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

 private:
  std::uint64_t s_;
};

class FaultLine {
 public:
  static constexpr std::size_t kQueue = 4096;  ///< frames in flight (delay queue)

  /// Throws std::invalid_argument for probabilities outside [0, 1], burst_len > burst_every,
  /// negative times or an empty id range.
  FaultLine(LineOptions opt, std::int64_t start_ns);

  /// One received frame at now_ns. No allocation.
  void push(const CanFrame& f, std::int64_t now_ns) noexcept;
  /// Frames due at now_ns, in order, at most `max` per call. Returns how many were written.
  std::size_t pop_due(std::int64_t now_ns, CanFrame* out, std::size_t max) noexcept;
  /// Earliest time a queued or held frame becomes due, or -1 if none waits.
  [[nodiscard]] std::int64_t next_due_ns() const noexcept;
  /// Faults may start from now_ns on (start_after_ns counts from here). No allocation.
  void arm(std::int64_t now_ns) noexcept {
    if (!armed_) start_ns_ = now_ns;
    armed_ = true;
  }
  /// True once faults apply (after the start time and SYNC count). Updated by push().
  [[nodiscard]] bool active() const noexcept { return active_; }
  [[nodiscard]] const LineCounts& counts() const noexcept { return n_; }
  [[nodiscard]] const LineOptions& options() const noexcept { return opt_; }

 private:
  bool subject(const CanFrame& f, std::int64_t now_ns) noexcept;
  void enqueue(const CanFrame& f, std::int64_t due_ns) noexcept;

  struct Item {
    CanFrame f;
    std::int64_t due_ns;
  };
  LineOptions opt_;
  std::int64_t start_ns_;
  SplitMix64 rng_;
  LineCounts n_;
  bool active_ = false;
  bool armed_ = false;
  std::uint64_t index_ = 0;  ///< subject frames so far
  std::vector<Item> q_;      ///< ring of kQueue items, allocated once
  std::size_t head_ = 0, size_ = 0;
  bool held_ = false;
  Item hold_{};              ///< a frame waiting for its neighbour (reorder)
};

/// Parses "LO-HI,ID,..." (hex with 0x or decimal) into ranges; throws std::invalid_argument.
std::vector<IdRange> parse_id_ranges(const std::string& s);

/// The exit summary line of one direction: "NAME: in N, subject N, out N, dropped N (random N,
/// burst N, overflow N), duplicated N, reordered N, delayed N, syncs N".
std::string describe(const std::string& name, const LineCounts& c);

}  // namespace delta::faults
