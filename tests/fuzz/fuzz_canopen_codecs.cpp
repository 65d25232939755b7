// Fuzz target: the stateless CAN frame decoders — CiA 301 NMT, heartbeat, EMCY and
// expedited SDO (canopen/cia301.hpp), the CiA 402 statusword decoder
// (canopen/cia402.hpp) and the controller error frame decoder (io/can_error.hpp).
//
// Input: frame records (fuzz_input.hpp), each decoded by every decoder. Properties:
//  - a frame accepted by a decoder is well formed for it (identifier range, length,
//    no RTR/error/extended flag), and encoding the decoded message with the matching
//    make_* function gives a frame the decoder reads back to the same message;
//  - the text helpers (format_emcy, sdo_abort_text, describe) stay within their
//    buffers and NUL-terminate.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/io/can_error.hpp"
#include "delta/io/transport.hpp"
#include "fuzz_input.hpp"

namespace {

using namespace delta::canopen;

constexpr std::uint8_t kBadFlags = CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt;

bool same(const SdoMsg& a, const SdoMsg& b) {
  return a.kind == b.kind && a.index == b.index && a.subindex == b.subindex &&
         a.value == b.value && a.size == b.size;
}

void check_text(const char* buf, std::size_t cap, int n) {
  FUZZ_CHECK(n >= 0);
  FUZZ_CHECK(std::memchr(buf, '\0', cap) != nullptr);
}

void nmt(const CanFrame& f) {
  const auto m = parse_nmt(f);
  if (!m) return;
  FUZZ_CHECK(f.id == kNmtId && f.len == 2 && (f.flags & kBadFlags) == 0);
  const auto back = parse_nmt(make_nmt(m->cmd, m->node));
  FUZZ_CHECK(back && back->cmd == m->cmd && back->node == m->node);
}

void heartbeat(const CanFrame& f) {
  const auto m = parse_heartbeat(f);
  if (!m) return;
  FUZZ_CHECK(valid_node_id(m->node) && f.len == 1 && (f.flags & kBadFlags) == 0);
  FUZZ_CHECK(f.id == kHeartbeatBase + m->node);
  const auto back = parse_heartbeat(make_heartbeat(m->node, m->state));
  FUZZ_CHECK(back && back->node == m->node && back->state == m->state);
}

void emcy(const CanFrame& f) {
  const auto m = parse_emcy(f);
  if (!m) return;
  FUZZ_CHECK(valid_node_id(m->node) && f.len == 8 && f.id == kEmcyBase + m->node);
  const CanFrame g = make_emcy(m->node, m->error_code, m->error_register, m->vendor);
  FUZZ_CHECK(g.len == 8 && std::memcmp(g.data.data(), f.data.data(), 8) == 0);
  char small[12];
  check_text(small, sizeof small, format_emcy(*m, small, sizeof small));
  char big[160];
  const int n = format_emcy(*m, big, sizeof big);
  check_text(big, sizeof big, n);
  FUZZ_CHECK(static_cast<std::size_t>(n) < sizeof big && std::strlen(big) == static_cast<std::size_t>(n));
}

void sdo(const CanFrame& f, bool request) {
  const auto m = parse_sdo(f, request);
  if (!m) return;
  const std::uint32_t base = request ? kSdoRxBase : kSdoTxBase;
  FUZZ_CHECK(f.len == 8 && !f.fd() && (f.flags & kBadFlags) == 0);
  FUZZ_CHECK(f.id > base && f.id <= base + 127);
  const auto node = static_cast<std::uint8_t>(f.id - base);
  CanFrame g;
  switch (m->kind) {
    case SdoMsg::Kind::Abort:
      FUZZ_CHECK(m->size == 4);
      (void)sdo_abort_text(m->value);
      g = make_sdo_abort(node, m->index, m->subindex, m->value, !request);
      break;
    case SdoMsg::Kind::DownloadRequest:
      FUZZ_CHECK(request && m->size >= 1 && m->size <= 4);
      FUZZ_CHECK(m->size == 4 || (m->value >> (8 * m->size)) == 0);
      g = make_sdo_download(node, m->index, m->subindex, m->value, m->size);
      break;
    case SdoMsg::Kind::UploadRequest:
      FUZZ_CHECK(request);
      g = make_sdo_upload(node, m->index, m->subindex);
      break;
    case SdoMsg::Kind::DownloadResponse:
      FUZZ_CHECK(!request);
      g = make_sdo_download_response(node, m->index, m->subindex);
      break;
    case SdoMsg::Kind::UploadResponse:
      FUZZ_CHECK(!request && m->size <= 4);
      if (m->size == 0) return;  // size not indicated: make_* always indicates one
      g = make_sdo_upload_response(node, m->index, m->subindex, m->value, m->size);
      break;
  }
  const auto back = parse_sdo(g, request);
  FUZZ_CHECK(back && same(*back, *m) && g.id == f.id);
}

void statusword(const CanFrame& f) {
  if (f.len < 2) return;
  const std::uint16_t sw = get_u16(f.data.data());
  const cia402::State s = cia402::decode_state(sw);
  FUZZ_CHECK(cia402::state_name(s) != nullptr);
  if (s != cia402::State::Unknown) FUZZ_CHECK(cia402::decode_state(cia402::state_bits(s)) == s);
}

void error_frame(const CanFrame& f) {
  delta::io::CanErrorInfo info;
  const bool ok = delta::io::decode_error_frame(f, info);
  FUZZ_CHECK(ok == f.error());
  if (!ok) return;
  delta::io::TransportStats st;
  delta::io::count_error(info, st);
  FUZZ_CHECK(st.error_frames == 1);
  char small[8];
  const std::size_t n1 = delta::io::describe(info, small, sizeof small);
  FUZZ_CHECK(n1 < sizeof small && std::strlen(small) == n1);
  char big[512];
  const std::size_t n2 = delta::io::describe(info, big, sizeof big);
  FUZZ_CHECK(n2 < sizeof big && std::strlen(big) == n2);
  FUZZ_CHECK(delta::io::to_string(info.state) != nullptr);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  delta::fuzz::Input in(data, size);
  for (int k = 0; k < 64 && !in.empty(); ++k) {
    const CanFrame f = in.frame();
    nmt(f);
    heartbeat(f);
    emcy(f);
    sdo(f, true);
    sdo(f, false);
    statusword(f);
    error_frame(f);
  }
  return 0;
}
