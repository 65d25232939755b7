#pragma once
// Segmented SDO transfers (CiA 301 §7.2.4.3): the frames of a transfer longer than 4 bytes,
// and the server side of expedited and segmented uploads and downloads for one node. Pure
// protocol, no allocation. The client side is SdoClient (sdo_client.hpp).
//
// Command byte (byte 0) of each frame, client -> server on 0x600 + id:
//   initiate download   001x nnes   e = 1 expedited (n = 4 - data bytes), e = 0 segmented
//                                   (s = 1: bytes 4..7 = the size in bytes)
//   download segment    000t nnnc   t toggle (0 first), n = 7 - data bytes, c = 1 last
//   initiate upload     0100 0000
//   upload segment      011t 0000
// server -> client on 0x580 + id:
//   initiate download   0110 0000
//   download segment    001t 0000   t as in the request it answers
//   initiate upload     010x nnes   as the download request (s = 1 and e = 0: bytes 4..7 = size)
//   upload segment      000t nnnc
// either side           1000 0000   abort, bytes 4..7 = the abort code
// Initiate frames carry the multiplexer (index bytes 1..2, sub-index byte 3); segments do not.
// The toggle bit alternates from 0; a segment with the wrong one is answered with abort
// 0x05030000. A size indicated at initiate must match the bytes transferred: 0x06070010.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/frame.hpp"

namespace delta::canopen {

inline constexpr std::uint32_t kAbortToggle = 0x05030000;     ///< toggle bit not alternated
inline constexpr std::uint32_t kAbortOutOfMemory = 0x05040005;
inline constexpr std::uint32_t kAbortLengthHigh = 0x06070012;  ///< data type does not match, length too high
inline constexpr std::uint32_t kAbortLengthLow = 0x06070013;   ///< data type does not match, length too low

// ---- frames ---------------------------------------------------------------------

/// Client: initiate a segmented download of `size` bytes (size indicated).
CanFrame make_sdo_download_init_segmented(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                          std::uint32_t size);
/// Client: one download segment of n (1..7) bytes.
CanFrame make_sdo_download_segment(std::uint8_t node, bool toggle, const std::uint8_t* data, std::size_t n,
                                   bool last);
/// Server: acknowledge a download segment.
CanFrame make_sdo_download_segment_response(std::uint8_t node, bool toggle);
/// Server: answer an upload of `size` bytes as a segmented transfer (size indicated).
CanFrame make_sdo_upload_init_segmented(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                        std::uint32_t size);
/// Client: request the next upload segment.
CanFrame make_sdo_upload_segment_request(std::uint8_t node, bool toggle);
/// Server: one upload segment of n (0..7) bytes.
CanFrame make_sdo_upload_segment(std::uint8_t node, bool toggle, const std::uint8_t* data, std::size_t n,
                                 bool last);

/// Any SDO frame of one direction, classified. Block transfers are not parsed (nullopt).
struct SdoFrame {
  enum class Kind : std::uint8_t {
    DownloadInit,         ///< client: initiate download (expedited or segmented)
    DownloadSegment,      ///< client
    UploadInit,           ///< client
    UploadSegmentRequest, ///< client
    DownloadInitAck,      ///< server: initiate download response
    DownloadSegmentAck,   ///< server
    UploadInitResponse,   ///< server: expedited (data) or segmented (size)
    UploadSegment,        ///< server
    Abort,                ///< either
  };
  Kind kind{};
  std::uint16_t index = 0;  ///< initiate frames and aborts
  std::uint8_t sub = 0;
  bool expedited = false;       ///< initiate: the data are in bytes 4..7
  bool size_indicated = false;  ///< initiate
  std::uint32_t size = 0;       ///< initiate: bytes (expedited: 1..4; segmented: bytes 4..7)
  bool toggle = false;          ///< segments and their acknowledgements
  bool last = false;            ///< segments: c bit
  std::uint8_t len = 0;         ///< data bytes in this frame (expedited initiate, segments)
  std::array<std::uint8_t, 7> data{};
  std::uint32_t abort_code = 0;
};
/// `request`: a client frame on 0x600 + id, else a server frame on 0x580 + id. nullopt for
/// anything else (wrong length or flags, reserved bits, block transfer).
std::optional<SdoFrame> parse_sdo_frame(const CanFrame& f, bool request);

// ---- server -------------------------------------------------------------------------

/// The object dictionary behind an SdoServer. Both return 0 or an SDO abort code.
class SdoObjectAccess {
 public:
  virtual ~SdoObjectAccess() = default;
  /// The value of index:sub into out[0..capacity); `len` = its length in bytes (may exceed
  /// capacity only with abort kAbortOutOfMemory).
  virtual std::uint32_t sdo_read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t capacity,
                                 std::size_t& len) noexcept = 0;
  /// Write len bytes; `len_known` = false for an expedited download without size indication
  /// (data holds 4 bytes, the object's own length applies).
  virtual std::uint32_t sdo_write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data, std::size_t len,
                                  bool len_known) noexcept = 0;
};

/// The SDO server of one node: expedited and segmented transfers, one at a time. A new
/// initiate request drops a transfer in progress (as a client that gave up would expect).
class SdoServer {
 public:
  static constexpr std::size_t kCapacity = 256;  ///< longest object value served

  void reset(std::uint8_t node);
  [[nodiscard]] bool busy() const { return state_ != State::Idle; }
  /// A frame on 0x600 + node: the response to send (nullopt: none, e.g. after an abort).
  std::optional<CanFrame> on_request(const CanFrame& f, SdoObjectAccess& od) noexcept;

 private:
  enum class State : std::uint8_t { Idle, Download, Upload };
  CanFrame abort(std::uint32_t code) noexcept;

  std::uint8_t node_ = 0;
  State state_ = State::Idle;
  std::uint16_t index_ = 0;
  std::uint8_t sub_ = 0;
  bool toggle_ = false;
  bool size_known_ = false;
  std::size_t size_ = 0;  ///< indicated (download) / total (upload)
  std::size_t pos_ = 0;   ///< bytes received / sent
  std::array<std::uint8_t, kCapacity> buf_{};
};

}  // namespace delta::canopen
