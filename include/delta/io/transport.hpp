#pragma once
// The transport seam: everything above it (CANopen master, simulated drives, the
// control cycle) talks to a Transport and never knows whether it is SocketCAN or the
// in-process loopback. All calls are non-blocking unless stated and never allocate.
#include <cstddef>
#include <cstdint>

#include "delta/canopen/frame.hpp"

namespace delta::io {

using canopen::CanFrame;

/// Counters every transport keeps; read them from any thread after the cycle.
struct TransportStats {
  std::uint64_t tx_frames = 0;
  std::uint64_t rx_frames = 0;
  std::uint64_t tx_dropped = 0;     ///< transmit queue full (ENOBUFS/EAGAIN): frame not sent
  std::uint64_t rx_filtered = 0;    ///< frames refused by the identifier check in code
  std::uint64_t error_frames = 0;   ///< controller error frames seen
  std::uint64_t bus_off = 0;        ///< bus-off events
  std::uint64_t error_passive = 0;  ///< error-passive events
  std::uint64_t error_warning = 0;  ///< error-warning events (an error counter reached 96)
  std::uint64_t restarted = 0;      ///< controller restarts after bus-off
  std::uint64_t rx_overflow = 0;    ///< frames lost on receive (controller or socket overflow)
  std::uint64_t tx_errors = 0;      ///< send failed for a reason other than a full queue
  std::uint64_t rx_errors = 0;      ///< receive failed (socket error) or malformed frame
};

enum class SendResult : std::uint8_t { Ok, QueueFull, Error };

class Transport {
 public:
  virtual ~Transport() = default;
  /// Queue one frame for transmission. Never blocks: a full queue returns QueueFull
  /// and is counted in stats().tx_dropped.
  virtual SendResult send(const CanFrame& f) noexcept = 0;
  /// Take up to `max` received frames. Returns the number taken (0 if none).
  virtual std::size_t receive(CanFrame* out, std::size_t max) noexcept = 0;
  /// Block until a frame is available or `timeout_ns` elapses (not for the RT cycle's
  /// hot path unless it is SYNC-driven). Returns false on timeout.
  virtual bool wait_readable(std::int64_t timeout_ns) noexcept = 0;
  virtual const TransportStats& stats() const noexcept = 0;
  /// True if received frames carry their receive time in CanFrame::timestamp_ns on
  /// CLOCK_MONOTONIC (the clock of the real-time cycle), so that ages measured from them
  /// (heartbeat consumer times) do not include the wait until a cycle took the frame.
  [[nodiscard]] virtual bool monotonic_rx_timestamps() const noexcept { return false; }
};

}  // namespace delta::io
