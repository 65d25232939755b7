#pragma once
// SDO client for one node: expedited and segmented uploads and downloads (CiA 301;
// sdo_segmented.hpp has the frames), one outstanding transfer, a fixed-capacity request
// queue, a configurable time-out per response, results in a fixed-capacity result queue.
// Pure protocol: frames in (on_frame), frames out (poll), time passed in. No allocation.
//
// A write of 1..4 bytes goes expedited, 5..kSdoMaxData segmented (size indicated). A read
// takes whatever the server answers: expedited, or segmented with the toggle bit checked
// and the size indicated checked against the bytes received; up to kSdoMaxData bytes are
// kept (SdoResult::data), the rest of a longer value is counted (length) and dropped.
// Each frame the client sends starts its own time-out; on a protocol error the client
// sends the abort named in the result (0x05030000 toggle bit, 0x05040001 command,
// 0x06070010 length) and on a time-out abort 0x05040000.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "delta/canopen/frame.hpp"
#include "delta/canopen/sdo_segmented.hpp"

namespace delta::canopen {

struct SdoRequest {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  bool write = false;
  std::uint32_t value = 0;  ///< value to write when size <= 4
  std::uint8_t size = 4;    ///< bytes to write: 1..4 from `value`, 5..kSdoMaxData from `data`; ignored for reads
  std::uint32_t tag = 0;    ///< caller's identifier, returned in the result
  std::array<std::uint8_t, kSdoMaxData> data{};  ///< bytes to write when size > 4
};

enum class SdoStatus : std::uint8_t {
  Ok,
  Abort,     ///< the server aborted; abort_code holds its code
  Timeout,   ///< no response within the time-out (the client sent abort 0x05040000)
  Protocol,  ///< a response for another object, of the wrong kind, a wrong toggle bit or
             ///< length; abort_code holds the abort the client sent
};

struct SdoResult {
  std::uint8_t node = 0;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  bool write = false;
  SdoStatus status = SdoStatus::Ok;
  std::uint32_t value = 0;       ///< value read, its first 4 bytes (reads only)
  std::uint8_t size = 0;         ///< bytes indicated by an expedited server (0 = not indicated)
  std::uint32_t abort_code = 0;  ///< Abort: server's code; Timeout: 0x05040000; Protocol: the client's
  std::uint32_t tag = 0;
  bool segmented = false;        ///< the transfer was segmented
  std::uint32_t length = 0;      ///< reads: bytes of the value (segmented: as transferred)
  std::array<std::uint8_t, kSdoMaxData> data{};  ///< reads: the value's first bytes
  [[nodiscard]] bool truncated() const { return length > data.size(); }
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

  /// Queue a request; false if the queue is full or a write's size is out of 1..kSdoMaxData.
  bool submit(const SdoRequest& r);
  bool read(std::uint16_t index, std::uint8_t sub, std::uint32_t tag = 0) {
    SdoRequest r;
    r.index = index;
    r.sub = sub;
    r.tag = tag;
    return submit(r);
  }
  bool write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
             std::uint32_t tag = 0) {
    SdoRequest r;
    r.index = index;
    r.sub = sub;
    r.write = true;
    r.value = value;
    r.size = size;
    r.tag = tag;
    return submit(r);
  }
  /// Write `n` bytes (1..kSdoMaxData; more than 4 go segmented).
  bool write_bytes(std::uint16_t index, std::uint8_t sub, const std::uint8_t* bytes, std::size_t n,
                   std::uint32_t tag = 0);

  /// Consume an SDO response (0x580 + node). Returns true if the frame was addressed to
  /// this client (whether or not it matched the outstanding transfer).
  bool on_frame(const CanFrame& f, std::uint64_t now_ns);
  /// Time-out check and next frame: returns the frame to send, if any (a request, the next
  /// segment, or the client's abort).
  std::optional<CanFrame> poll(std::uint64_t now_ns);
  /// Next result, oldest first.
  std::optional<SdoResult> take_result();

  [[nodiscard]] bool busy() const { return phase_ != Phase::Idle || queued_ > 0; }
  [[nodiscard]] std::size_t queued() const { return queued_; }
  [[nodiscard]] std::uint64_t results_dropped() const { return results_dropped_; }
  [[nodiscard]] std::uint64_t unexpected_frames() const { return unexpected_; }

 private:
  enum class Phase : std::uint8_t {
    Idle,
    Initiate,         ///< initiate request sent, waiting for its response
    DownloadSegment,  ///< a download segment sent, waiting for its acknowledgement
    UploadSegment,    ///< an upload segment requested, waiting for it
  };
  void finish(SdoResult r);
  void fail(SdoStatus st, std::uint32_t code, bool send_abort);
  void send(const CanFrame& f);
  [[nodiscard]] SdoResult result_base() const;
  [[nodiscard]] CanFrame next_download_segment() const;
  void on_initiate_response(const SdoFrame& m);

  std::uint8_t node_ = 0;
  std::int64_t timeout_ns_ = 100'000'000;
  std::array<SdoRequest, kQueueCapacity> queue_{};
  std::size_t head_ = 0, queued_ = 0;
  Phase phase_ = Phase::Idle;
  bool sent_ = false;  ///< the frame of this phase handed out; deadline running
  SdoRequest current_{};
  std::uint64_t deadline_ns_ = 0;
  // segmented transfer in progress
  bool toggle_ = false;
  std::size_t pos_ = 0;            ///< bytes sent (download) / received (upload)
  bool size_known_ = false;
  std::uint32_t size_ = 0;         ///< indicated by the server (upload)
  SdoResult upload_{};             ///< the value being received
  std::optional<CanFrame> out_;    ///< the next frame of the transfer, or an abort
  std::array<SdoResult, kResultCapacity> results_{};
  std::size_t rhead_ = 0, rcount_ = 0;
  std::uint64_t results_dropped_ = 0;
  std::uint64_t unexpected_ = 0;
};

}  // namespace delta::canopen
