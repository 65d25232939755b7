#pragma once
// CiA 301 basics shared by the master and the simulated drives: identifiers, NMT,
// heartbeat, EMCY and expedited SDO frames. Pure functions, no state, no allocation.
#include <cstddef>
#include <cstdint>
#include <optional>

#include "delta/canopen/frame.hpp"

namespace delta::canopen {

// Function codes (predefined connection set).
inline constexpr std::uint32_t kNmtId = 0x000;
inline constexpr std::uint32_t kSyncId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kTpdoBase[4] = {0x180, 0x280, 0x380, 0x480};
inline constexpr std::uint32_t kRpdoBase[4] = {0x200, 0x300, 0x400, 0x500};
inline constexpr std::uint32_t kSdoTxBase = 0x580;  ///< server -> client (response)
inline constexpr std::uint32_t kSdoRxBase = 0x600;  ///< client -> server (request)
inline constexpr std::uint32_t kHeartbeatBase = 0x700;

inline constexpr bool valid_node_id(unsigned id) { return id >= 1 && id <= 127; }

// ---- NMT ----------------------------------------------------------------------
enum class NmtCommand : std::uint8_t {
  Start = 0x01,
  Stop = 0x02,
  PreOperational = 0x80,
  ResetNode = 0x81,
  ResetCommunication = 0x82,
};

/// NMT state as carried by heartbeat and boot-up frames.
enum class NmtState : std::uint8_t {
  BootUp = 0x00,
  Stopped = 0x04,
  Operational = 0x05,
  PreOperational = 0x7F,
};

/// NMT command frame; node 0 addresses all nodes.
CanFrame make_nmt(NmtCommand cmd, std::uint8_t node);
CanFrame make_sync(std::optional<std::uint8_t> counter = std::nullopt);
CanFrame make_heartbeat(std::uint8_t node, NmtState s);

struct NmtCommandMsg {
  NmtCommand cmd;
  std::uint8_t node;
};
std::optional<NmtCommandMsg> parse_nmt(const CanFrame& f);

struct HeartbeatMsg {
  std::uint8_t node;
  NmtState state;
};
/// Heartbeat or boot-up frame (0x700 + id, one byte).
std::optional<HeartbeatMsg> parse_heartbeat(const CanFrame& f);

// ---- EMCY ---------------------------------------------------------------------
struct EmcyMsg {
  std::uint8_t node;
  std::uint16_t error_code;     ///< CiA 301/402 error code, 0x0000 = error reset
  std::uint8_t error_register;  ///< object 0x1001
  std::uint8_t vendor[5];
};
CanFrame make_emcy(std::uint8_t node, std::uint16_t code, std::uint8_t reg,
                   const std::uint8_t vendor[5] = nullptr);
/// EMCY frame (0x080 + id, 8 bytes); nullopt for SYNC (0x080) or a wrong length.
std::optional<EmcyMsg> parse_emcy(const CanFrame& f);
/// Short static text for the common CiA 301 / CiA 402 error codes ("" if unknown).
const char* emcy_text(std::uint16_t code);
/// "node 3: EMCY 0x8611 following error (register 0x20)" into `buf` (snprintf semantics).
int format_emcy(const EmcyMsg& m, char* buf, std::size_t size);

// ---- SDO (expedited) ----------------------------------------------------------
/// The longest value an SDO transfer of this project carries (0x1008 device name, a
/// string to write; segmented: sdo_segmented.hpp); a longer upload completes on the bus
/// with its surplus dropped (SdoResult::length).
inline constexpr std::size_t kSdoMaxData = 64;

// Command specifiers (upper 3 bits of byte 0).
inline constexpr std::uint8_t kSdoCcsDownloadInit = 1;  ///< client: write
inline constexpr std::uint8_t kSdoCcsUploadInit = 2;    ///< client: read
inline constexpr std::uint8_t kSdoScsUploadInit = 2;    ///< server: read response
inline constexpr std::uint8_t kSdoScsDownloadInit = 3;  ///< server: write acknowledge
inline constexpr std::uint8_t kSdoAbort = 4;            ///< both directions

// Abort codes (CiA 301, 7.2.4.3.17).
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kAbortCommandSpecifier = 0x05040001;
inline constexpr std::uint32_t kAbortUnsupportedAccess = 0x06010000;
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kAbortNoMap = 0x06040041;
inline constexpr std::uint32_t kAbortMapLength = 0x06040042;
inline constexpr std::uint32_t kAbortLengthMismatch = 0x06070010;
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011;
inline constexpr std::uint32_t kAbortValueRange = 0x06090030;
inline constexpr std::uint32_t kAbortGeneral = 0x08000000;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;
/// Short static text for an abort code ("" if unknown).
const char* sdo_abort_text(std::uint32_t code);

struct SdoMsg {
  enum class Kind : std::uint8_t {
    DownloadRequest,   ///< client writes `value` (size bytes, 1..4)
    UploadRequest,     ///< client reads
    DownloadResponse,  ///< server acknowledges a write
    UploadResponse,    ///< server returns `value` (size bytes, 0 = unspecified)
    Abort,             ///< either side; `value` holds the abort code
  };
  Kind kind;
  std::uint16_t index;
  std::uint8_t subindex;
  std::uint32_t value;
  std::uint8_t size;  ///< data bytes for expedited transfers
};

CanFrame make_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                           std::uint32_t value, std::uint8_t size);
CanFrame make_sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
CanFrame make_sdo_download_response(std::uint8_t node, std::uint16_t index, std::uint8_t sub);
CanFrame make_sdo_upload_response(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                  std::uint32_t value, std::uint8_t size);
/// Abort frame; `from_server` selects 0x580 + id, else 0x600 + id.
CanFrame make_sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                        std::uint32_t code, bool from_server);
/// Parse an SDO frame seen on 0x600 + id (request = true) or 0x580 + id. nullopt if the
/// frame is not a well-formed expedited SDO of that direction (segmented transfers are
/// not used by this project and are reported as nullopt).
std::optional<SdoMsg> parse_sdo(const CanFrame& f, bool request);

}  // namespace delta::canopen
