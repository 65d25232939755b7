#include "delta/canopen/cia301.hpp"

#include <cstdio>

#include "delta/canopen/cia402.hpp"

namespace delta::canopen {

CanFrame make_nmt(NmtCommand cmd, std::uint8_t node) {
  CanFrame f;
  f.id = kNmtId;
  f.len = 2;
  f.data[0] = static_cast<std::uint8_t>(cmd);
  f.data[1] = node;
  return f;
}

CanFrame make_sync(std::optional<std::uint8_t> counter) {
  CanFrame f;
  f.id = kSyncId;
  if (counter) {
    f.len = 1;
    f.data[0] = *counter;
  }
  return f;
}

CanFrame make_heartbeat(std::uint8_t node, NmtState s) {
  CanFrame f;
  f.id = kHeartbeatBase + node;
  f.len = 1;
  f.data[0] = static_cast<std::uint8_t>(s);
  return f;
}

std::optional<NmtCommandMsg> parse_nmt(const CanFrame& f) {
  if (f.id != kNmtId || f.len != 2 || (f.flags & (CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt)))
    return std::nullopt;
  const std::uint8_t c = f.data[0];
  switch (c) {
    case 0x01: case 0x02: case 0x80: case 0x81: case 0x82: break;
    default: return std::nullopt;
  }
  if (f.data[1] > 127) return std::nullopt;
  return NmtCommandMsg{static_cast<NmtCommand>(c), f.data[1]};
}

std::optional<HeartbeatMsg> parse_heartbeat(const CanFrame& f) {
  if ((f.flags & (CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt)) || f.len != 1) return std::nullopt;
  if (f.id <= kHeartbeatBase || f.id > kHeartbeatBase + 127) return std::nullopt;
  const std::uint8_t s = f.data[0] & 0x7F;  // bit 7 is the legacy toggle bit
  switch (s) {
    case 0x00: case 0x04: case 0x05: case 0x7F: break;
    default: return std::nullopt;
  }
  return HeartbeatMsg{static_cast<std::uint8_t>(f.id - kHeartbeatBase), static_cast<NmtState>(s)};
}

CanFrame make_emcy(std::uint8_t node, std::uint16_t code, std::uint8_t reg,
                   const std::uint8_t vendor[5]) {
  CanFrame f;
  f.id = kEmcyBase + node;
  f.len = 8;
  put_u16(&f.data[0], code);
  f.data[2] = reg;
  for (int i = 0; i < 5; ++i) f.data[3 + i] = vendor ? vendor[i] : 0;
  return f;
}

std::optional<EmcyMsg> parse_emcy(const CanFrame& f) {
  if ((f.flags & (CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt)) || f.len != 8) return std::nullopt;
  if (f.id <= kEmcyBase || f.id > kEmcyBase + 127) return std::nullopt;
  EmcyMsg m{};
  m.node = static_cast<std::uint8_t>(f.id - kEmcyBase);
  m.error_code = get_u16(&f.data[0]);
  m.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) m.vendor[i] = f.data[3 + i];
  return m;
}

const char* emcy_text(std::uint16_t code) {
  switch (code) {
    case 0x0000: return "error reset / no error";
    case 0x1000: return "generic error";
    case 0x2310: return "continuous over-current";
    case 0x3210: return "DC link over-voltage";
    case 0x3220: return "DC link under-voltage";
    case 0x4310: return "drive over-temperature";
    case 0x5441: return "safe torque off active";
    case 0x6320: return "parameter error";
    case 0x7121: return "motor blocked";
    case 0x7305: return "incremental sensor fault";
    case 0x8110: return "CAN overrun (objects lost)";
    case 0x8120: return "CAN in error passive mode";
    case 0x8130: return "life guard or heartbeat error";
    case 0x8140: return "recovered from bus off";
    case 0x8210: return "PDO not processed due to length error";
    case 0x8400: return "velocity speed controller deviation";
    case 0x8611: return "following error";
    case 0x8700: return "sync controller error";
    case 0xFF00: return "device specific";
    default: break;
  }
  switch (code & 0xFF00) {
    case 0x2300: return "current, device output side";
    case 0x3200: return "voltage inside the device";
    case 0x4200: return "temperature, device";
    case 0x8100: return "communication";
    case 0x8600: return "positioning controller";
    default: break;
  }
  return "";
}

int format_emcy(const EmcyMsg& m, char* buf, std::size_t size) {
  const char* t = emcy_text(m.error_code);
  return std::snprintf(buf, size, "node %u: EMCY 0x%04X %s (register 0x%02X)", m.node, m.error_code,
                       *t ? t : "unknown error code", m.error_register);
}

const char* sdo_abort_text(std::uint32_t code) {
  switch (code) {
    case 0x05030000: return "toggle bit not alternated";
    case kAbortTimeout: return "SDO protocol timed out";
    case kAbortCommandSpecifier: return "command specifier not valid or unknown";
    case 0x05040002: return "invalid block size";
    case 0x05040003: return "invalid sequence number";
    case 0x05040004: return "CRC error";
    case 0x05040005: return "out of memory";
    case kAbortUnsupportedAccess: return "unsupported access to an object";
    case kAbortWriteOnly: return "attempt to read a write only object";
    case kAbortReadOnly: return "attempt to write a read only object";
    case kAbortNoObject: return "object does not exist in the object dictionary";
    case kAbortNoMap: return "object cannot be mapped to the PDO";
    case kAbortMapLength: return "number and length of mapped objects exceed PDO length";
    case 0x06040043: return "general parameter incompatibility";
    case 0x06060000: return "access failed due to a hardware error";
    case kAbortLengthMismatch: return "data type does not match, length of service parameter does not match";
    case 0x06070012: return "data type does not match, length too high";
    case 0x06070013: return "data type does not match, length too low";
    case kAbortNoSubindex: return "sub-index does not exist";
    case kAbortValueRange: return "invalid value for parameter";
    case 0x06090031: return "value of parameter written too high";
    case 0x06090032: return "value of parameter written too low";
    case 0x06090036: return "maximum value is less than minimum value";
    case 0x060A0023: return "resource not available";
    case 0x06040047: return "general internal incompatibility in the device";
    case kAbortGeneral: return "general error";
    case 0x08000020: return "data cannot be transferred or stored to the application";
    case 0x08000021: return "data cannot be transferred because of local control";
    case kAbortDeviceState: return "data cannot be transferred because of the present device state";
    case 0x08000023: return "object dictionary not present";
    case 0x08000024: return "no data available";
    default: break;
  }
  return "";
}

namespace {

CanFrame sdo_frame(std::uint32_t id, std::uint8_t cmd, std::uint16_t index, std::uint8_t sub,
                   std::uint32_t value) {
  CanFrame f;
  f.id = id;
  f.len = 8;
  f.data[0] = cmd;
  put_u16(&f.data[1], index);
  f.data[3] = sub;
  put_u32(&f.data[4], value);
  return f;
}

std::uint32_t mask_to_size(std::uint32_t v, std::uint8_t size) {
  return size >= 4 ? v : (v & ((1u << (8 * size)) - 1u));
}

}  // namespace

CanFrame make_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                           std::uint32_t value, std::uint8_t size) {
  if (size < 1) size = 1;
  if (size > 4) size = 4;
  // ccs=1, n = 4 - size, e = 1, s = 1
  const auto cmd = static_cast<std::uint8_t>((kSdoCcsDownloadInit << 5) | ((4 - size) << 2) | 0x03);
  return sdo_frame(kSdoRxBase + node, cmd, index, sub, mask_to_size(value, size));
}

CanFrame make_sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  return sdo_frame(kSdoRxBase + node, kSdoCcsUploadInit << 5, index, sub, 0);
}

CanFrame make_sdo_download_response(std::uint8_t node, std::uint16_t index, std::uint8_t sub) {
  return sdo_frame(kSdoTxBase + node, kSdoScsDownloadInit << 5, index, sub, 0);
}

CanFrame make_sdo_upload_response(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                  std::uint32_t value, std::uint8_t size) {
  if (size < 1) size = 1;
  if (size > 4) size = 4;
  const auto cmd = static_cast<std::uint8_t>((kSdoScsUploadInit << 5) | ((4 - size) << 2) | 0x03);
  return sdo_frame(kSdoTxBase + node, cmd, index, sub, mask_to_size(value, size));
}

CanFrame make_sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                        std::uint32_t code, bool from_server) {
  return sdo_frame((from_server ? kSdoTxBase : kSdoRxBase) + node, kSdoAbort << 5, index, sub, code);
}

std::optional<SdoMsg> parse_sdo(const CanFrame& f, bool request) {
  if ((f.flags & (CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt | CanFrame::kFd)) || f.len != 8)
    return std::nullopt;
  const std::uint32_t base = request ? kSdoRxBase : kSdoTxBase;
  if (f.id <= base || f.id > base + 127) return std::nullopt;
  const std::uint8_t cmd = f.data[0];
  const std::uint8_t cs = cmd >> 5;
  SdoMsg m{};
  m.index = get_u16(&f.data[1]);
  m.subindex = f.data[3];
  const std::uint32_t raw = get_u32(&f.data[4]);
  if (cs == kSdoAbort) {
    m.kind = SdoMsg::Kind::Abort;
    m.value = raw;
    m.size = 4;
    return m;
  }
  const bool expedited = (cmd & 0x02) != 0;
  const bool size_indicated = (cmd & 0x01) != 0;
  const std::uint8_t n = (cmd >> 2) & 0x03;
  if (request) {
    if (cs == kSdoCcsDownloadInit) {
      if (!expedited) return std::nullopt;  // segmented download: not supported
      m.kind = SdoMsg::Kind::DownloadRequest;
      m.size = size_indicated ? static_cast<std::uint8_t>(4 - n) : 4;
      m.value = mask_to_size(raw, m.size);
      return m;
    }
    if (cs == kSdoCcsUploadInit) {
      if ((cmd & 0x1F) != 0) return std::nullopt;
      m.kind = SdoMsg::Kind::UploadRequest;
      m.value = 0;
      m.size = 0;
      return m;
    }
    return std::nullopt;
  }
  if (cs == kSdoScsDownloadInit) {
    if ((cmd & 0x1F) != 0) return std::nullopt;
    m.kind = SdoMsg::Kind::DownloadResponse;
    m.value = 0;
    m.size = 0;
    return m;
  }
  if (cs == kSdoScsUploadInit) {
    if (!expedited) return std::nullopt;  // segmented upload: not supported
    m.kind = SdoMsg::Kind::UploadResponse;
    m.size = size_indicated ? static_cast<std::uint8_t>(4 - n) : 0;
    m.value = size_indicated ? mask_to_size(raw, m.size) : raw;
    return m;
  }
  return std::nullopt;
}

namespace cia402 {
const char* state_name(State s) {
  switch (s) {
    case State::NotReadyToSwitchOn: return "not ready to switch on";
    case State::SwitchOnDisabled: return "switch on disabled";
    case State::ReadyToSwitchOn: return "ready to switch on";
    case State::SwitchedOn: return "switched on";
    case State::OperationEnabled: return "operation enabled";
    case State::QuickStopActive: return "quick stop active";
    case State::FaultReactionActive: return "fault reaction active";
    case State::Fault: return "fault";
    case State::Unknown: break;
  }
  return "unknown";
}
}  // namespace cia402

}  // namespace delta::canopen
