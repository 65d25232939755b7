#pragma once
// Per-cycle telemetry: the cycle pushes one fixed-size record into a preallocated
// single-producer / single-consumer ring (no allocation, no lock, no system call; a full
// ring counts a drop); a non-real-time TelemetryWriter thread drains it to CSV.
//
// CSV columns (SI units, full double precision, %.17g):
//   cycle                           the node's control cycle (SYNC cycles since start; with
//                                   telemetry.decimation > 1 every n-th is recorded)
//   t_s                             the cycle's time on the node's clock, seconds since the
//                                   first record: under deltactd the wall clock (CLOCK_MONOTONIC
//                                   at the cycle's start), in process (delta-closedloop sim) the
//                                   simulated clock. Not the trajectory's time: a lock-step run
//                                   on a slow machine takes much longer than the period per
//                                   cycle. Trajectory time = (cycle - first cycle) x period.
//   state (SupervisorState number),
//   latency_us (wake-up latency of the cycle), pose_flags, guard (bits of the output guard),
//   x_d, y_d, z_d, phi_d            desired Cartesian pose [m, rad]
//   x, y, z                         FK of the measured crank angles [m] (NaN if FK failed)
//   q_d1..q_d4, qd_d1..qd_d4        desired joint position [rad] and speed [rad/s]
//   q1..q4, qd1..qd4                measured joint position and speed
//   tau_ff1..4                      model feedforward [N m]
//   tau_cmd1..4                     commanded torque (CST) or torque offset (CSP) [N m]
//   tau1..4                         measured torque (0x6077) [N m]
//   payload_est                     the online payload estimate [kg] (NaN: control.payload_estimation off)
//   payload_belief                  the payload the model used [kg]
// Identification (delta-ident fit) reads t_s, state, x, y, z, q1..q4, qd1..qd4 and
// tau1..4: the measured state and the drives' actual torque at the joint side, sampled
// together at the SYNC of the row's feedback, at full rate (telemetry.decimation: 1).
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

namespace delta::node {

struct TelemetryRecord {
  std::uint64_t cycle = 0;
  std::int64_t t_ns = 0;
  std::int64_t latency_ns = 0;
  std::uint8_t state = 0;
  std::uint8_t guard = 0;
  std::uint16_t pose_flags = 0;
  std::array<double, 4> p_d{};  ///< x, y, z, phi desired
  std::array<double, 3> p{};    ///< FK of the measured q
  std::array<double, 4> q_d{}, qd_d{}, q{}, qd{}, tau_ff{}, tau_cmd{}, tau{};
  double payload_est = 0.0;
  double payload_belief = 0.0;
};

/// SPSC ring of records with a capacity fixed at construction (rounded up to a power
/// of two). push() from the real-time thread, pop() from the writer.
class TelemetryRing {
 public:
  explicit TelemetryRing(std::size_t capacity);
  bool push(const TelemetryRecord& r) noexcept;
  bool pop(TelemetryRecord& r) noexcept;
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::size_t capacity() const noexcept { return mask_ + 1; }

 private:
  std::unique_ptr<TelemetryRecord[]> slots_;
  std::size_t mask_;
  alignas(64) std::atomic<std::uint64_t> head_{0};  ///< next write (producer)
  alignas(64) std::atomic<std::uint64_t> tail_{0};  ///< next read (consumer)
  std::atomic<std::uint64_t> dropped_{0};
};

/// The CSV header line (without a newline).
const char* telemetry_csv_header();
/// Writes one record as a CSV line; `t0_ns` is subtracted from t_ns.
void write_telemetry_csv(std::FILE* f, const TelemetryRecord& r, std::int64_t t0_ns);

/// Drains a ring to a CSV file or FIFO on its own thread (every `poll_ms`). The output
/// never blocks the writer: `fd` is written without blocking (open it O_NONBLOCK; a FIFO
/// best O_RDWR, so that a reader going away is no error), what the reader does not take
/// waits in a buffer of at most `max_pending` bytes, and while that is full no record is
/// taken from the ring (which then counts its drops). A write error (EPIPE, ENOSPC, ...)
/// ends the output; the records after it are counted as lost.
class TelemetryWriter {
 public:
  TelemetryWriter(TelemetryRing& ring, int fd, int poll_ms = 20, std::size_t max_pending = std::size_t{1} << 20);
  ~TelemetryWriter();  ///< stop()
  TelemetryWriter(const TelemetryWriter&) = delete;
  TelemetryWriter& operator=(const TelemetryWriter&) = delete;
  void start();
  /// Stops the thread, then writes what is left for at most `flush_ms` (a stalled reader
  /// cannot hold up the exit); what is still unwritten is counted in lost(). The fd is
  /// not closed.
  void stop(int flush_ms = 1000);
  /// Takes records while the buffer has room and writes what the output takes; returns
  /// the records taken.
  std::size_t drain_once();
  /// Records taken from the ring and written in full.
  [[nodiscard]] std::uint64_t written() const noexcept { return written_.load(std::memory_order_relaxed); }
  /// Records taken from the ring but not written (output error, or left at stop()).
  [[nodiscard]] std::uint64_t lost() const noexcept { return lost_.load(std::memory_order_relaxed); }
  /// errno of the write error that ended the output (0: none).
  [[nodiscard]] int error() const noexcept { return error_.load(std::memory_order_relaxed); }

 private:
  bool flush_pending();
  TelemetryRing& ring_;
  int fd_;
  int poll_ms_;
  std::size_t max_pending_;
  std::FILE* fmt_ = nullptr;  ///< formats one line into line_ (write_telemetry_csv)
  std::array<char, 16384> line_{};
  std::string pending_;
  std::size_t pending_off_ = 0;
  std::uint64_t pending_records_ = 0;  ///< complete lines in pending_ after pending_off_
  bool header_done_ = false;
  bool have_t0_ = false;
  std::int64_t t0_ = 0;
  std::atomic<bool> run_{false};
  std::atomic<std::uint64_t> written_{0}, lost_{0};
  std::atomic<int> error_{0};
  std::thread thread_;
};

}  // namespace delta::node
