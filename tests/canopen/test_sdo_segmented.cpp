// Segmented SDO transfers: the frames (command bytes by CiA 301), the client against the
// server of sdo_segmented.hpp over a test dictionary, and each protocol error with its
// named abort code (toggle bit, length, command, time-out, the server's own abort).
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/sdo_client.hpp"
#include "delta/canopen/sdo_segmented.hpp"

using namespace delta::canopen;

namespace {

constexpr std::uint64_t kMs = 1'000'000;

/// A dictionary of byte strings; objects listed in `read_only` refuse writes.
class TestDictionary final : public SdoObjectAccess {
 public:
  std::map<std::pair<std::uint16_t, std::uint8_t>, std::vector<std::uint8_t>> objects;
  std::vector<std::pair<std::uint16_t, std::uint8_t>> read_only;

  std::uint32_t sdo_read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t cap,
                         std::size_t& len) noexcept override {
    const auto it = objects.find({index, sub});
    if (it == objects.end()) return kAbortNoObject;
    len = it->second.size();
    if (len > cap) return kAbortOutOfMemory;
    if (len > 0) std::memcpy(out, it->second.data(), len);
    return 0;
  }
  std::uint32_t sdo_write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data, std::size_t len,
                          bool /*len_known*/) noexcept override {
    for (const auto& r : read_only)
      if (r == std::make_pair(index, sub)) return kAbortReadOnly;
    objects[{index, sub}].assign(data, data + len);
    return 0;
  }
};

std::vector<std::uint8_t> bytes(const std::string& s) { return {s.begin(), s.end()}; }

/// A client and a server on node 5, frames passed by hand; `wire` records both ways.
struct Pair {
  SdoClient client;
  SdoServer server;
  TestDictionary od;
  std::vector<CanFrame> wire;
  std::uint64_t t = kMs;
  Pair() {
    client.reset(5, 10 * static_cast<std::int64_t>(kMs));
    server.reset(5);
  }
  /// Runs the exchange until the client has nothing to send; returns the result.
  std::optional<SdoResult> run() {
    for (int k = 0; k < 100; ++k) {
      const auto f = client.poll(t);
      if (!f) break;
      wire.push_back(*f);
      if (const auto r = server.on_request(*f, od)) {
        wire.push_back(*r);
        client.on_frame(*r, t);
      }
      t += kMs;
    }
    return client.take_result();
  }
};

}  // namespace

TEST(SdoSegmented, FramesFollowCia301) {
  const std::uint8_t d[7] = {1, 2, 3, 4, 5, 6, 7};
  CanFrame f = make_sdo_download_init_segmented(5, 0x2010, 0, 20);
  EXPECT_EQ(f.id, 0x605u);
  EXPECT_EQ(f.data[0], 0x21);
  EXPECT_EQ(get_u32(&f.data[4]), 20u);
  EXPECT_EQ(make_sdo_download_segment(5, false, d, 7, false).data[0], 0x00);
  EXPECT_EQ(make_sdo_download_segment(5, true, d, 6, true).data[0], 0x13);  // t, n = 1, c
  EXPECT_EQ(make_sdo_download_segment_response(5, true).data[0], 0x30);
  EXPECT_EQ(make_sdo_download_segment_response(5, true).id, 0x585u);
  EXPECT_EQ(make_sdo_upload_init_segmented(5, 0x1008, 0, 38).data[0], 0x41);
  EXPECT_EQ(make_sdo_upload_segment_request(5, true).data[0], 0x70);
  EXPECT_EQ(make_sdo_upload_segment(5, false, d, 3, true).data[0], 0x09);  // n = 4, c

  auto seg = parse_sdo_frame(make_sdo_upload_segment(5, true, d, 3, true), false);
  ASSERT_TRUE(seg);
  EXPECT_EQ(seg->kind, SdoFrame::Kind::UploadSegment);
  EXPECT_TRUE(seg->toggle);
  EXPECT_TRUE(seg->last);
  EXPECT_EQ(seg->len, 3u);
  EXPECT_EQ(seg->data[2], 3u);
  auto init = parse_sdo_frame(make_sdo_upload_init_segmented(5, 0x1008, 0, 38), false);
  ASSERT_TRUE(init);
  EXPECT_EQ(init->kind, SdoFrame::Kind::UploadInitResponse);
  EXPECT_FALSE(init->expedited);
  EXPECT_TRUE(init->size_indicated);
  EXPECT_EQ(init->size, 38u);
  EXPECT_EQ(init->index, 0x1008u);
  auto exp = parse_sdo_frame(make_sdo_download(5, 0x6060, 0, 8, 1), true);
  ASSERT_TRUE(exp);
  EXPECT_TRUE(exp->expedited);
  EXPECT_EQ(exp->len, 1u);
  EXPECT_EQ(parse_sdo_frame(make_sdo_upload_segment_request(5, false), true)->kind,
            SdoFrame::Kind::UploadSegmentRequest);
  // A client frame is no server frame; reserved bits, block transfers, a short frame: none.
  EXPECT_FALSE(parse_sdo_frame(make_sdo_upload_segment_request(5, false), false));
  CanFrame bad = make_sdo_upload_segment_request(5, false);
  bad.data[0] = 0x61;  // upload segment request with a reserved bit
  EXPECT_FALSE(parse_sdo_frame(bad, true));
  bad.data[0] = 0xC0;  // block download
  EXPECT_FALSE(parse_sdo_frame(bad, true));
  bad.data[0] = 0x40;
  bad.len = 7;
  EXPECT_FALSE(parse_sdo_frame(bad, true));
}

TEST(SdoSegmented, DownloadOfALongValue) {
  Pair p;
  const std::string v = "crank one, motor 7";  // 18 bytes: segments of 7, 7, 4
  ASSERT_TRUE(p.client.write_bytes(0x2010, 0, reinterpret_cast<const std::uint8_t*>(v.data()), v.size(), 9));
  const auto r = p.run();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Ok);
  EXPECT_TRUE(r->write);
  EXPECT_TRUE(r->segmented);
  EXPECT_EQ(r->tag, 9u);
  EXPECT_EQ(p.od.objects[std::make_pair(std::uint16_t{0x2010}, std::uint8_t{0})], bytes(v));
  // initiate + ack, three segments + acks with the toggle 0, 1, 0, the last with c = 1
  ASSERT_EQ(p.wire.size(), 8u);
  EXPECT_EQ(p.wire[0].data[0], 0x21);
  EXPECT_EQ(p.wire[1].data[0], 0x60);
  EXPECT_EQ(p.wire[2].data[0], 0x00);
  EXPECT_EQ(p.wire[3].data[0], 0x20);
  EXPECT_EQ(p.wire[4].data[0], 0x10);
  EXPECT_EQ(p.wire[5].data[0], 0x30);
  EXPECT_EQ(p.wire[6].data[0], 0x07);  // t = 0, n = 3 unused, c = 1
  EXPECT_EQ(p.wire[7].data[0], 0x20);
  EXPECT_FALSE(p.server.busy());
}

TEST(SdoSegmented, UploadOfALongValueAndShortOnesExpedited) {
  Pair p;
  const std::string name = "delta-ct simulated CiA 402 servo drive";
  p.od.objects[{0x1008, 0}] = bytes(name);
  p.od.objects[{0x6041, 0}] = {0x37, 0x06};
  ASSERT_TRUE(p.client.read(0x1008, 0, 1));
  auto r = p.run();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Ok);
  EXPECT_TRUE(r->segmented);
  EXPECT_EQ(r->length, name.size());
  EXPECT_FALSE(r->truncated());
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(r->data.data()), r->length), name);
  EXPECT_EQ(p.wire.size(), 2u + 2u * 6u);  // initiate + 6 segments of up to 7 bytes
  p.wire.clear();
  ASSERT_TRUE(p.client.read(0x6041, 0, 2));
  r = p.run();
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->segmented);
  EXPECT_EQ(r->value, 0x0637u);
  EXPECT_EQ(r->size, 2u);
  EXPECT_EQ(p.wire.size(), 2u);
  // A value longer than the client keeps: the transfer completes, the surplus is counted.
  p.od.objects[{0x2011, 0}] = std::vector<std::uint8_t>(100, 0x41);
  ASSERT_TRUE(p.client.read(0x2011, 0));
  r = p.run();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Ok);
  EXPECT_EQ(r->length, 100u);
  EXPECT_TRUE(r->truncated());
  EXPECT_EQ(r->data[kSdoMaxData - 1], 0x41);
}

TEST(SdoSegmented, ClientAbortsAWrongToggleBitOrLength) {
  // A server that repeats the toggle bit of its first segment.
  SdoClient c;
  c.reset(5, 10 * static_cast<std::int64_t>(kMs));
  ASSERT_TRUE(c.read(0x1008, 0));
  ASSERT_TRUE(c.poll(kMs));
  ASSERT_TRUE(c.on_frame(make_sdo_upload_init_segmented(5, 0x1008, 0, 14), kMs));
  auto req = c.poll(2 * kMs);
  ASSERT_TRUE(req);
  EXPECT_EQ(req->data[0], 0x60);
  const std::uint8_t d[7] = {'a', 'b', 'c', 'd', 'e', 'f', 'g'};
  c.on_frame(make_sdo_upload_segment(5, false, d, 7, false), 2 * kMs);
  req = c.poll(3 * kMs);
  ASSERT_TRUE(req);
  EXPECT_EQ(req->data[0], 0x70);  // t = 1
  c.on_frame(make_sdo_upload_segment(5, false, d, 7, true), 3 * kMs);  // t = 0 again
  const auto abort = c.poll(4 * kMs);
  ASSERT_TRUE(abort);
  const auto m = parse_sdo(*abort, true);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->kind, SdoMsg::Kind::Abort);
  EXPECT_EQ(m->value, kAbortToggle);
  EXPECT_EQ(m->index, 0x1008u);
  auto r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Protocol);
  EXPECT_EQ(r->abort_code, 0x05030000u);
  char b[200];
  format_sdo_result(*r, b, sizeof b);
  EXPECT_STREQ(b, "node 5: SDO read 0x1008:00 protocol error (0x05030000 toggle bit not alternated)");

  // Size indicated 10, 14 bytes sent: length mismatch.
  ASSERT_TRUE(c.read(0x1009, 0));
  ASSERT_TRUE(c.poll(5 * kMs));
  c.on_frame(make_sdo_upload_init_segmented(5, 0x1009, 0, 10), 5 * kMs);
  ASSERT_TRUE(c.poll(6 * kMs));
  c.on_frame(make_sdo_upload_segment(5, false, d, 7, false), 6 * kMs);
  ASSERT_TRUE(c.poll(7 * kMs));
  c.on_frame(make_sdo_upload_segment(5, true, d, 7, true), 7 * kMs);
  ASSERT_TRUE(c.poll(8 * kMs));
  r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Protocol);
  EXPECT_EQ(r->abort_code, kAbortLengthMismatch);
  EXPECT_STREQ(sdo_abort_text(r->abort_code), "data type does not match, length of service parameter does not match");

  // A segment where an initiate response belongs: command specifier.
  ASSERT_TRUE(c.write(0x6060, 0, 8, 1));
  ASSERT_TRUE(c.poll(9 * kMs));
  c.on_frame(make_sdo_upload_segment(5, false, d, 7, true), 9 * kMs);
  ASSERT_TRUE(c.poll(10 * kMs));
  r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->abort_code, kAbortCommandSpecifier);
}

TEST(SdoSegmented, ServerAbortsAWrongToggleBitAndReportsTheObjectsOwnAbort) {
  TestDictionary od;
  od.read_only = {{0x1008, 0}};
  SdoServer s;
  s.reset(5);
  const std::uint8_t d[7] = {1, 2, 3, 4, 5, 6, 7};
  ASSERT_TRUE(s.on_request(make_sdo_download_init_segmented(5, 0x2010, 0, 14), od));
  ASSERT_TRUE(s.on_request(make_sdo_download_segment(5, false, d, 7, false), od));
  auto r = s.on_request(make_sdo_download_segment(5, false, d, 7, true), od);  // toggle not alternated
  ASSERT_TRUE(r);
  auto m = parse_sdo(*r, false);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->kind, SdoMsg::Kind::Abort);
  EXPECT_EQ(m->value, kAbortToggle);
  EXPECT_EQ(m->index, 0x2010u);
  EXPECT_FALSE(s.busy());
  EXPECT_TRUE(od.objects.empty());  // nothing written
  // A segment without a transfer: command specifier.
  r = s.on_request(make_sdo_download_segment(5, false, d, 7, true), od);
  ASSERT_TRUE(r);
  EXPECT_EQ(parse_sdo(*r, false)->value, kAbortCommandSpecifier);

  // The object's own refusal comes after the last segment, and the client names it.
  Pair p;
  p.od.read_only = {{0x1008, 0}};
  const std::string v = "a new device name";
  ASSERT_TRUE(p.client.write_bytes(0x1008, 0, reinterpret_cast<const std::uint8_t*>(v.data()), v.size()));
  const auto res = p.run();
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, SdoStatus::Abort);
  EXPECT_EQ(res->abort_code, kAbortReadOnly);
  EXPECT_TRUE(res->segmented);
  char b[200];
  format_sdo_result(*res, b, sizeof b);
  EXPECT_STREQ(b, "node 5: SDO write 0x1008:00 aborted: 0x06010002 attempt to write a read only object");
}

TEST(SdoSegmented, EachSegmentHasItsOwnTimeout) {
  SdoClient c;
  c.reset(5, 10 * static_cast<std::int64_t>(kMs));
  const std::uint8_t v[12] = {};
  ASSERT_TRUE(c.write_bytes(0x2010, 0, v, sizeof v));
  ASSERT_TRUE(c.poll(0));
  c.on_frame(make_sdo_download_response(5, 0x2010, 0), 5 * kMs);
  ASSERT_TRUE(c.poll(8 * kMs));  // the first segment, its deadline 18 ms
  EXPECT_FALSE(c.poll(17 * kMs));
  const auto abort = c.poll(18 * kMs);
  ASSERT_TRUE(abort);
  EXPECT_EQ(parse_sdo(*abort, true)->value, kAbortTimeout);
  const auto r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Timeout);
  EXPECT_TRUE(r->segmented);
  // A write of 0 or more than kSdoMaxData bytes is refused at submit.
  EXPECT_FALSE(c.write_bytes(0x2010, 0, v, 0));
  SdoRequest big;
  big.write = true;
  big.size = kSdoMaxData + 1;
  EXPECT_FALSE(c.submit(big));
}
