// Bus-load budget: frame bit counts (classic and FD, worst-case stuffing) and the cycle load.
#include <gtest/gtest.h>

#include <string>

#include "delta/canopen/busload.hpp"

using namespace delta::canopen;

TEST(BusLoad, ClassicFrameBits) {
  // 8 data bytes: 111 bits unstuffed, 135 with worst-case stuffing (floor(97/4) = 24).
  EXPECT_EQ(classic_frame_bits(8, false).nominal, 111u);
  EXPECT_EQ(classic_frame_bits(8, true).nominal, 135u);
  // SYNC, 0 bytes: 47 bits + floor(33/4) = 8 stuff bits.
  EXPECT_EQ(classic_frame_bits(0, false).nominal, 47u);
  EXPECT_EQ(classic_frame_bits(0, true).nominal, 55u);
  // 6 bytes: 95 + floor(81/4) = 20.
  EXPECT_EQ(classic_frame_bits(6, true).nominal, 115u);
  for (unsigned n = 0; n <= 8; ++n) {
    EXPECT_EQ(classic_frame_bits(n, false).nominal, 47u + 8u * n);
    EXPECT_EQ(classic_frame_bits(n, true).data, 0u);
  }
}

TEST(BusLoad, FdFrameBits) {
  // 8 bytes, BRS: nominal 17 + 4 stuff + 13 = 34; data 5 + 64 + (21 - 4) + 4 + 17 + 6 = 113.
  const FrameBits b8 = fd_frame_bits(8, true);
  EXPECT_EQ(b8.nominal, 34u);
  EXPECT_EQ(b8.data, 113u);
  // 64 bytes: CRC 21 with 7 fixed stuff bits; dynamic stuff floor((22 + 512 - 1) / 4) = 133.
  const FrameBits b64 = fd_frame_bits(64, true);
  EXPECT_EQ(b64.nominal, 34u);
  EXPECT_EQ(b64.data, 5u + 512u + (133u - 4u) + 4u + 21u + 7u);
  // Lengths are padded to the FD steps: 10 bytes -> 12.
  EXPECT_EQ(fd_frame_bits(10, true).data, fd_frame_bits(12, true).data);
  EXPECT_GT(fd_frame_bits(17, true).data, fd_frame_bits(16, true).data + 8u * 4u);  // 20 bytes, CRC 21
  // Without BRS everything is at the nominal rate.
  const FrameBits nb = fd_frame_bits(8, false);
  EXPECT_EQ(nb.nominal, 34u + 113u);
  EXPECT_EQ(nb.data, 0u);
  const FrameBits unstuffed = fd_frame_bits(8, true, false);
  EXPECT_EQ(unstuffed.nominal, 30u);
  EXPECT_EQ(unstuffed.data, 5u + 64u + 4u + 17u + 6u);
}

TEST(BusLoad, FrameTime) {
  const BusTiming fd{1'000'000, 5'000'000};
  EXPECT_NEAR(frame_time_s(fd_frame_bits(8, true), fd), 34e-6 + 113.0 / 5e6, 1e-15);
  const BusTiming classic{1'000'000, 0};
  EXPECT_NEAR(frame_time_s(classic_frame_bits(8), classic), 135e-6, 1e-15);
}

TEST(BusLoad, CycleLoadAndCeiling) {
  // SYNC + 4 x 8-byte RPDO + 4 x 8-byte TPDO at 1 Mbit/s: 55 + 8 * 135 = 1135 us.
  CycleTraffic t;
  t.add({0, false, false, 1.0});
  t.add({8, false, false, 8.0});
  const BusTiming b{1'000'000, 0};
  const BusLoad at1k = compute_bus_load(t, b, 1e-3);
  EXPECT_NEAR(at1k.busy_s, 1135e-6, 1e-12);
  EXPECT_NEAR(at1k.load, 1.135, 1e-9);
  EXPECT_DOUBLE_EQ(at1k.frames, 9.0);
  char msg[160];
  EXPECT_FALSE(check_bus_load(at1k, 0.8, msg, sizeof msg));
  EXPECT_EQ(std::string(msg), "bus load 113.5 % (1135.0 us of the 1000.0 us cycle) exceeds the ceiling of 80.0 %");
  const BusLoad at500 = compute_bus_load(t, b, 2e-3);
  EXPECT_NEAR(at500.load, 0.5675, 1e-9);
  EXPECT_TRUE(check_bus_load(at500, 0.8, msg, sizeof msg));
  EXPECT_STREQ(msg, "");
}
