// Fuzz target: the SDO client's response handling (canopen/sdo_client.hpp).
//
// Input: a node id and time-out, then operations: submit a request, deliver an
// arbitrary frame, deliver a well-formed response (or abort) to the outstanding
// request with fuzzed fields, let time pass and poll, take a result, clear.
// Properties, for any sequence:
//  - every frame the client sends is a well-formed expedited SDO request or abort on
//    0x600 + node, and requests go out in submission order with their index, sub-index,
//    direction, size and value;
//  - every result belongs to this node and to a request that was sent (same index,
//    sub-index, direction, tag), results come in sending order, and the status is
//    consistent with its codes (Timeout: 0x05040000, Protocol: an abort code set);
//  - the queues never exceed their capacities.
#include <cstddef>
#include <cstdint>
#include <deque>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/sdo_client.hpp"
#include "fuzz_input.hpp"

using namespace delta::canopen;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  delta::fuzz::Input in(data, size);
  const auto node = static_cast<std::uint8_t>(1 + in.u8() % 127);
  const std::int64_t timeout_ns = static_cast<std::int64_t>(in.u16()) * 1000;  // 0: default
  SdoClient c;
  c.reset(node, timeout_ns);

  std::deque<SdoRequest> submitted;  // accepted, not yet sent
  std::deque<SdoRequest> sent;       // sent, result not yet taken
  std::uint32_t next_tag = 1;
  std::uint32_t last_result_tag = 0;
  std::uint64_t now = 1'000'000;
  bool have_last_request = false;
  SdoMsg last_request{};

  for (int k = 0; k < 256 && !in.empty(); ++k) {
    switch (in.u8() % 7) {
      case 0: {  // submit
        SdoRequest r;
        r.index = in.u16();
        r.sub = in.u8();
        r.write = in.flag();
        r.value = in.u32();
        r.size = static_cast<std::uint8_t>(1 + in.u8() % 4);
        r.tag = next_tag++;
        const bool ok = c.submit(r);
        FUZZ_CHECK(ok == (submitted.size() < SdoClient::kQueueCapacity));
        if (ok) submitted.push_back(r);
        break;
      }
      case 1: {  // any frame
        CanFrame f = in.frame();
        if (in.flag()) f.id = kSdoTxBase + node;  // addressed to this client
        (void)c.on_frame(f, now);
        break;
      }
      case 2: {  // a response to the last request, fields fuzzed a little
        if (!have_last_request) break;
        const std::uint8_t how = in.u8();
        const std::uint16_t index = (how & 0x10) ? in.u16() : last_request.index;
        const std::uint8_t sub = (how & 0x20) ? in.u8() : last_request.subindex;
        CanFrame f;
        switch (how % 4) {
          case 0: f = make_sdo_upload_response(node, index, sub, in.u32(), static_cast<std::uint8_t>(1 + in.u8() % 4)); break;
          case 1: f = make_sdo_download_response(node, index, sub); break;
          case 2: f = make_sdo_abort(node, index, sub, in.u32(), true); break;
          default: f = make_sdo_upload_response(node, index, sub, in.u32(), 4); f.data[0] = in.u8(); break;
        }
        FUZZ_CHECK(c.on_frame(f, now));
        break;
      }
      case 3: {  // time passes, poll
        now += static_cast<std::uint64_t>(in.u16()) * 1000;
        const auto f = c.poll(now);
        if (!f) break;
        FUZZ_CHECK(delta::fuzz::sendable(*f));
        FUZZ_CHECK(f->id == kSdoRxBase + node);
        const auto m = parse_sdo(*f, true);
        FUZZ_CHECK(m.has_value());
        if (m->kind == SdoMsg::Kind::Abort) break;
        FUZZ_CHECK(!submitted.empty());
        const SdoRequest r = submitted.front();
        submitted.pop_front();
        FUZZ_CHECK(m->index == r.index && m->subindex == r.sub);
        if (r.write) {
          FUZZ_CHECK(m->kind == SdoMsg::Kind::DownloadRequest && m->size == r.size);
          const std::uint32_t mask = r.size >= 4 ? 0xFFFFFFFFu : ((1u << (8 * r.size)) - 1u);
          FUZZ_CHECK(m->value == (r.value & mask));
        } else {
          FUZZ_CHECK(m->kind == SdoMsg::Kind::UploadRequest);
        }
        sent.push_back(r);
        last_request = *m;
        have_last_request = true;
        break;
      }
      case 4: {  // take a result
        const auto r = c.take_result();
        if (!r) break;
        FUZZ_CHECK(r->node == node);
        FUZZ_CHECK(r->tag > last_result_tag);
        last_result_tag = r->tag;
        // Results of requests sent earlier may have been dropped (result queue full).
        while (!sent.empty() && sent.front().tag < r->tag) sent.pop_front();
        FUZZ_CHECK(!sent.empty() && sent.front().tag == r->tag);
        const SdoRequest q = sent.front();
        sent.pop_front();
        FUZZ_CHECK(r->index == q.index && r->sub == q.sub && r->write == q.write);
        if (r->status == SdoStatus::Timeout) FUZZ_CHECK(r->abort_code == kAbortTimeout);
        if (r->status == SdoStatus::Protocol) FUZZ_CHECK(r->abort_code != 0);
        if (r->status == SdoStatus::Ok && r->write) FUZZ_CHECK(r->value == 0);
        FUZZ_CHECK(r->size <= 4);
        char buf[200];
        FUZZ_CHECK(format_sdo_result(*r, buf, sizeof buf) > 0);
        break;
      }
      case 5:
        c.clear();
        submitted.clear();
        sent.clear();
        have_last_request = false;
        break;
      default:
        FUZZ_CHECK(c.queued() == submitted.size());
        if (!submitted.empty()) FUZZ_CHECK(c.busy());
        break;
    }
    FUZZ_CHECK(c.queued() <= SdoClient::kQueueCapacity);
  }
  return 0;
}
