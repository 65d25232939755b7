#pragma once
// SocketCAN transport: one raw CAN socket (PF_CAN, SOCK_RAW, CAN_RAW) bound to a named
// interface (can0, vcan0, ...).
//
// - Classic CAN, and CAN FD when SocketCanOptions::fd is set (CAN_RAW_FD_FRAMES; the
//   interface must have the CAN FD MTU of 72).
// - Receive filters are given to the kernel (CAN_RAW_FILTER), so other identifiers never
//   reach the process, and checked again in code; a frame that passes the kernel but not
//   the code check is dropped and counted in rx_filtered.
// - Error frames are enabled (CAN_RAW_ERR_FILTER, all classes by default), decoded
//   (can_error.hpp), counted, and handed up as frames with CanFrame::kErr.
// - Receive timestamps are the kernel's (SO_TIMESTAMPNS). The kernel stamps in
//   CLOCK_REALTIME; by default they are converted to CLOCK_MONOTONIC (the offset between
//   the clocks is read at each receive call), so they compare with the cycle clock.
// - send() never blocks (MSG_DONTWAIT): ENOBUFS/EAGAIN (queue full) -> QueueFull, counted
//   in tx_dropped. receive() takes a batch with one recvmmsg(MSG_DONTWAIT) per up to 32
//   frames. Kernel receive-queue drops (SO_RXQ_OVFL) are added to rx_overflow; the kernel
//   reports them with the next frame it queues, so a loss shows when traffic resumes.
// - No allocation after open(); open() itself allocates and returns clear errors.
#include <linux/can.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "delta/io/can_error.hpp"
#include "delta/io/can_filter.hpp"
#include "delta/io/transport.hpp"

struct mmsghdr;
struct iovec;

namespace delta::io {

enum class TimestampClock : std::uint8_t {
  Monotonic,  ///< kernel stamp converted to CLOCK_MONOTONIC ns (default)
  Realtime,   ///< kernel stamp as is: CLOCK_REALTIME ns since the epoch
};

struct SocketCanOptions {
  std::string interface = "can0";
  bool fd = false;                                  ///< accept and send CAN FD frames
  std::vector<CanFilter> filters{CanFilter::all()};  ///< at most FilterSet::kMax; empty: no data frames
  bool kernel_filters = true;  ///< false: no CAN_RAW_FILTER, only the check in code (tests)
  std::uint32_t error_mask = can_err::kClassMask;   ///< error classes received; 0 disables
  bool loopback = true;       ///< CAN_RAW_LOOPBACK: other sockets on this host see our frames
  bool receive_own = false;   ///< CAN_RAW_RECV_OWN_MSGS
  int send_buffer_bytes = 0;  ///< SO_SNDBUF if > 0 (small values make the queue fill early)
  int receive_buffer_bytes = 0;  ///< SO_RCVBUF if > 0
  TimestampClock clock = TimestampClock::Monotonic;
};

class SocketCanTransport final : public Transport {
 public:
  /// Open and bind the socket. On failure returns nullptr and a message in `error` that
  /// names the interface and the cause (no CAN in the kernel, no such interface, not a CAN
  /// interface, interface down, no CAN FD MTU, a refused socket option).
  static std::unique_ptr<SocketCanTransport> open(const SocketCanOptions& options, std::string& error);
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  SendResult send(const CanFrame& f) noexcept override;
  std::size_t receive(CanFrame* out, std::size_t max) noexcept override;
  /// poll() for input; negative timeout waits for ever. True if a frame (or error frame)
  /// is waiting.
  bool wait_readable(std::int64_t timeout_ns) noexcept override;
  const TransportStats& stats() const noexcept override { return stats_; }
  [[nodiscard]] bool monotonic_rx_timestamps() const noexcept override {
    return options_.clock == TimestampClock::Monotonic;
  }

  [[nodiscard]] int native_handle() const noexcept { return fd_; }
  [[nodiscard]] const std::string& interface() const noexcept { return options_.interface; }
  [[nodiscard]] bool fd_enabled() const noexcept { return options_.fd; }
  /// errno of the last failed send or receive (0 if none).
  [[nodiscard]] int last_errno() const noexcept { return last_errno_; }
  /// The most recent error frame, decoded, and the bus state it implied.
  [[nodiscard]] const CanErrorInfo& last_error() const noexcept { return last_error_; }
  [[nodiscard]] BusState bus_state() const noexcept { return bus_state_; }

  static constexpr std::size_t kBatch = 32;

 private:
  SocketCanTransport(int fd, SocketCanOptions options);

  int fd_;
  SocketCanOptions options_;
  FilterSet filters_;
  TransportStats stats_;
  CanErrorInfo last_error_;
  BusState bus_state_ = BusState::Unknown;
  int last_errno_ = 0;
  std::uint32_t last_drop_count_ = 0;
  struct Batch;
  std::unique_ptr<Batch> batch_;
};

/// Kernel frame from a CanFrame. Returns false for a frame that valid_frame() refuses.
/// `fd_out` says whether it must go out as a canfd_frame (CANFD_MTU bytes) or a classic
/// can_frame (CAN_MTU bytes, the first 16 bytes of `out`).
bool to_kernel(const CanFrame& in, canfd_frame& out, bool& fd_out) noexcept;

/// CanFrame from `nbytes` read from a raw socket (CAN_MTU or CANFD_MTU). Error frames get
/// kErr and the class bits in id. Returns false for a wrong size or length (malformed).
/// The timestamp is left 0.
bool from_kernel(const canfd_frame& in, std::size_t nbytes, CanFrame& out) noexcept;

}  // namespace delta::io
