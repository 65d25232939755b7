// SocketCAN transport parts that need no CAN in the kernel: frame conversion both ways
// and the errors of open(). The socket paths themselves run on vcan (tests/vcan).
#include <gtest/gtest.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "delta/io/socketcan.hpp"

using delta::canopen::CanFrame;
using namespace delta::io;

TEST(SocketCanCodec, ClassicStandardFrameBothWays) {
  CanFrame f;
  f.id = 0x201;
  f.len = 6;
  for (std::uint8_t i = 0; i < 6; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  canfd_frame k;
  bool fd = true;
  ASSERT_TRUE(to_kernel(f, k, fd));
  EXPECT_FALSE(fd);
  EXPECT_EQ(k.can_id, 0x201u);
  EXPECT_EQ(k.len, 6);
  EXPECT_EQ(k.flags, 0);
  EXPECT_EQ(k.data[5], 0xA5);
  EXPECT_EQ(k.data[6], 0) << "bytes past len are zero on the wire";
  // The first CAN_MTU bytes are a valid struct can_frame.
  can_frame c;
  std::memcpy(&c, &k, sizeof c);
  EXPECT_EQ(c.len, 6);
  EXPECT_EQ(c.data[0], 0xA0);
  CanFrame back;
  ASSERT_TRUE(from_kernel(k, CAN_MTU, back));
  EXPECT_EQ(back.id, f.id);
  EXPECT_EQ(back.len, f.len);
  EXPECT_EQ(back.flags, 0);
  EXPECT_EQ(back.data, f.data);
}

TEST(SocketCanCodec, ExtendedRemoteAndFd) {
  CanFrame e;
  e.id = 0x18DA10F1;
  e.flags = CanFrame::kExt | CanFrame::kRtr;
  e.len = 8;
  e.data[0] = 0x55;  // a remote frame carries no data
  canfd_frame k;
  bool fd = false;
  ASSERT_TRUE(to_kernel(e, k, fd));
  EXPECT_EQ(k.can_id, 0x18DA10F1u | CAN_EFF_FLAG | CAN_RTR_FLAG);
  EXPECT_EQ(k.data[0], 0);
  CanFrame back;
  ASSERT_TRUE(from_kernel(k, CAN_MTU, back));
  EXPECT_EQ(back.id, 0x18DA10F1u);
  EXPECT_EQ(back.flags, CanFrame::kExt | CanFrame::kRtr);

  CanFrame d;
  d.id = 0x181;
  d.flags = CanFrame::kFd | CanFrame::kBrs;
  d.len = 48;
  for (std::uint8_t i = 0; i < 48; ++i) d.data[i] = i;
  ASSERT_TRUE(to_kernel(d, k, fd));
  EXPECT_TRUE(fd);
  EXPECT_EQ(k.flags & CANFD_BRS, CANFD_BRS);
  EXPECT_EQ(k.len, 48);
  // Received FD frames carry CANFD_FDF in flags on newer kernels; it must not matter.
  k.flags |= CANFD_FDF | CANFD_ESI;
  ASSERT_TRUE(from_kernel(k, CANFD_MTU, back));
  EXPECT_EQ(back.flags, CanFrame::kFd | CanFrame::kBrs);
  EXPECT_EQ(back.len, 48);
  EXPECT_EQ(back.data, d.data);
}

TEST(SocketCanCodec, ErrorFrameFromKernel) {
  canfd_frame k{};
  k.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL | CAN_ERR_CNT;
  k.len = CAN_ERR_DLC;
  k.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  k.data[6] = 128;
  CanFrame f;
  ASSERT_TRUE(from_kernel(k, CAN_MTU, f));
  EXPECT_TRUE(f.error());
  EXPECT_EQ(f.id, CAN_ERR_CRTL | CAN_ERR_CNT);
  CanErrorInfo i;
  ASSERT_TRUE(decode_error_frame(f, i));
  EXPECT_EQ(i.state, BusState::ErrorPassive);
  EXPECT_EQ(i.tx_error_count, 128);
}

TEST(SocketCanCodec, MalformedInputRefused) {
  canfd_frame k{};
  k.can_id = 0x100;
  k.len = 9;  // classic frame cannot hold 9 bytes
  CanFrame f;
  EXPECT_FALSE(from_kernel(k, CAN_MTU, f));
  k.len = 8;
  EXPECT_FALSE(from_kernel(k, 20, f)) << "neither CAN_MTU nor CANFD_MTU";
  k.len = 65;
  EXPECT_FALSE(from_kernel(k, CANFD_MTU, f));

  CanFrame bad;
  bad.id = 0x800;  // needs kExt
  bool fd = false;
  EXPECT_FALSE(to_kernel(bad, k, fd));
  bad.id = 0x100;
  bad.len = 9;
  EXPECT_FALSE(to_kernel(bad, k, fd));
  bad.len = 0;
  bad.flags = CanFrame::kErr;  // error frames are not sent
  EXPECT_FALSE(to_kernel(bad, k, fd));
}

namespace {
// Does this kernel have CAN? (It decides which error open() must report.)
bool kernel_has_can(int& err) {
  const int s = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  err = s < 0 ? errno : 0;
  if (s >= 0) ::close(s);
  return s >= 0;
}
}  // namespace

TEST(SocketCanOpen, ClearErrorForMissingInterfaceOrKernel) {
  SocketCanOptions o;
  o.interface = "nosuchcan7";
  std::string err;
  auto t = SocketCanTransport::open(o, err);
  EXPECT_EQ(t, nullptr);
  int e = 0;
  if (kernel_has_can(e)) {
    EXPECT_NE(err.find("'nosuchcan7' not found"), std::string::npos) << err;
  } else if (e == EAFNOSUPPORT) {
    EXPECT_NE(err.find("kernel has no CAN support"), std::string::npos) << err;
    EXPECT_NE(err.find("errno 97"), std::string::npos) << err;
    EXPECT_NE(err.find("nosuchcan7"), std::string::npos) << err;
  } else {
    EXPECT_FALSE(err.empty());
  }
}

TEST(SocketCanOpen, BadNameAndTooManyFiltersRefusedBeforeAnySocket) {
  SocketCanOptions o;
  o.interface = "a_very_long_interface_name";
  std::string err;
  EXPECT_EQ(SocketCanTransport::open(o, err), nullptr);
  EXPECT_NE(err.find("longer than 15"), std::string::npos) << err;
  o.interface = "";
  EXPECT_EQ(SocketCanTransport::open(o, err), nullptr);
  EXPECT_NE(err.find("empty"), std::string::npos) << err;
  o.interface = "vcan0";
  o.filters.assign(FilterSet::kMax + 1, CanFilter::exact(1));
  EXPECT_EQ(SocketCanTransport::open(o, err), nullptr);
  EXPECT_NE(err.find("33 receive filters"), std::string::npos) << err;
}
