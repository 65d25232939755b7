// Loopback bus: broadcast semantics, ordering, full queues, filters, error frames, threads.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <thread>
#include <vector>

#include "delta/io/can_error.hpp"
#include "delta/io/loopback.hpp"

using delta::canopen::CanFrame;
using namespace delta::io;

namespace {

CanFrame make(std::uint32_t id, std::uint8_t len, std::uint8_t first = 0, std::uint8_t flags = 0) {
  CanFrame f;
  f.id = id;
  f.len = len;
  f.flags = flags;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(first + i);
  return f;
}

std::vector<CanFrame> drain(Transport& t) {
  std::vector<CanFrame> v;
  std::array<CanFrame, 16> buf;
  for (;;) {
    const std::size_t n = t.receive(buf.data(), buf.size());
    if (n == 0) break;
    v.insert(v.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  }
  return v;
}

}  // namespace

TEST(Loopback, FrameReachesEveryOtherPortButNotTheSender) {
  LoopbackBus bus(3);
  const CanFrame f = make(0x181, 8, 10);
  ASSERT_EQ(bus.port(0).send(f), SendResult::Ok);
  EXPECT_TRUE(drain(bus.port(0)).empty());
  for (std::size_t p : {1u, 2u}) {
    const auto got = drain(bus.port(p));
    ASSERT_EQ(got.size(), 1u) << "port " << p;
    EXPECT_EQ(got[0].id, 0x181u);
    EXPECT_EQ(got[0].len, 8);
    EXPECT_EQ(got[0].flags, 0);
    for (int i = 0; i < 8; ++i) EXPECT_EQ(got[0].data[static_cast<std::size_t>(i)], 10 + i);
    EXPECT_GT(got[0].timestamp_ns, 0u);
    EXPECT_EQ(bus.port(p).stats().rx_frames, 1u);
  }
  EXPECT_EQ(bus.port(0).stats().tx_frames, 1u);
}

TEST(Loopback, FdFramesKeepLengthFlagsAndPayload) {
  LoopbackBus bus(2);
  const CanFrame f = make(0x201, 64, 1, CanFrame::kFd | CanFrame::kBrs);
  ASSERT_EQ(bus.port(1).send(f), SendResult::Ok);
  const auto got = drain(bus.port(0));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].fd());
  EXPECT_EQ(got[0].flags, CanFrame::kFd | CanFrame::kBrs);
  EXPECT_EQ(got[0].len, 64);
  EXPECT_EQ(got[0].data[63], 64);
}

TEST(Loopback, InterleavedSendersArriveInSendOrder) {
  LoopbackBus bus(4);
  // Ports 0, 1, 2 take turns in an irregular pattern; port 3 must see the global order.
  const std::size_t pattern[] = {0, 1, 1, 2, 0, 2, 2, 1, 0, 0, 1, 2};
  std::uint8_t k = 0;
  for (std::size_t p : pattern) {
    ASSERT_EQ(bus.port(p).send(make(0x100 + static_cast<std::uint32_t>(p), 1, k++)), SendResult::Ok);
  }
  const auto got = drain(bus.port(3));
  ASSERT_EQ(got.size(), std::size(pattern));
  std::uint64_t last_ts = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].data[0], i) << "frame " << i;
    EXPECT_EQ(got[i].id, 0x100 + pattern[i]);
    EXPECT_GE(got[i].timestamp_ns, last_ts);
    last_ts = got[i].timestamp_ns;
  }
  // Port 0 sees everything but its own frames, still in order.
  const auto got0 = drain(bus.port(0));
  ASSERT_EQ(got0.size(), 8u);
  for (std::size_t i = 1; i < got0.size(); ++i) EXPECT_GT(got0[i].data[0], got0[i - 1].data[0]);
}

TEST(Loopback, ReceiveTakesAtMostMax) {
  LoopbackBus bus(2);
  for (std::uint8_t i = 0; i < 5; ++i) ASSERT_EQ(bus.port(0).send(make(0x10, 1, i)), SendResult::Ok);
  std::array<CanFrame, 8> buf;
  EXPECT_EQ(bus.port(1).receive(buf.data(), 2), 2u);
  EXPECT_EQ(buf[0].data[0], 0);
  EXPECT_EQ(buf[1].data[0], 1);
  EXPECT_EQ(bus.port(1).receive(buf.data(), 8), 3u);
  EXPECT_EQ(buf[0].data[0], 2);
  EXPECT_EQ(bus.port(1).receive(buf.data(), 8), 0u);
}

TEST(Loopback, FullQueueIsAllOrNothingAndCounted) {
  LoopbackBus bus(3, 4);
  ASSERT_EQ(bus.queue_capacity(), 4u);
  for (std::uint8_t i = 0; i < 4; ++i) ASSERT_EQ(bus.port(0).send(make(0x20, 1, i)), SendResult::Ok);
  // Port 1 reads, port 2 does not: the ring towards port 2 is full.
  EXPECT_EQ(drain(bus.port(1)).size(), 4u);
  EXPECT_EQ(bus.port(0).send(make(0x20, 1, 99)), SendResult::QueueFull);
  EXPECT_EQ(bus.port(0).stats().tx_dropped, 1u);
  EXPECT_EQ(bus.port(0).stats().tx_frames, 4u);
  EXPECT_TRUE(drain(bus.port(1)).empty()) << "a refused frame must reach nobody";
  // Once port 2 reads, the bus flows again.
  EXPECT_EQ(drain(bus.port(2)).size(), 4u);
  EXPECT_EQ(bus.port(0).send(make(0x20, 1, 5)), SendResult::Ok);
  EXPECT_EQ(drain(bus.port(1)).size(), 1u);
  EXPECT_EQ(drain(bus.port(2)).size(), 1u);
}

TEST(Loopback, DetachedPortNoLongerStallsTheBus) {
  LoopbackBus bus(3, 2);
  bus.port(2).detach();
  for (int i = 0; i < 10; ++i) {
    ASSERT_EQ(bus.port(0).send(make(0x30, 0)), SendResult::Ok) << i;
    ASSERT_EQ(drain(bus.port(1)).size(), 1u);
  }
  EXPECT_TRUE(drain(bus.port(2)).empty());
}

TEST(Loopback, MalformedFramesAreRefused) {
  LoopbackBus bus(2);
  EXPECT_EQ(bus.port(0).send(make(0x800, 0)), SendResult::Error);           // 12-bit id, no kExt
  EXPECT_EQ(bus.port(0).send(make(0x800, 0, 0, CanFrame::kExt)), SendResult::Ok);
  EXPECT_EQ(bus.port(0).send(make(0x20000000, 0, 0, CanFrame::kExt)), SendResult::Error);
  EXPECT_EQ(bus.port(0).send(make(0x100, 9)), SendResult::Error);           // classic > 8 bytes
  EXPECT_EQ(bus.port(0).send(make(0x100, 12, 0, CanFrame::kFd)), SendResult::Ok);
  EXPECT_EQ(bus.port(0).send(make(0x100, 13, 0, CanFrame::kFd)), SendResult::Error);  // no FD DLC
  EXPECT_EQ(bus.port(0).send(make(0x100, 0, 0, CanFrame::kFd | CanFrame::kRtr)), SendResult::Error);
  EXPECT_EQ(bus.port(0).send(make(0x100, 8, 0, CanFrame::kBrs)), SendResult::Error);  // BRS needs FD
  EXPECT_EQ(bus.port(0).stats().tx_errors, 6u);
  EXPECT_EQ(bus.port(0).stats().tx_frames, 2u);
  EXPECT_EQ(drain(bus.port(1)).size(), 2u);
}

TEST(Loopback, FiltersKeepOnlyConfiguredIdentifiers) {
  LoopbackBus bus(2);
  // TPDO1 of any node (0x180 | node, node bits free) and exactly the heartbeat of node 3.
  const CanFilter flt[] = {CanFilter::masked(0x180, 0x780), CanFilter::exact(0x703)};
  ASSERT_TRUE(bus.port(1).set_filters(flt));
  const std::uint32_t ids[] = {0x181, 0x1FF, 0x281, 0x703, 0x704, 0x080, 0x185};
  for (std::uint32_t id : ids) ASSERT_EQ(bus.port(0).send(make(id, 0)), SendResult::Ok);
  // Extended frame with the same low bits and a remote frame: refused (the masks include
  // the EFF and RTR flags).
  ASSERT_EQ(bus.port(0).send(make(0x181, 0, 0, CanFrame::kExt)), SendResult::Ok);
  ASSERT_EQ(bus.port(0).send(make(0x181, 0, 0, CanFrame::kRtr)), SendResult::Ok);
  const auto got = drain(bus.port(1));
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(got[0].id, 0x181u);
  EXPECT_EQ(got[1].id, 0x1FFu);
  EXPECT_EQ(got[2].id, 0x703u);
  EXPECT_EQ(got[3].id, 0x185u);
  EXPECT_EQ(bus.port(1).stats().rx_filtered, 5u);
  EXPECT_EQ(bus.port(1).stats().rx_frames, 4u);
}

TEST(Loopback, InvertedAndEmptyFilters) {
  LoopbackBus bus(3);
  const CanFilter not_sync[] = {{0x080, kSffMask, true}};
  ASSERT_TRUE(bus.port(1).set_filters(not_sync));
  ASSERT_TRUE(bus.port(2).set_filters(std::span<const CanFilter>{}));
  ASSERT_EQ(bus.port(0).send(make(0x080, 0)), SendResult::Ok);
  ASSERT_EQ(bus.port(0).send(make(0x081, 0)), SendResult::Ok);
  const auto got = drain(bus.port(1));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 0x081u);
  EXPECT_TRUE(drain(bus.port(2)).empty());
  EXPECT_EQ(bus.port(2).stats().rx_filtered, 2u);
}

TEST(Loopback, TooManyFiltersRefusedAndListKept) {
  LoopbackBus bus(2);
  std::vector<CanFilter> many(FilterSet::kMax + 1, CanFilter::exact(0x1));
  EXPECT_FALSE(bus.port(1).set_filters(many));
  ASSERT_EQ(bus.port(0).send(make(0x222, 0)), SendResult::Ok);
  EXPECT_EQ(drain(bus.port(1)).size(), 1u) << "the default accept-all list must remain";
}

TEST(CanFilter, MatchesKernelFormula) {
  // (id & mask) == (filter.id & mask), flags included; a mask without the EFF bit matches
  // standard and extended frames alike.
  const CanFilter loose{0x123, kSffMask, false};
  EXPECT_TRUE(matches(loose, 0x123));
  EXPECT_TRUE(matches(loose, 0x123 | kEffFlag));
  EXPECT_TRUE(matches(loose, 0x1F123 | kEffFlag));
  EXPECT_FALSE(matches(loose, 0x124));
  const CanFilter strict = CanFilter::exact(0x123);
  EXPECT_TRUE(matches(strict, 0x123));
  EXPECT_FALSE(matches(strict, 0x123 | kEffFlag));
  EXPECT_FALSE(matches(strict, 0x123 | kRtrFlag));
  const CanFilter ext{0x18FF0001 | kEffFlag, kEffMask | kEffFlag, false};
  EXPECT_TRUE(matches(ext, 0x18FF0001 | kEffFlag));
  EXPECT_FALSE(matches(ext, 0x18FF0002 | kEffFlag));
  EXPECT_EQ(kernel_can_id(make(0x7FF, 0, 0, CanFrame::kRtr)), 0x7FFu | kRtrFlag);
  EXPECT_EQ(kernel_can_id(make(0x1ABCDEF, 0, 0, CanFrame::kExt)), 0x1ABCDEFu | kEffFlag);
}

TEST(Loopback, ErrorFramesAreDeliveredDecodedAndMaskable) {
  LoopbackBus bus(3);
  bus.port(2).set_error_mask(0);
  CanFrame e = make(can_err::kBusOff, 8, 0, CanFrame::kErr);
  e.data.fill(0);
  ASSERT_EQ(bus.port(0).send(e), SendResult::Ok);
  CanFrame p = make(can_err::kCrtl, 8, 0, CanFrame::kErr);
  p.data.fill(0);
  p.data[1] = can_err::kCrtlTxPassive;
  ASSERT_EQ(bus.port(0).send(p), SendResult::Ok);
  const CanFilter only_one[] = {CanFilter::exact(0x001)};
  ASSERT_TRUE(bus.port(1).set_filters(only_one));  // id filters do not apply to error frames
  const auto got = drain(bus.port(1));
  ASSERT_EQ(got.size(), 2u);
  EXPECT_TRUE(got[0].error());
  EXPECT_EQ(bus.port(1).stats().error_frames, 2u);
  EXPECT_EQ(bus.port(1).stats().bus_off, 1u);
  EXPECT_EQ(bus.port(1).stats().error_passive, 1u);
  EXPECT_TRUE(drain(bus.port(2)).empty());
  EXPECT_EQ(bus.port(2).stats().error_frames, 0u);
}

TEST(Loopback, WaitReadableTimesOutAndWakes) {
  LoopbackBus bus(2);
  EXPECT_FALSE(bus.port(1).wait_readable(1000000));  // 1 ms, nothing sent
  EXPECT_FALSE(bus.port(1).wait_readable(0));
  std::thread t([&] { bus.port(0).send(make(0x55, 0)); });
  EXPECT_TRUE(bus.port(1).wait_readable(-1));
  t.join();
  EXPECT_EQ(drain(bus.port(1)).size(), 1u);
}

TEST(Loopback, ThreadPerPortKeepsPerSenderOrderWithoutLoss) {
  constexpr std::size_t kPorts = 3;
  constexpr std::uint32_t kFrames = 5000;  // per port
  LoopbackBus bus(kPorts, 64);
  std::atomic<int> failures{0};
  std::atomic<std::size_t> done_sending{0};
  std::vector<std::thread> threads;
  std::array<std::uint64_t, kPorts> full{};
  for (std::size_t p = 0; p < kPorts; ++p) {
    threads.emplace_back([&, p] {
      Transport& t = bus.port(p);
      std::array<std::uint32_t, kPorts> next{};  // next expected counter per sender
      std::uint32_t sent = 0;
      std::array<CanFrame, 32> buf;
      std::size_t received = 0;
      const std::size_t expected = (kPorts - 1) * kFrames;
      while (sent < kFrames || received < expected) {
        if (sent < kFrames) {
          CanFrame f = make(static_cast<std::uint32_t>(0x100 + p), 4);
          delta::canopen::put_u32(f.data.data(), sent);
          const SendResult r = t.send(f);
          if (r == SendResult::Ok) {
            ++sent;
            if (sent == kFrames) done_sending.fetch_add(1);
          } else if (r == SendResult::QueueFull) {
            ++full[p];
          } else {
            failures.fetch_add(1);
            return;
          }
        }
        const std::size_t n = t.receive(buf.data(), buf.size());
        for (std::size_t i = 0; i < n; ++i) {
          const std::size_t from = buf[i].id - 0x100;
          if (from >= kPorts || from == p || delta::canopen::get_u32(buf[i].data.data()) != next[from]) {
            failures.fetch_add(1);
            return;
          }
          ++next[from];
        }
        received += n;
        if (n == 0) std::this_thread::yield();  // two cores shared by all threads
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(done_sending.load(), kPorts);
  for (std::size_t p = 0; p < kPorts; ++p) {
    EXPECT_EQ(bus.port(p).stats().tx_frames, kFrames);
    EXPECT_EQ(bus.port(p).stats().rx_frames, (kPorts - 1) * kFrames);
    EXPECT_EQ(bus.port(p).stats().tx_dropped, full[p]);
  }
}
