// Error-frame decoding (see delta/io/can_error.hpp). Pure: no I/O, no allocation.
#include "delta/io/can_error.hpp"

#include <cstdio>

namespace delta::io {

bool decode_error_frame(const canopen::CanFrame& f, CanErrorInfo& out) noexcept {
  out = CanErrorInfo{};
  if (!f.error()) return false;
  std::uint8_t d[8] = {};
  const std::size_t n = f.len < 8 ? f.len : 8;
  for (std::size_t i = 0; i < n; ++i) d[i] = f.data[i];

  const std::uint32_t c = f.id & can_err::kClassMask;
  out.classes = c;
  out.tx_timeout = (c & can_err::kTxTimeout) != 0;
  if (c & can_err::kLostArb) {
    out.lost_arbitration = true;
    out.lost_arbitration_bit = d[0];
  }
  out.no_ack = (c & can_err::kAck) != 0;
  out.bus_error = (c & can_err::kBusError) != 0;
  out.restarted = (c & can_err::kRestarted) != 0;
  if (c & can_err::kProt) {
    out.protocol = true;
    out.protocol_type = d[2];
    out.protocol_location = d[3];
  }
  if (c & can_err::kTrx) out.transceiver = d[4];
  if (c & can_err::kCnt) {
    out.counters_valid = true;
    out.tx_error_count = d[6];
    out.rx_error_count = d[7];
  }

  // State, most severe first: bus-off > passive > warning > active.
  if (c & can_err::kCrtl) {
    const std::uint8_t s = d[1];
    out.rx_overflow = (s & can_err::kCrtlRxOverflow) != 0;
    out.tx_overflow = (s & can_err::kCrtlTxOverflow) != 0;
    if (s & (can_err::kCrtlRxPassive | can_err::kCrtlTxPassive)) {
      out.state = BusState::ErrorPassive;
    } else if (s & (can_err::kCrtlRxWarning | can_err::kCrtlTxWarning)) {
      out.state = BusState::ErrorWarning;
    } else if (s & can_err::kCrtlActive) {
      out.state = BusState::ErrorActive;
    }
  }
  if (out.restarted && out.state == BusState::Unknown) out.state = BusState::ErrorActive;
  if (c & can_err::kBusOff) out.state = BusState::BusOff;
  return true;
}

void count_error(const CanErrorInfo& info, TransportStats& stats) noexcept {
  ++stats.error_frames;
  switch (info.state) {
    case BusState::BusOff: ++stats.bus_off; break;
    case BusState::ErrorPassive: ++stats.error_passive; break;
    case BusState::ErrorWarning: ++stats.error_warning; break;
    case BusState::ErrorActive:
    case BusState::Unknown: break;
  }
  if (info.restarted) ++stats.restarted;
  if (info.rx_overflow) ++stats.rx_overflow;
}

const char* to_string(BusState s) noexcept {
  switch (s) {
    case BusState::Unknown: return "unknown";
    case BusState::ErrorActive: return "error-active";
    case BusState::ErrorWarning: return "error-warning";
    case BusState::ErrorPassive: return "error-passive";
    case BusState::BusOff: return "bus-off";
  }
  return "?";
}

namespace {
// Appends to a bounded buffer; keeps the position even when the buffer is full.
struct Writer {
  char* buf;
  std::size_t size;
  std::size_t pos = 0;
  void put(const char* s) {
    while (*s != '\0') {
      if (pos + 1 < size) buf[pos] = *s;
      ++pos;
      ++s;
    }
  }
  template <typename... A>
  void fmt(const char* f, A... a) {
    char tmp[64];
    const int n = std::snprintf(tmp, sizeof tmp, f, a...);
    if (n > 0) put(tmp);
  }
  std::size_t finish() {
    if (size == 0) return 0;
    const std::size_t end = pos < size ? pos : size - 1;
    buf[end] = '\0';
    return end;
  }
};
}  // namespace

std::size_t describe(const CanErrorInfo& info, char* buf, std::size_t size) noexcept {
  Writer w{buf, size};
  w.fmt("CAN error (class 0x%03x): state %s", static_cast<unsigned>(info.classes), to_string(info.state));
  if (info.tx_timeout) w.put(", tx timeout");
  if (info.lost_arbitration) w.fmt(", lost arbitration at bit %u", static_cast<unsigned>(info.lost_arbitration_bit));
  if (info.no_ack) w.put(", no ACK");
  if (info.bus_error) w.put(", bus error");
  if (info.restarted) w.put(", controller restarted");
  if (info.rx_overflow) w.put(", controller rx overflow");
  if (info.tx_overflow) w.put(", controller tx overflow");
  if (info.protocol) {
    w.fmt(", protocol violation type 0x%02x at location 0x%02x", static_cast<unsigned>(info.protocol_type),
          static_cast<unsigned>(info.protocol_location));
    if (info.protocol_type & can_err::kProtStuff) w.put(" (stuff)");
    if (info.protocol_type & can_err::kProtForm) w.put(" (form)");
    if (info.protocol_type & can_err::kProtBit) w.put(" (bit)");
    if (info.protocol_type & can_err::kProtTx) w.put(" (on transmit)");
  }
  if (info.classes & can_err::kTrx) w.fmt(", transceiver 0x%02x", static_cast<unsigned>(info.transceiver));
  if (info.counters_valid)
    w.fmt(", tec %u rec %u", static_cast<unsigned>(info.tx_error_count), static_cast<unsigned>(info.rx_error_count));
  return w.finish();
}

}  // namespace delta::io
