#pragma once
// An in-process CAN bus for tests: N ports, each a delta::io::Transport. A frame sent on
// one port is received by every other port (not by the sender, like a raw socket without
// CAN_RAW_RECV_OWN_MSGS), in send order.
//
// Design: one fixed-capacity single-producer/single-consumer ring per (sender, receiver)
// pair, allocated in the constructor; nothing allocates or locks afterwards. Every frame
// gets a bus-wide sequence number when it is sent; a receiver merges its incoming rings by
// that number, so frames sent one after another (by one thread, or by threads that
// synchronise) arrive in that order everywhere. Frames sent truly concurrently by two
// ports may be seen in either order, as on a real bus where arbitration decides.
//
// Threading: each port may be used by its own thread (send, receive, wait_readable,
// set_filters, stats all from that one thread); different ports from different threads.
//
// Full queue: a send is all-or-nothing. If the ring towards any other port is full (that
// port has not read its frames), the frame goes to nobody, send() returns QueueFull and
// tx_dropped counts it. A port that is never read therefore stalls the bus after
// `queue_capacity` frames; call detach() on ports a test does not read.
//
// Filters: each port has an acceptance filter list with SocketCAN's semantics (see
// can_filter.hpp), applied when the port receives; a refused frame is consumed and counted
// in rx_filtered. Error frames (CanFrame::kErr, which a test may send on any port to
// simulate a controller error) bypass the id filters, are delivered when their class
// matches the port's error mask, and are decoded into the error counters of the stats.
//
// Timestamps: timestamp_ns of a received frame is CLOCK_MONOTONIC at send time, in ns.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "delta/io/can_filter.hpp"
#include "delta/io/transport.hpp"

namespace delta::io {

class LoopbackBus;

class LoopbackPort final : public Transport {
 public:
  SendResult send(const CanFrame& f) noexcept override;
  std::size_t receive(CanFrame* out, std::size_t max) noexcept override;
  /// Polls the incoming rings, sleeping about 20 µs between polls. Negative timeout waits
  /// for ever. True as soon as any frame is queued for this port (even one the filters
  /// will refuse).
  bool wait_readable(std::int64_t timeout_ns) noexcept override;
  const TransportStats& stats() const noexcept override { return stats_; }

  /// Replace the acceptance filters (at most FilterSet::kMax). Empty list: accept no data
  /// frames. Returns false if the list is too long.
  bool set_filters(std::span<const CanFilter> filters) noexcept { return filters_.assign(filters); }
  /// Error classes (can_err::k*) delivered to this port; default all, 0 disables.
  void set_error_mask(std::uint32_t mask) noexcept { err_mask_ = mask; }
  /// Stop receiving: frames sent from now on skip this port and never fill its rings.
  /// Frames already queued can still be read. Safe from any thread.
  void detach() noexcept;
  [[nodiscard]] std::size_t index() const noexcept { return index_; }

  LoopbackPort(LoopbackBus& bus, std::size_t index) : bus_(&bus), index_(index) {}

 private:
  friend class LoopbackBus;
  LoopbackBus* bus_;
  std::size_t index_;
  FilterSet filters_;
  std::uint32_t err_mask_ = 0x1FFFFFFFU;
  TransportStats stats_;
};

class LoopbackBus {
 public:
  /// `ports` >= 1 ports; `queue_capacity` frames per (sender, receiver) pair, rounded up
  /// to a power of two (at least 2).
  explicit LoopbackBus(std::size_t ports, std::size_t queue_capacity = 256);
  ~LoopbackBus();
  LoopbackBus(const LoopbackBus&) = delete;
  LoopbackBus& operator=(const LoopbackBus&) = delete;

  [[nodiscard]] std::size_t size() const noexcept { return n_; }
  [[nodiscard]] std::size_t queue_capacity() const noexcept { return cap_; }
  LoopbackPort& port(std::size_t i) noexcept { return *ports_[i]; }

 private:
  friend class LoopbackPort;
  struct Slot {
    CanFrame frame;
    std::uint64_t seq;
  };
  struct alignas(64) Ring {
    alignas(64) std::atomic<std::uint64_t> head{0};  ///< next slot to read (consumer)
    alignas(64) std::atomic<std::uint64_t> tail{0};  ///< next slot to write (producer)
    Slot* slots = nullptr;
  };

  Ring& ring(std::size_t from, std::size_t to) noexcept { return rings_[from * n_ + to]; }

  std::size_t n_;
  std::size_t cap_;
  std::unique_ptr<Ring[]> rings_;
  std::unique_ptr<Slot[]> storage_;
  std::unique_ptr<std::atomic<bool>[]> attached_;
  std::vector<std::unique_ptr<LoopbackPort>> ports_;
  alignas(64) std::atomic<std::uint64_t> seq_{0};
};

/// True if `f` is a well-formed frame: standard id <= 0x7FF (or extended <= 0x1FFFFFFF),
/// classic len <= 8, FD len one of 0..8, 12, 16, 20, 24, 32, 48, 64, no RTR on FD.
bool valid_frame(const CanFrame& f) noexcept;

/// CLOCK_MONOTONIC in nanoseconds.
std::uint64_t monotonic_ns() noexcept;

}  // namespace delta::io
