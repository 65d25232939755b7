// Fuzz target: the SDO client's response handling (canopen/sdo_client.hpp), expedited and
// segmented transfers.
//
// Input: a node id and time-out, then operations: submit a request (reads; writes of 1..64
// bytes, more than 4 segmented), deliver an arbitrary frame, deliver a response to the
// client's last frame with fuzzed fields (expedited or segmented upload, download
// acknowledgement, upload segments with a right or wrong toggle bit, a size indicated or
// not, an abort), let time pass and poll, take a result, clear.
// Properties, for any sequence:
//  - every frame the client sends parses as a client SDO frame on 0x600 + node;
//    initiate requests go out in submission order with their index, sub-index and
//    direction; a write of up to 4 bytes is expedited with its value, a longer one a
//    segmented initiate with its size, then segments whose bytes are the request's in
//    order, toggles alternating from 0, the last one flagged and nothing beyond the size;
//    upload segment requests alternate their toggle from 0;
//  - a segment (or acknowledgement) with the wrong toggle bit is answered with abort
//    0x05030000 and ends the transfer with Protocol and that code;
//  - every result belongs to this node and to a request that was sent (same index,
//    sub-index, direction, tag), results come in sending order, the status is consistent
//    with its codes (Timeout: 0x05040000, Protocol: an abort code set), a read that
//    completes from well-formed segments returns exactly the bytes delivered;
//  - the queues never exceed their capacities.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <deque>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/sdo_client.hpp"
#include "delta/canopen/sdo_segmented.hpp"
#include "fuzz_input.hpp"

using namespace delta::canopen;

namespace {

/// What the client's last frame asked for, and the state of the transfer as the harness
/// sees it (to answer in sequence, or not).
struct Wire {
  bool have = false;
  SdoFrame last{};          ///< the client's last frame
  bool seg_write = false;   ///< the outstanding request is a segmented write
  std::size_t sent_bytes = 0;   ///< segment bytes the client sent for it
  bool expect_toggle = false;   ///< the toggle of the client's next segment / request
  std::vector<std::uint8_t> delivered;  ///< upload bytes delivered in sequence
  bool clean = true;        ///< only well-formed, in-sequence responses so far
  bool wrong_toggle = false;  ///< the last response had the wrong toggle bit
};

}  // namespace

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
  Wire w;

  for (int k = 0; k < 256 && !in.empty(); ++k) {
    switch (in.u8() % 7) {
      case 0: {  // submit
        SdoRequest r;
        r.index = in.u16();
        r.sub = in.u8();
        r.write = in.flag();
        r.value = in.u32();
        r.size = static_cast<std::uint8_t>(in.flag() ? 1 + in.u8() % 4 : 1 + in.u8() % kSdoMaxData);
        for (std::size_t i = 0; i < r.size; ++i) r.data[i] = in.u8();
        if (r.write && r.size <= 4) {  // an expedited write carries `value`; make data agree
          for (std::size_t i = 0; i < 4; ++i) r.data[i] = static_cast<std::uint8_t>(r.value >> (8 * i));
        }
        r.tag = next_tag++;
        const bool ok = c.submit(r);
        FUZZ_CHECK(ok == (submitted.size() < SdoClient::kQueueCapacity));
        if (ok) submitted.push_back(r);
        break;
      }
      case 1: {  // any frame
        CanFrame f = in.frame();
        if (in.flag()) f.id = kSdoTxBase + node;  // addressed to this client
        if (c.on_frame(f, now)) {  // it may end or disturb the transfer
          w.clean = false;
          w.have = false;
        }
        break;
      }
      case 2: {  // a response to the client's last frame, fields fuzzed a little
        if (!w.have) break;
        const std::uint8_t how = in.u8();
        const bool bad_toggle = (how & 0x40) != 0 && (how & 0x80) != 0;  // a quarter of the time
        CanFrame f;
        bool answered = true;
        w.wrong_toggle = false;
        switch (w.last.kind) {
          case SdoFrame::Kind::UploadInit: {
            const std::uint16_t index = (how & 0x10) ? in.u16() : w.last.index;
            const std::uint8_t sub = (how & 0x20) ? in.u8() : w.last.sub;
            if (index != w.last.index || sub != w.last.sub) w.clean = false;
            if (how % 3 == 0) {
              const std::uint32_t v = in.u32();
              const auto n = static_cast<std::uint8_t>(1 + in.u8() % 4);
              f = make_sdo_upload_response(node, index, sub, v, n);
            } else if (how % 3 == 1) {
              f = make_sdo_upload_init_segmented(node, index, sub, in.u8() % 100);
              if ((how & 0x08) != 0) f.data[0] = 0x40;  // size not indicated
            } else {
              f = make_sdo_abort(node, index, sub, in.u32(), true);
            }
            w.delivered.clear();
            w.expect_toggle = false;
            break;
          }
          case SdoFrame::Kind::UploadSegmentRequest: {
            std::uint8_t b[7];
            const std::size_t n = in.u8() % 8;
            for (std::size_t i = 0; i < n; ++i) b[i] = in.u8();
            const bool t = bad_toggle ? !w.last.toggle : w.last.toggle;
            f = make_sdo_upload_segment(node, t, b, n, (how & 0x01) != 0);
            if (bad_toggle) {
              w.wrong_toggle = true;
            } else {
              w.delivered.insert(w.delivered.end(), b, b + n);
            }
            break;
          }
          case SdoFrame::Kind::DownloadInit: {
            const std::uint16_t index = (how & 0x10) ? in.u16() : w.last.index;
            const std::uint8_t sub = (how & 0x20) ? in.u8() : w.last.sub;
            if (index != w.last.index || sub != w.last.sub) w.clean = false;
            f = (how % 4 == 3) ? make_sdo_abort(node, index, sub, in.u32(), true)
                               : make_sdo_download_response(node, index, sub);
            break;
          }
          case SdoFrame::Kind::DownloadSegment: {
            const bool t = bad_toggle ? !w.last.toggle : w.last.toggle;
            f = make_sdo_download_segment_response(node, t);
            w.wrong_toggle = bad_toggle;
            break;
          }
          default: answered = false; break;
        }
        if (!answered) break;
        FUZZ_CHECK(c.on_frame(f, now));
        w.have = false;  // answered: the client's next frame comes next
        if (w.wrong_toggle) {
          // The client must abort with 0x05030000 at its next poll.
          const auto a = c.poll(now);
          FUZZ_CHECK(a.has_value());
          const auto m = parse_sdo_frame(*a, true);
          FUZZ_CHECK(m && m->kind == SdoFrame::Kind::Abort && m->abort_code == kAbortToggle);
          FUZZ_CHECK(!sent.empty());
          FUZZ_CHECK(m->index == sent.back().index && m->sub == sent.back().sub);
        }
        break;
      }
      case 3: {  // time passes, poll
        now += static_cast<std::uint64_t>(in.u16()) * 1000;
        const auto f = c.poll(now);
        if (!f) break;
        FUZZ_CHECK(delta::fuzz::sendable(*f));
        FUZZ_CHECK(f->id == kSdoRxBase + node);
        const auto m = parse_sdo_frame(*f, true);
        FUZZ_CHECK(m.has_value());
        w.last = *m;
        w.have = m->kind != SdoFrame::Kind::Abort;
        switch (m->kind) {
          case SdoFrame::Kind::Abort: w.have = false; break;
          case SdoFrame::Kind::DownloadInit:
          case SdoFrame::Kind::UploadInit: {
            FUZZ_CHECK(!submitted.empty());
            const SdoRequest r = submitted.front();
            submitted.pop_front();
            FUZZ_CHECK(m->index == r.index && m->sub == r.sub);
            FUZZ_CHECK(r.write == (m->kind == SdoFrame::Kind::DownloadInit));
            if (r.write && r.size <= 4) {
              FUZZ_CHECK(m->expedited && m->size_indicated && m->len == r.size);
              FUZZ_CHECK(std::memcmp(m->data.data(), r.data.data(), r.size) == 0);
            } else if (r.write) {
              FUZZ_CHECK(!m->expedited && m->size_indicated && m->size == r.size);
            }
            sent.push_back(r);
            w.seg_write = r.write && r.size > 4;
            w.sent_bytes = 0;
            w.expect_toggle = false;
            w.delivered.clear();
            w.clean = true;
            break;
          }
          case SdoFrame::Kind::DownloadSegment: {
            FUZZ_CHECK(!sent.empty() && w.seg_write);
            const SdoRequest& r = sent.back();
            FUZZ_CHECK(m->toggle == w.expect_toggle);
            FUZZ_CHECK(m->len >= 1 && w.sent_bytes + m->len <= r.size);
            FUZZ_CHECK(std::memcmp(m->data.data(), r.data.data() + w.sent_bytes, m->len) == 0);
            w.sent_bytes += m->len;
            FUZZ_CHECK(m->last == (w.sent_bytes == r.size));
            w.expect_toggle = !w.expect_toggle;
            break;
          }
          case SdoFrame::Kind::UploadSegmentRequest:
            FUZZ_CHECK(!sent.empty() && !sent.back().write);
            FUZZ_CHECK(m->toggle == w.expect_toggle);
            w.expect_toggle = !w.expect_toggle;
            break;
          default: FUZZ_CHECK(false); break;  // not a client frame
        }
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
        if (r->status == SdoStatus::Ok && !r->write && r->segmented && sent.empty() && w.clean) {
          FUZZ_CHECK(r->length == w.delivered.size());
          const std::size_t n = std::min<std::size_t>(r->length, kSdoMaxData);
          FUZZ_CHECK(n == 0 || std::memcmp(r->data.data(), w.delivered.data(), n) == 0);
        }
        char buf[200];
        FUZZ_CHECK(format_sdo_result(*r, buf, sizeof buf) > 0);
        break;
      }
      case 5:
        c.clear();
        submitted.clear();
        sent.clear();
        w = Wire{};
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
