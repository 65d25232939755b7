// Error-frame decoder on crafted frames laid out as <linux/can/error.h> describes.
#include <gtest/gtest.h>

#include <linux/can.h>
#include <linux/can/error.h>

#include <string>

#include "delta/io/can_error.hpp"

using delta::canopen::CanFrame;
using namespace delta::io;

namespace {
CanFrame err(std::uint32_t classes) {
  CanFrame f;
  f.id = classes;
  f.len = CAN_ERR_DLC;
  f.flags = CanFrame::kErr;
  return f;
}
std::string text(const CanErrorInfo& i) {
  char buf[256];
  describe(i, buf, sizeof buf);
  return buf;
}
}  // namespace

TEST(CanError, ConstantsAreTheKernels) {
  EXPECT_EQ(can_err::kTxTimeout, CAN_ERR_TX_TIMEOUT);
  EXPECT_EQ(can_err::kLostArb, CAN_ERR_LOSTARB);
  EXPECT_EQ(can_err::kCrtl, CAN_ERR_CRTL);
  EXPECT_EQ(can_err::kProt, CAN_ERR_PROT);
  EXPECT_EQ(can_err::kTrx, CAN_ERR_TRX);
  EXPECT_EQ(can_err::kAck, CAN_ERR_ACK);
  EXPECT_EQ(can_err::kBusOff, CAN_ERR_BUSOFF);
  EXPECT_EQ(can_err::kBusError, CAN_ERR_BUSERROR);
  EXPECT_EQ(can_err::kRestarted, CAN_ERR_RESTARTED);
  EXPECT_EQ(can_err::kCnt, CAN_ERR_CNT);
  EXPECT_EQ(can_err::kCrtlRxPassive, CAN_ERR_CRTL_RX_PASSIVE);
  EXPECT_EQ(can_err::kCrtlTxPassive, CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_EQ(can_err::kCrtlRxWarning, CAN_ERR_CRTL_RX_WARNING);
  EXPECT_EQ(can_err::kCrtlTxWarning, CAN_ERR_CRTL_TX_WARNING);
  EXPECT_EQ(can_err::kCrtlActive, CAN_ERR_CRTL_ACTIVE);
  EXPECT_EQ(can_err::kCrtlRxOverflow, CAN_ERR_CRTL_RX_OVERFLOW);
  EXPECT_EQ(can_err::kProtStuff, CAN_ERR_PROT_STUFF);
  EXPECT_EQ(can_err::kClassMask, CAN_ERR_MASK);
}

TEST(CanError, NonErrorFrameIsRejected) {
  CanFrame f;
  f.id = CAN_ERR_BUSOFF;
  CanErrorInfo i;
  i.state = BusState::BusOff;
  EXPECT_FALSE(decode_error_frame(f, i));
  EXPECT_EQ(i.state, BusState::Unknown);
}

TEST(CanError, BusOff) {
  CanErrorInfo i;
  ASSERT_TRUE(decode_error_frame(err(CAN_ERR_BUSOFF), i));
  EXPECT_EQ(i.state, BusState::BusOff);
  TransportStats s;
  count_error(i, s);
  EXPECT_EQ(s.error_frames, 1u);
  EXPECT_EQ(s.bus_off, 1u);
  EXPECT_EQ(s.error_passive, 0u);
  EXPECT_NE(text(i).find("bus-off"), std::string::npos);
}

TEST(CanError, ControllerStatesWithCounters) {
  struct Case {
    std::uint8_t status;
    BusState state;
  } cases[] = {
      {CAN_ERR_CRTL_TX_PASSIVE, BusState::ErrorPassive}, {CAN_ERR_CRTL_RX_PASSIVE, BusState::ErrorPassive},
      {CAN_ERR_CRTL_TX_WARNING, BusState::ErrorWarning}, {CAN_ERR_CRTL_RX_WARNING, BusState::ErrorWarning},
      {CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_PASSIVE, BusState::ErrorPassive},
      {CAN_ERR_CRTL_ACTIVE, BusState::ErrorActive},      {CAN_ERR_CRTL_UNSPEC, BusState::Unknown},
  };
  for (const Case& c : cases) {
    CanFrame f = err(CAN_ERR_CRTL | CAN_ERR_CNT);
    f.data[1] = c.status;
    f.data[6] = 130;
    f.data[7] = 7;
    CanErrorInfo i;
    ASSERT_TRUE(decode_error_frame(f, i));
    EXPECT_EQ(i.state, c.state) << "status 0x" << std::hex << int(c.status);
    EXPECT_TRUE(i.counters_valid);
    EXPECT_EQ(i.tx_error_count, 130);
    EXPECT_EQ(i.rx_error_count, 7);
    EXPECT_NE(text(i).find("tec 130 rec 7"), std::string::npos) << text(i);
  }
}

TEST(CanError, PassiveAndWarningAreCountedSeparately) {
  TransportStats s;
  CanErrorInfo i;
  CanFrame f = err(CAN_ERR_CRTL);
  f.data[1] = CAN_ERR_CRTL_TX_WARNING;
  decode_error_frame(f, i);
  count_error(i, s);
  f.data[1] = CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_RX_OVERFLOW;
  decode_error_frame(f, i);
  EXPECT_TRUE(i.rx_overflow);
  count_error(i, s);
  EXPECT_EQ(s.error_frames, 2u);
  EXPECT_EQ(s.error_warning, 1u);
  EXPECT_EQ(s.error_passive, 1u);
  EXPECT_EQ(s.rx_overflow, 1u);
  EXPECT_EQ(s.bus_off, 0u);
}

TEST(CanError, BusOffWinsOverControllerState) {
  CanFrame f = err(CAN_ERR_BUSOFF | CAN_ERR_CRTL);
  f.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  CanErrorInfo i;
  decode_error_frame(f, i);
  EXPECT_EQ(i.state, BusState::BusOff);
}

TEST(CanError, RestartedMeansActiveAgain) {
  CanErrorInfo i;
  decode_error_frame(err(CAN_ERR_RESTARTED), i);
  EXPECT_TRUE(i.restarted);
  EXPECT_EQ(i.state, BusState::ErrorActive);
  TransportStats s;
  count_error(i, s);
  EXPECT_EQ(s.restarted, 1u);
}

TEST(CanError, ProtocolLostArbitrationAckTransceiver) {
  CanFrame f = err(CAN_ERR_PROT | CAN_ERR_LOSTARB | CAN_ERR_ACK | CAN_ERR_TRX | CAN_ERR_BUSERROR | CAN_ERR_TX_TIMEOUT);
  f.data[0] = 5;
  f.data[2] = CAN_ERR_PROT_STUFF | CAN_ERR_PROT_TX;
  f.data[3] = CAN_ERR_PROT_LOC_ACK;
  f.data[4] = CAN_ERR_TRX_CANH_NO_WIRE;
  CanErrorInfo i;
  ASSERT_TRUE(decode_error_frame(f, i));
  EXPECT_TRUE(i.lost_arbitration);
  EXPECT_EQ(i.lost_arbitration_bit, 5);
  EXPECT_TRUE(i.protocol);
  EXPECT_EQ(i.protocol_type, CAN_ERR_PROT_STUFF | CAN_ERR_PROT_TX);
  EXPECT_EQ(i.protocol_location, CAN_ERR_PROT_LOC_ACK);
  EXPECT_EQ(i.transceiver, CAN_ERR_TRX_CANH_NO_WIRE);
  EXPECT_TRUE(i.no_ack);
  EXPECT_TRUE(i.bus_error);
  EXPECT_TRUE(i.tx_timeout);
  EXPECT_FALSE(i.counters_valid);
  EXPECT_EQ(i.state, BusState::Unknown);
  const std::string t = text(i);
  EXPECT_NE(t.find("lost arbitration at bit 5"), std::string::npos) << t;
  EXPECT_NE(t.find("(stuff)"), std::string::npos) << t;
  EXPECT_NE(t.find("no ACK"), std::string::npos) << t;
}

TEST(CanError, ShortFrameReadsMissingBytesAsZero) {
  CanFrame f = err(CAN_ERR_CRTL | CAN_ERR_CNT);
  f.len = 2;
  f.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  f.data[6] = 200;  // beyond len: ignored
  CanErrorInfo i;
  decode_error_frame(f, i);
  EXPECT_EQ(i.state, BusState::ErrorPassive);
  EXPECT_EQ(i.tx_error_count, 0);
}

TEST(CanError, DescribeTruncatesSafely) {
  CanErrorInfo i;
  decode_error_frame(err(CAN_ERR_BUSOFF | CAN_ERR_ACK), i);
  char small[12];
  const std::size_t n = describe(i, small, sizeof small);
  EXPECT_EQ(n, sizeof small - 1);
  EXPECT_EQ(small[sizeof small - 1], '\0');
  EXPECT_EQ(describe(i, small, 0), 0u);
}
