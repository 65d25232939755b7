// The simulated drive's bus units against the master's unit scaling (canopen/scaling.hpp):
// the same configuration must give the same counts, counts/s and per mille. Also the
// drive set on its own real-time thread.
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "delta/canopen/scaling.hpp"
#include "sim_bench.hpp"

using namespace simtest;

TEST(SimScaling, AgreesWithTheMastersScaler) {
  for (int direction : {1, -1}) {
    co::DriveScaling ms;
    ms.gear_ratio = 12.5;
    ms.counts_per_rev = 65536;
    ms.direction = direction;
    ms.zero_offset_rad = 0.1;
    ms.rated_torque_mNm = 2400;
    const co::Scaler scaler(ms);

    auto p = default_drive(1);
    p.gear_ratio = ms.gear_ratio;
    p.counts_per_rev = ms.counts_per_rev;
    p.direction = direction;
    // counts at q = 0: the master's zero offset is the joint angle at 0 counts
    p.zero_offset_counts = static_cast<std::int32_t>(
        std::llround(-direction * ms.zero_offset_rad * ms.gear_ratio * ms.counts_per_rev / (2 * std::numbers::pi)));
    p.rated_torque_mNm = 2400;
    sd::InertiaAxis ax;
    ax.q0 = 0.3;
    ax.qd0 = -0.7;
    Bench b({p}, sd::Advance::LockStep, {ax});
    b.map_standard(1);
    ASSERT_EQ(b.write(1, c4::kModesOfOperation, 0, 10, 1), 0u);
    b.nmt(co::NmtCommand::Start);
    auto f = b.sync();
    ASSERT_NE(Bench::find(f, 0x181), nullptr);
    const std::int32_t counts = co::get_i32(&Bench::find(f, 0x181)->data[2]);
    EXPECT_NEAR(counts, scaler.position_to_counts(0.3).value, 1);
    EXPECT_NEAR(scaler.counts_to_position(counts), 0.3, 2.0 * 2 * std::numbers::pi / (12.5 * 65536));
    const std::int32_t vel = co::get_i32(&Bench::find(f, 0x281)->data[0]);
    EXPECT_NEAR(vel, scaler.velocity_to_device(-0.7).value, 1);

    // 7.5 N m at the joint, as the master scales it, reaches the plant as 7.5 N m
    // (within the per mille quantisation: 1 per mille of 2.4 N m motor = 0.03 N m joint).
    const auto pm = scaler.torque_to_permille(7.5);
    ASSERT_FALSE(pm.saturated);
    for (std::uint16_t cw : {c4::kCwShutdown, c4::kCwSwitchOn, c4::kCwEnableOperation}) {
      b.exchange({Bench::rpdo1(1, cw, 0), Bench::rpdo2(1, 0, 0, pm.value)});
      b.sync();
    }
    b.sync();
    EXPECT_NEAR(b.plant.applied_torque(0), 7.5, 0.5 * 2.4e-3 * 12.5 + 1e-12);
    f = b.sync();
    EXPECT_NEAR(scaler.permille_to_torque(co::get_i16(&Bench::find(f, 0x281)->data[4])), 7.5,
                0.5 * 2.4e-3 * 12.5 + 1e-12);
  }
}

TEST(SimRealTime, DriveSetThreadAnswersAndMoves) {
  auto p = default_drive(1);
  delta::io::LoopbackBus bus(2, 1024);
  const sd::InertiaAxis ax{};
  sd::InertiaPlant plant(&ax, 1);
  sd::DriveSet set(bus.port(1), plant, &p, 1, sd::Advance::RealTime);
  auto& m = bus.port(0);
  std::vector<CanFrame> got;
  auto wait_for = [&](std::uint32_t id) {
    CanFrame buf[16];
    for (int i = 0; i < 5000; ++i) {
      if (!m.wait_readable(1'000'000)) continue;
      const std::size_t n = m.receive(buf, 16);
      for (std::size_t k = 0; k < n; ++k) {
        got.push_back(buf[k]);
        if (buf[k].id == id) return true;
      }
    }
    return false;
  };
  {
    sd::DriveSetThread th(set);
    ASSERT_TRUE(wait_for(0x701));  // boot-up
    // CST, 200 per mille, through SDO (acts at once) and SYNC-free: the motion runs on the clock.
    for (auto [idx, sub, v, size] : {std::tuple{0x6060, 0, 10u, 1}, std::tuple{0x6071, 0, 200u, 2},
                                     std::tuple{0x6040, 0, 6u, 2}, std::tuple{0x6040, 0, 15u, 2}}) {
      m.send(co::make_sdo_download(1, static_cast<std::uint16_t>(idx), static_cast<std::uint8_t>(sub), v,
                                   static_cast<std::uint8_t>(size)));
      ASSERT_TRUE(wait_for(0x581));
    }
    m.send(co::make_nmt(co::NmtCommand::Start, 1));
    for (int k = 0; k < 20; ++k) {
      m.send(co::make_sync());
      ASSERT_TRUE(wait_for(0x181));
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }  // stopped and joined here
  EXPECT_EQ(set.drive(0).state(), c4::State::OperationEnabled);
  EXPECT_GT(set.substeps(), 0u);
  EXPECT_GT(plant.joint(0).qd, 0.0);  // 0.2 * 3.2 N m * 10 / 0.05 kg m^2 = 128 rad/s^2
  EXPECT_DOUBLE_EQ(plant.applied_torque(0), 6.4);
}
