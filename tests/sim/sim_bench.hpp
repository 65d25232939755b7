#pragma once
// Test bench for the simulated drives: a loopback bus with the master's port (0) and the
// drive set's port (1), a per-axis inertia plant, a simulated communication clock and
// small helpers that speak CANopen through the existing codecs.
#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/io/loopback.hpp"
#include "delta/sim/drives/drive_set.hpp"

namespace simtest {

namespace co = delta::canopen;
namespace c4 = delta::canopen::cia402;
namespace sd = delta::sim::drives;
using co::CanFrame;

inline sd::DriveParams default_drive(std::uint8_t node) {
  sd::DriveParams p;
  p.node_id = node;
  return p;
}

struct Bench {
  explicit Bench(std::vector<sd::DriveParams> params, sd::Advance mode = sd::Advance::LockStep,
                 std::vector<sd::InertiaAxis> axes = {})
      : bus(2, 1024), plant(make_axes(axes, params.size()).data(), params.size()),
        set(bus.port(1), plant, params.data(), params.size(), mode) {
    set.start(now);
    boot = drain();
  }

  static std::vector<sd::InertiaAxis> make_axes(std::vector<sd::InertiaAxis> a, std::size_t n) {
    if (a.empty()) a.assign(n, sd::InertiaAxis{});
    return a;
  }

  /// Everything the drives sent since the last drain.
  std::vector<CanFrame> drain() {
    std::vector<CanFrame> out;
    CanFrame buf[64];
    for (;;) {
      const std::size_t n = master().receive(buf, 64);
      out.insert(out.end(), buf, buf + n);
      if (n < 64) break;
    }
    return out;
  }

  delta::io::LoopbackPort& master() { return bus.port(0); }

  /// Send frames from the master, let the drives handle them, return their answers.
  std::vector<CanFrame> exchange(std::initializer_list<CanFrame> frames) {
    for (const auto& f : frames) EXPECT_EQ(master().send(f), delta::io::SendResult::Ok);
    set.poll(now);
    return drain();
  }

  /// Advance the communication clock by dt (ms), running the timers every millisecond.
  std::vector<CanFrame> wait_ms(int ms) {
    std::vector<CanFrame> all;
    for (int i = 0; i < ms; ++i) {
      now += 1'000'000;
      set.poll(now);
      auto f = drain();
      all.insert(all.end(), f.begin(), f.end());
    }
    return all;
  }

  std::optional<co::SdoMsg> sdo(const CanFrame& req) {
    const auto node = static_cast<std::uint8_t>(req.id - co::kSdoRxBase);
    for (const auto& f : exchange({req})) {
      if (f.id == co::kSdoTxBase + node) return co::parse_sdo(f, false);
    }
    return std::nullopt;
  }
  /// Returns 0 on success, else the abort code (0xFFFFFFFF: no answer).
  std::uint32_t write(std::uint8_t node, std::uint16_t idx, std::uint8_t sub, std::uint32_t v,
                      std::uint8_t size) {
    const auto r = sdo(co::make_sdo_download(node, idx, sub, v, size));
    if (!r) return 0xFFFFFFFFu;
    if (r->kind == co::SdoMsg::Kind::Abort) return r->value;
    EXPECT_EQ(r->kind, co::SdoMsg::Kind::DownloadResponse);
    EXPECT_EQ(r->index, idx);
    EXPECT_EQ(r->subindex, sub);
    return 0;
  }
  /// Reads an object; returns the abort code (0 ok) and the value.
  std::uint32_t read(std::uint8_t node, std::uint16_t idx, std::uint8_t sub, std::uint32_t& v,
                     std::uint8_t* size = nullptr) {
    const auto r = sdo(co::make_sdo_upload(node, idx, sub));
    if (!r) return 0xFFFFFFFFu;
    if (r->kind == co::SdoMsg::Kind::Abort) return r->value;
    EXPECT_EQ(r->kind, co::SdoMsg::Kind::UploadResponse);
    v = r->value;
    if (size) *size = r->size;
    return 0;
  }
  std::uint32_t read(std::uint8_t node, std::uint16_t idx, std::uint8_t sub) {
    std::uint32_t v = 0;
    EXPECT_EQ(read(node, idx, sub, v), 0u) << std::hex << idx << ":" << int(sub);
    return v;
  }

  std::vector<CanFrame> nmt(co::NmtCommand c, std::uint8_t node = 0) {
    return exchange({co::make_nmt(c, node)});
  }
  std::vector<CanFrame> sync() {
    now += 2'000'000;  // one 2 ms cycle of communication time per SYNC
    return exchange({co::make_sync()});
  }

  /// Map a PDO the CiA 301 way: invalidate, count 0, entries, count, validate.
  void map_pdo(std::uint8_t node, bool rx, std::size_t n, std::initializer_list<std::uint32_t> entries,
               std::uint8_t type = 1) {
    const auto comm = static_cast<std::uint16_t>((rx ? 0x1400 : 0x1800) + n);
    const auto map = static_cast<std::uint16_t>((rx ? 0x1600 : 0x1A00) + n);
    const std::uint32_t cob = (rx ? co::kRpdoBase[n] : co::kTpdoBase[n]) + node;
    ASSERT_EQ(write(node, comm, 1, cob | 0x80000000u, 4), 0u);
    ASSERT_EQ(write(node, comm, 2, type, 1), 0u);
    ASSERT_EQ(write(node, map, 0, 0, 1), 0u);
    std::uint8_t k = 1;
    for (auto e : entries) ASSERT_EQ(write(node, map, k++, e, 4), 0u);
    ASSERT_EQ(write(node, map, 0, static_cast<std::uint32_t>(entries.size()), 1), 0u);
    ASSERT_EQ(write(node, comm, 1, cob | (rx ? 0u : 0x40000000u), 4), 0u);
  }

  /// The usual CSP/CST process data: RPDO1 = controlword + target position,
  /// RPDO2 = velocity offset + torque offset + target torque; TPDO1 = statusword +
  /// position actual, TPDO2 = velocity actual + torque actual.
  void map_standard(std::uint8_t node) {
    map_pdo(node, true, 0, {0x60400010, 0x607A0020});
    map_pdo(node, true, 1, {0x60B10020, 0x60B20010, 0x60710010});
    map_pdo(node, false, 0, {0x60410010, 0x60640020});
    map_pdo(node, false, 1, {0x606C0020, 0x60770010});
  }

  static CanFrame rpdo1(std::uint8_t node, std::uint16_t cw, std::int32_t target) {
    CanFrame f;
    f.id = co::kRpdoBase[0] + node;
    f.len = 6;
    co::put_u16(&f.data[0], cw);
    co::put_i32(&f.data[2], target);
    return f;
  }
  static CanFrame rpdo2(std::uint8_t node, std::int32_t v_off, std::int16_t t_off, std::int16_t t_target) {
    CanFrame f;
    f.id = co::kRpdoBase[1] + node;
    f.len = 8;
    co::put_i32(&f.data[0], v_off);
    co::put_i16(&f.data[4], t_off);
    co::put_i16(&f.data[6], t_target);
    return f;
  }

  static const CanFrame* find(const std::vector<CanFrame>& fs, std::uint32_t id) {
    for (const auto& f : fs)
      if (f.id == id) return &f;
    return nullptr;
  }

  std::int64_t now = 1'000'000'000;  // communication clock [ns]
  delta::io::LoopbackBus bus;
  sd::InertiaPlant plant;
  sd::DriveSet set;
  std::vector<CanFrame> boot;
};

}  // namespace simtest
