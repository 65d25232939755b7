// SDO client: one outstanding transfer, queue, time-out, aborts, protocol errors.
#include <gtest/gtest.h>

#include <string>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/sdo_client.hpp"

using namespace delta::canopen;

namespace {
constexpr std::uint64_t kMs = 1'000'000;

std::string text(const SdoResult& r) {
  char buf[200];
  format_sdo_result(r, buf, sizeof buf);
  return buf;
}
}  // namespace

TEST(SdoClient, OneOutstandingTransferInOrder) {
  SdoClient c;
  c.reset(5, 50 * kMs);
  ASSERT_TRUE(c.read(0x1018, 1, 11));
  ASSERT_TRUE(c.write(0x6060, 0, 8, 1, 12));
  auto f = c.poll(0);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->id, 0x605u);
  const auto req = parse_sdo(*f, true);
  ASSERT_TRUE(req);
  EXPECT_EQ(req->kind, SdoMsg::Kind::UploadRequest);
  EXPECT_EQ(req->index, 0x1018);
  // The second request waits for the first to finish.
  EXPECT_FALSE(c.poll(1 * kMs));
  EXPECT_TRUE(c.busy());
  c.on_frame(make_sdo_upload_response(5, 0x1018, 1, 0x0000029A, 4), 2 * kMs);
  auto r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Ok);
  EXPECT_EQ(r->value, 0x29Au);
  EXPECT_EQ(r->tag, 11u);
  EXPECT_FALSE(r->write);
  f = c.poll(3 * kMs);
  ASSERT_TRUE(f);
  const auto w = parse_sdo(*f, true);
  ASSERT_TRUE(w);
  EXPECT_EQ(w->kind, SdoMsg::Kind::DownloadRequest);
  EXPECT_EQ(w->value, 8u);
  EXPECT_EQ(w->size, 1);
  c.on_frame(make_sdo_download_response(5, 0x6060, 0), 4 * kMs);
  r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Ok);
  EXPECT_TRUE(r->write);
  EXPECT_EQ(r->tag, 12u);
  EXPECT_FALSE(c.busy());
  EXPECT_FALSE(c.take_result());
}

TEST(SdoClient, QueueHasAFixedCapacity) {
  SdoClient c;
  c.reset(5, 50 * kMs);
  for (std::size_t i = 0; i < SdoClient::kQueueCapacity; ++i) EXPECT_TRUE(c.read(0x2000, static_cast<std::uint8_t>(i)));
  EXPECT_FALSE(c.read(0x2000, 99));
  EXPECT_EQ(c.queued(), SdoClient::kQueueCapacity);
}

TEST(SdoClient, TimeoutReportsObjectAndSendsAbort) {
  SdoClient c;
  c.reset(7, 100 * kMs);
  c.read(0x6502, 0);
  ASSERT_TRUE(c.poll(1000 * kMs));
  EXPECT_FALSE(c.poll(1099 * kMs));  // 99 ms: not yet
  EXPECT_FALSE(c.take_result());
  const auto abort = c.poll(1100 * kMs);
  ASSERT_TRUE(abort);
  EXPECT_EQ(abort->id, 0x607u);
  const auto a = parse_sdo(*abort, true);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->kind, SdoMsg::Kind::Abort);
  EXPECT_EQ(a->value, kAbortTimeout);
  const auto r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Timeout);
  EXPECT_EQ(text(*r), "node 7: SDO read 0x6502:00 timed out (0x05040000 SDO protocol timed out)");
  // A late response is not mistaken for a new transfer.
  c.on_frame(make_sdo_upload_response(7, 0x6502, 0, 0x80, 4), 1200 * kMs);
  EXPECT_FALSE(c.take_result());
  EXPECT_EQ(c.unexpected_frames(), 1u);
}

TEST(SdoClient, ServerAbortCarriesCodeAndText) {
  SdoClient c;
  c.reset(3, 100 * kMs);
  c.write(0x1600, 1, 0x20000020, 4);
  ASSERT_TRUE(c.poll(0));
  c.on_frame(make_sdo_abort(3, 0x1600, 1, kAbortNoMap, true), 1 * kMs);
  const auto r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Abort);
  EXPECT_EQ(r->abort_code, kAbortNoMap);
  EXPECT_EQ(text(*r), "node 3: SDO write 0x1600:01 aborted: 0x06040041 object cannot be mapped to the PDO");
  EXPECT_FALSE(c.poll(2 * kMs));  // no client abort after a server abort
}

TEST(SdoClient, MismatchedAndMalformedResponses) {
  SdoClient c;
  c.reset(3, 100 * kMs);
  c.read(0x1018, 1);
  ASSERT_TRUE(c.poll(0));
  // Frames for another node are not consumed.
  EXPECT_FALSE(c.on_frame(make_sdo_upload_response(4, 0x1018, 1, 1, 4), 0));
  // Response for another object: protocol error and a client abort.
  c.on_frame(make_sdo_upload_response(3, 0x1018, 2, 1, 4), 1 * kMs);
  auto r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Protocol);
  auto ab = c.poll(2 * kMs);
  ASSERT_TRUE(ab);
  EXPECT_EQ(parse_sdo(*ab, true)->kind, SdoMsg::Kind::Abort);

  // A write answered with an upload response.
  c.write(0x6060, 0, 10, 1);
  ASSERT_TRUE(c.poll(3 * kMs));
  c.on_frame(make_sdo_upload_response(3, 0x6060, 0, 10, 1), 4 * kMs);
  r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Protocol);
  ASSERT_TRUE(c.poll(5 * kMs));  // the abort

  // An unknown command specifier.
  c.read(0x6041, 0);
  ASSERT_TRUE(c.poll(6 * kMs));
  CanFrame junk = make_sdo_upload_response(3, 0x6041, 0, 0, 2);
  junk.data[0] = 0xE0;
  c.on_frame(junk, 7 * kMs);
  r = c.take_result();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, SdoStatus::Protocol);
  EXPECT_EQ(r->abort_code, kAbortCommandSpecifier);
}

TEST(SdoClient, ClearDropsEverything) {
  SdoClient c;
  c.reset(3, 100 * kMs);
  c.read(0x1018, 1);
  c.read(0x1018, 2);
  ASSERT_TRUE(c.poll(0));
  c.clear();
  EXPECT_FALSE(c.busy());
  EXPECT_FALSE(c.poll(200 * kMs));  // the cleared transfer does not time out
  EXPECT_FALSE(c.take_result());
}
