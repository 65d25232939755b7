#pragma once
// Expedited SDO client for one node: one outstanding transfer, a fixed-capacity request
// queue, a configurable time-out, results in a fixed-capacity result queue. Pure
// protocol: frames in (on_frame), frames out (poll), time passed in. No allocation.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "delta/canopen/frame.hpp"

namespace delta::canopen {

struct SdoRequest {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  bool write = false;
  std::uint32_t value = 0;  ///< value to write
  std::uint8_t size = 4;    ///< bytes to write (1..4); ignored for reads
  std::uint32_t tag = 0;    ///< caller's identifier, returned in the result
};

enum class SdoStatus : std::uint8_t {
  Ok,
  Abort,     ///< the server aborted; abort_code holds its code
  Timeout,   ///< no response within the time-out (the client sent abort 0x05040000)
  Protocol,  ///< a response for another object, or of the wrong kind
};

struct SdoResult {
  std::uint8_t node = 0;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  bool write = false;
  SdoStatus status = SdoStatus::Ok;
  std::uint32_t value = 0;       ///< value read (reads only)
  std::uint8_t size = 0;         ///< bytes indicated by the server (0 = not indicated)
  std::uint32_t abort_code = 0;  ///< Abort: server's code; Timeout: 0x05040000
  std::uint32_t tag = 0;
};

/// "node 3: SDO read 0x6502:00 aborted: 0x06020000 object does not exist in the object
/// dictionary" / "node 3: SDO write 0x6060:00 timed out (0x05040000 SDO protocol timed out)".
/// Returns the number of characters written (snprintf semantics).
int format_sdo_result(const SdoResult& r, char* buf, std::size_t size);

class SdoClient {
 public:
  static constexpr std::size_t kQueueCapacity = 16;
  static constexpr std::size_t kResultCapacity = 16;

  void reset(std::uint8_t node, std::int64_t timeout_ns);
  /// Drop queued and outstanding requests and pending results (e.g. after a node reboot).
  void clear();
  [[nodiscard]] std::uint8_t node() const { return node_; }

  /// Queue a request; false if the queue is full.
  bool submit(const SdoRequest& r);
  bool read(std::uint16_t index, std::uint8_t sub, std::uint32_t tag = 0) {
    return submit(SdoRequest{index, sub, false, 0, 0, tag});
  }
  bool write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
             std::uint32_t tag = 0) {
    return submit(SdoRequest{index, sub, true, value, size, tag});
  }

  /// Consume an SDO response (0x580 + node). Returns true if the frame was addressed to
  /// this client (whether or not it matched the outstanding transfer).
  bool on_frame(const CanFrame& f, std::uint64_t now_ns);
  /// Time-out check and next request: returns the frame to send, if any (the request
  /// frame, or the client abort after a time-out).
  std::optional<CanFrame> poll(std::uint64_t now_ns);
  /// Next result, oldest first.
  std::optional<SdoResult> take_result();

  [[nodiscard]] bool busy() const { return active_ || queued_ > 0; }
  [[nodiscard]] std::size_t queued() const { return queued_; }
  [[nodiscard]] std::uint64_t results_dropped() const { return results_dropped_; }
  [[nodiscard]] std::uint64_t unexpected_frames() const { return unexpected_; }

 private:
  void finish(const SdoResult& r);

  std::uint8_t node_ = 0;
  std::int64_t timeout_ns_ = 100'000'000;
  std::array<SdoRequest, kQueueCapacity> queue_{};
  std::size_t head_ = 0, queued_ = 0;
  bool active_ = false;
  bool sent_ = false;  ///< request frame handed out; deadline running
  SdoRequest current_{};
  std::uint64_t deadline_ns_ = 0;
  std::array<SdoResult, kResultCapacity> results_{};
  std::size_t rhead_ = 0, rcount_ = 0;
  std::uint64_t results_dropped_ = 0;
  std::uint64_t unexpected_ = 0;
  std::optional<CanFrame> pending_abort_;
};

}  // namespace delta::canopen
