// CiA 301 codecs (NMT, SYNC, heartbeat, EMCY, expedited SDO) and the CiA 402 state decode.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"

using namespace delta::canopen;

namespace {
CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (auto b : bytes) f.data[i++] = b;
  return f;
}
}  // namespace

TEST(Nmt, EncodeAndParseEveryCommand) {
  for (auto cmd : {NmtCommand::Start, NmtCommand::Stop, NmtCommand::PreOperational, NmtCommand::ResetNode,
                   NmtCommand::ResetCommunication}) {
    const CanFrame f = make_nmt(cmd, 5);
    EXPECT_EQ(f.id, 0x000u);
    ASSERT_EQ(f.len, 2);
    EXPECT_EQ(f.data[0], static_cast<std::uint8_t>(cmd));
    EXPECT_EQ(f.data[1], 5);
    const auto m = parse_nmt(f);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->cmd, cmd);
    EXPECT_EQ(m->node, 5);
  }
  const auto all = parse_nmt(make_nmt(NmtCommand::Start, 0));
  ASSERT_TRUE(all);
  EXPECT_EQ(all->node, 0);
}

TEST(Nmt, MalformedFramesAreRefused) {
  EXPECT_FALSE(parse_nmt(frame(0x000, {0x01})));              // DLC 1
  EXPECT_FALSE(parse_nmt(frame(0x000, {0x01, 0x05, 0x00})));  // DLC 3
  EXPECT_FALSE(parse_nmt(frame(0x000, {0x03, 0x05})));        // unknown command
  EXPECT_FALSE(parse_nmt(frame(0x000, {0x01, 0x80})));        // node 128
  EXPECT_FALSE(parse_nmt(frame(0x001, {0x01, 0x05})));        // not the NMT id
  CanFrame rtr = make_nmt(NmtCommand::Start, 1);
  rtr.flags = CanFrame::kRtr;
  EXPECT_FALSE(parse_nmt(rtr));
}

TEST(Sync, WithAndWithoutCounter) {
  const CanFrame a = make_sync();
  EXPECT_EQ(a.id, 0x080u);
  EXPECT_EQ(a.len, 0);
  const CanFrame b = make_sync(7);
  EXPECT_EQ(b.len, 1);
  EXPECT_EQ(b.data[0], 7);
}

TEST(Heartbeat, RoundTripEveryState) {
  for (auto s : {NmtState::BootUp, NmtState::Stopped, NmtState::Operational, NmtState::PreOperational}) {
    const CanFrame f = make_heartbeat(42, s);
    EXPECT_EQ(f.id, 0x700u + 42);
    const auto m = parse_heartbeat(f);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->node, 42);
    EXPECT_EQ(m->state, s);
  }
  // The legacy toggle bit (bit 7) is ignored.
  const auto t = parse_heartbeat(frame(0x705, {0x85}));
  ASSERT_TRUE(t);
  EXPECT_EQ(t->state, NmtState::Operational);
}

TEST(Heartbeat, MalformedFramesAreRefused) {
  EXPECT_FALSE(parse_heartbeat(frame(0x705, {})));            // DLC 0
  EXPECT_FALSE(parse_heartbeat(frame(0x705, {0x05, 0x00})));  // DLC 2
  EXPECT_FALSE(parse_heartbeat(frame(0x705, {0x06})));        // unknown state
  EXPECT_FALSE(parse_heartbeat(frame(0x700, {0x05})));        // node 0
  EXPECT_FALSE(parse_heartbeat(frame(0x685, {0x05})));        // other function code
  CanFrame rtr = frame(0x705, {0x05});
  rtr.flags = CanFrame::kRtr;
  EXPECT_FALSE(parse_heartbeat(rtr));
  CanFrame ext = frame(0x705, {0x05});
  ext.flags = CanFrame::kExt;
  EXPECT_FALSE(parse_heartbeat(ext));
}

TEST(Emcy, RoundTripAndText) {
  const std::uint8_t vendor[5] = {1, 2, 3, 4, 5};
  const CanFrame f = make_emcy(3, 0x8611, 0x20, vendor);
  EXPECT_EQ(f.id, 0x083u);
  ASSERT_EQ(f.len, 8);
  EXPECT_EQ(f.data[0], 0x11);  // little-endian error code
  EXPECT_EQ(f.data[1], 0x86);
  const auto m = parse_emcy(f);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->node, 3);
  EXPECT_EQ(m->error_code, 0x8611);
  EXPECT_EQ(m->error_register, 0x20);
  EXPECT_EQ(m->vendor[4], 5);
  char buf[128];
  format_emcy(*m, buf, sizeof buf);
  EXPECT_STREQ(buf, "node 3: EMCY 0x8611 following error (register 0x20)");
  EmcyMsg u = *m;
  u.error_code = 0x1234;
  format_emcy(u, buf, sizeof buf);
  EXPECT_STREQ(buf, "node 3: EMCY 0x1234 unknown error code (register 0x20)");
  EXPECT_STREQ(emcy_text(0x8612), "positioning controller");  // class fallback
}

TEST(Emcy, MalformedFramesAreRefused) {
  EXPECT_FALSE(parse_emcy(make_sync()));                              // SYNC shares 0x080
  EXPECT_FALSE(parse_emcy(frame(0x083, {0x11, 0x86, 0x20})));         // DLC 3
  CanFrame rtr = make_emcy(3, 0x8611, 0x20);
  rtr.flags = CanFrame::kRtr;
  EXPECT_FALSE(parse_emcy(rtr));
  EXPECT_FALSE(parse_emcy(frame(0x103, {0, 0, 0, 0, 0, 0, 0, 0})));  // 0x100 + 3 is not EMCY
}

TEST(Sdo, DownloadRequestAllSizes) {
  for (std::uint8_t size = 1; size <= 4; ++size) {
    const CanFrame f = make_sdo_download(9, 0x6060, 0, 0xAABBCCDD, size);
    EXPECT_EQ(f.id, 0x609u);
    ASSERT_EQ(f.len, 8);
    // ccs = 1, n = 4 - size, e = 1, s = 1 (CiA 301 7.2.4.3.3)
    EXPECT_EQ(f.data[0], 0x20 | ((4 - size) << 2) | 0x03);
    EXPECT_EQ(get_u16(&f.data[1]), 0x6060);
    const auto m = parse_sdo(f, true);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->kind, SdoMsg::Kind::DownloadRequest);
    EXPECT_EQ(m->size, size);
    const std::uint32_t mask = size == 4 ? 0xFFFFFFFFu : ((1u << (8 * size)) - 1u);
    EXPECT_EQ(m->value, 0xAABBCCDDu & mask);
    // unused bytes are zero on the wire
    for (int b = 4 + size; b < 8; ++b) EXPECT_EQ(f.data[b], 0);
  }
}

TEST(Sdo, UploadBothDirections) {
  const CanFrame req = make_sdo_upload(9, 0x1018, 1);
  EXPECT_EQ(req.data[0], 0x40);
  const auto r = parse_sdo(req, true);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, SdoMsg::Kind::UploadRequest);
  EXPECT_EQ(r->index, 0x1018);
  EXPECT_EQ(r->subindex, 1);
  // The request is not a response.
  EXPECT_FALSE(parse_sdo(req, false));

  const CanFrame resp = make_sdo_upload_response(9, 0x1018, 1, 0x000000AB, 4);
  EXPECT_EQ(resp.id, 0x589u);
  EXPECT_EQ(resp.data[0], 0x43);
  const auto m = parse_sdo(resp, false);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->kind, SdoMsg::Kind::UploadResponse);
  EXPECT_EQ(m->value, 0xABu);
  EXPECT_EQ(m->size, 4);
  const auto two = parse_sdo(make_sdo_upload_response(9, 0x6041, 0, 0x12345637, 2), false);
  ASSERT_TRUE(two);
  EXPECT_EQ(two->size, 2);
  EXPECT_EQ(two->value, 0x5637u);
  // Expedited without size indication: four bytes, size reported as 0.
  CanFrame unsized = resp;
  unsized.data[0] = 0x42;
  const auto u = parse_sdo(unsized, false);
  ASSERT_TRUE(u);
  EXPECT_EQ(u->size, 0);
  EXPECT_EQ(u->value, 0xABu);
}

TEST(Sdo, DownloadResponseAndAbortsBothDirections) {
  const auto ack = parse_sdo(make_sdo_download_response(9, 0x6060, 0), false);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->kind, SdoMsg::Kind::DownloadResponse);
  for (bool server : {true, false}) {
    const CanFrame a = make_sdo_abort(9, 0x6502, 0, kAbortNoObject, server);
    EXPECT_EQ(a.id, server ? 0x589u : 0x609u);
    EXPECT_EQ(a.data[0], 0x80);
    const auto m = parse_sdo(a, !server);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->kind, SdoMsg::Kind::Abort);
    EXPECT_EQ(m->value, kAbortNoObject);
    EXPECT_EQ(m->index, 0x6502);
  }
  EXPECT_STREQ(sdo_abort_text(kAbortNoObject), "object does not exist in the object dictionary");
  EXPECT_STREQ(sdo_abort_text(0x12345678), "");
}

TEST(Sdo, MalformedFramesAreRefused) {
  CanFrame f = make_sdo_upload_response(9, 0x1018, 1, 1, 4);
  CanFrame shortf = f;
  shortf.len = 7;
  EXPECT_FALSE(parse_sdo(shortf, false));  // DLC 7
  CanFrame rtr = f;
  rtr.flags = CanFrame::kRtr;
  EXPECT_FALSE(parse_sdo(rtr, false));
  CanFrame fd = f;
  fd.flags = CanFrame::kFd;
  EXPECT_FALSE(parse_sdo(fd, false));
  CanFrame cs = f;
  cs.data[0] = 0xE0;  // cs = 7: unknown
  EXPECT_FALSE(parse_sdo(cs, false));
  CanFrame seg = f;
  seg.data[0] = 0x41;  // upload response, segmented (e = 0)
  EXPECT_FALSE(parse_sdo(seg, false));
  CanFrame req_cs = make_sdo_upload(9, 0x1018, 1);
  req_cs.data[0] = 0x60;  // cs = 3: a server code on the request id
  EXPECT_FALSE(parse_sdo(req_cs, true));
  CanFrame wrong_dir = make_sdo_upload(9, 0x1018, 1);
  EXPECT_FALSE(parse_sdo(wrong_dir, false));  // 0x609 parsed as a response
  CanFrame node0 = f;
  node0.id = 0x580;
  EXPECT_FALSE(parse_sdo(node0, false));
}

TEST(Cia402, DecodeEveryStateAndIgnoreOtherBits) {
  using namespace cia402;
  for (State s : {State::NotReadyToSwitchOn, State::SwitchOnDisabled, State::ReadyToSwitchOn, State::SwitchedOn,
                  State::OperationEnabled, State::QuickStopActive, State::FaultReactionActive, State::Fault}) {
    const std::uint16_t bits = state_bits(s);
    EXPECT_EQ(decode_state(bits), s) << state_name(s);
    // Voltage enabled, warning, remote, target reached, following error do not change it.
    const std::uint16_t noisy = static_cast<std::uint16_t>(bits | kSwVoltageEnabled | kSwWarning | kSwRemote |
                                                           kSwTargetReached | kSwFollowingError);
    EXPECT_EQ(decode_state(noisy), s) << state_name(s);
  }
  EXPECT_EQ(decode_state(0x0637), State::OperationEnabled);  // a typical drive word
  EXPECT_EQ(decode_state(0x0250), State::SwitchOnDisabled);
  EXPECT_EQ(decode_state(0x0218), State::Fault);
  EXPECT_EQ(decode_state(0x0001), State::Unknown);
  EXPECT_EQ(supported_bit(kModeCsp), 0x80u);
  EXPECT_EQ(supported_bit(kModeCst), 0x200u);
}
