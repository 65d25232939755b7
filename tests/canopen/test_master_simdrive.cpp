// The master against the simulated CiA 402 drives of the sim layer (four nodes, per-axis
// inertia plant, lock-step: the motion advances one cycle per SYNC) on the loopback bus,
// with a simulated clock: boot to operation enabled in CSP and CST, setpoints streamed,
// feedback in SI.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <optional>

#include "delta/canopen/master.hpp"
#include "delta/io/loopback.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/plant.hpp"

using namespace delta::canopen;
namespace sd = delta::sim::drives;

namespace {
constexpr std::uint64_t kMs = 1'000'000;
constexpr std::int64_t kCycle = 4 * static_cast<std::int64_t>(kMs);

struct SimRig {
  delta::io::LoopbackBus bus{2, 1024};
  std::array<sd::InertiaAxis, 4> axes{};
  std::unique_ptr<sd::InertiaPlant> plant;
  std::array<sd::DriveParams, 4> params{};
  std::unique_ptr<sd::DriveSet> set;
  std::unique_ptr<Master> m = std::make_unique<Master>();
  FrameSink sink;
  std::uint64_t t = 0;

  explicit SimRig(std::int8_t mode, std::optional<PdoPreset> preset = std::nullopt) {
    for (auto& a : axes) a.inertia = 0.05;
    plant = std::make_unique<sd::InertiaPlant>(axes.data(), axes.size());
    MasterConfig c;
    c.cycle_period_ns = kCycle;
    c.heartbeat_period_ms = 50;
    c.sdo_timeout_ns = 50 * static_cast<std::int64_t>(kMs);
    c.drive_count = 4;
    for (std::size_t i = 0; i < 4; ++i) {
      params[i].node_id = static_cast<std::uint8_t>(i + 1);
      params[i].cycle_period_s = 1e-9 * static_cast<double>(kCycle);
      c.drives[i] = default_drive_config(params[i].node_id, mode);
      c.drives[i].producer_heartbeat_ms = 20;
      c.drives[i].scaling.gear_ratio = params[i].gear_ratio;
      c.drives[i].scaling.counts_per_rev = params[i].counts_per_rev;
      c.drives[i].scaling.direction = params[i].direction;
      c.drives[i].scaling.torque_limit_Nm = 20.0;
      // rated torque: read from the drive's 0x6076
      if (preset) c.drives[i].set_pdo_layout(pdo_preset_layout(*preset, false, kCycle));
    }
    set = std::make_unique<sd::DriveSet>(bus.port(1), *plant, params.data(), 4, sd::Advance::LockStep);
    EXPECT_TRUE(m->configure(c)) << m->error_text();
    set->start(0);
  }
  void step() {
    t += kMs;
    set->poll(static_cast<std::int64_t>(t));
    CanFrame buf[64];
    auto& mp = bus.port(0);
    for (std::size_t n; (n = mp.receive(buf, 64)) > 0;)
      for (std::size_t k = 0; k < n; ++k) m->on_frame(buf[k], t);
    sink.clear();
    m->poll(t, sink);
    for (const CanFrame& f : sink) mp.send(f);
  }
  template <typename P>
  bool run_until(P p, int max_ms) {
    for (int k = 0; k < max_ms && !p(); ++k) step();
    return p();
  }
  std::string err(std::size_t i) const {
    char b[256];
    format_drive_error(m->status(i).node, m->status(i).error, b, sizeof b);
    return b;
  }
};
}  // namespace

TEST(MasterWithSimDrives, CspBootEnableAndTrack) {
  SimRig r(cia402::kModeCsp);
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 3000)) << r.err(0) << " / " << r.err(3);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.m->status(i).identity.vendor, r.params[i].vendor_id);
    EXPECT_DOUBLE_EQ(r.m->status(i).rated_torque_mNm, static_cast<double>(r.params[i].rated_torque_mNm));
  }
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 500))
      << cia402::state_name(r.m->status(0).state) << " " << r.err(0);
  // A slow ramp: 0.2 rad in 1 s; the drives' own loops follow it.
  const double rate = 0.2;  // rad/s
  const std::uint64_t t0 = r.t;
  for (int k = 0; k < 1200; ++k) {
    const double s = 1e-9 * static_cast<double>(r.t - t0);
    const double q = std::min(rate * s, 0.2);
    for (std::size_t i = 0; i < 4; ++i)
      r.m->set_setpoint(i, JointSetpoint{q + 0.05 * static_cast<double>(i), s < 1.0 ? rate : 0.0, 0.0});
    r.step();
  }
  for (std::size_t i = 0; i < 4; ++i) {
    const JointFeedback fb = r.m->feedback(i);
    EXPECT_EQ(fb.state, cia402::State::OperationEnabled) << i;
    EXPECT_NEAR(fb.q_rad, 0.2 + 0.05 * static_cast<double>(i), 2e-3) << i;
    EXPECT_NEAR(r.plant->joint(i).q, fb.q_rad, 1e-4) << i;  // the master's SI equals the plant's
    EXPECT_EQ(r.m->status(i).error.kind, DriveErrorKind::None) << r.err(i);
  }
}

TEST(MasterWithSimDrives, CstTorqueReachesThePlant) {
  SimRig r(cia402::kModeCst);
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 3000)) << r.err(0);
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 500)) << r.err(0);
  for (int k = 0; k < 40; ++k) {
    for (std::size_t i = 0; i < 4; ++i) r.m->set_setpoint(i, JointSetpoint{0.0, 0.0, 1.0 + static_cast<double>(i)});
    r.step();
  }
  for (std::size_t i = 0; i < 4; ++i) {
    // Per mille quantisation: 3.2 N m rated / 1000 * gear 10 = 0.032 N m per step at the joint.
    EXPECT_NEAR(r.plant->applied_torque(i), 1.0 + static_cast<double>(i), 0.016 + 1e-12) << i;
    EXPECT_NEAR(r.m->feedback(i).tau_Nm, 1.0 + static_cast<double>(i), 0.016 + 1e-12) << i;
  }
}

TEST(MasterWithSimDrives, TheEightBytePresetsConfigureAndTrack) {
  // The drives take the mapping the master writes under CiA 301's rules (PDO invalid,
  // count 0, entries, count, valid) and run on it: the event-driven controlword of
  // csp_velocity8 included.
  for (const PdoPreset p : {PdoPreset::CspTorque8, PdoPreset::CspVelocity8}) {
    SCOPED_TRACE(pdo_preset_name(p));
    SimRig r(cia402::kModeCsp, p);
    ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 3000)) << r.err(0);
    const auto& od = r.set->drive(0).objects();
    EXPECT_EQ(od.rpdo_map_count[0], p == PdoPreset::CspTorque8 ? 3u : 2u);
    EXPECT_EQ(od.rpdo_map[0][0], 0x607A0020u);
    EXPECT_EQ(od.tpdo_map[0][2], 0x60770010u);
    EXPECT_EQ(od.rpdo_type[1], p == PdoPreset::CspVelocity8 ? 255u : 1u);
    ASSERT_TRUE(r.m->enable_all(r.t));
    ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 500)) << r.err(0);
    const std::uint64_t t0 = r.t;
    for (int k = 0; k < 1200; ++k) {
      const double s = 1e-9 * static_cast<double>(r.t - t0);
      const double q = std::min(0.2 * s, 0.2);
      for (std::size_t i = 0; i < 4; ++i)
        r.m->set_setpoint(i, JointSetpoint{q + 0.05 * static_cast<double>(i), s < 1.0 ? 0.2 : 0.0, 0.0});
      r.step();
    }
    for (std::size_t i = 0; i < 4; ++i) {
      const JointFeedback fb = r.m->feedback(i);
      EXPECT_EQ(fb.state, cia402::State::OperationEnabled) << i;
      EXPECT_NEAR(fb.q_rad, 0.2 + 0.05 * static_cast<double>(i), 2e-3) << i;
      EXPECT_TRUE(fb.velocity_estimated);
      EXPECT_NEAR(fb.qd_rad_s, r.plant->joint(i).qd, 1e-3) << i;  // at rest: the estimate is the plant's speed
      EXPECT_NEAR(fb.tau_Nm, r.set->drive(i).motor_torque_Nm() * 10.0, 0.05) << i;  // 0x6077 mapped in both
      EXPECT_EQ(r.m->status(i).error.kind, DriveErrorKind::None) << r.err(i);
      EXPECT_EQ(r.set->drive(i).counters().rpdo_length_errors, 0u);
    }
    r.m->quick_stop_all();
    ASSERT_TRUE(r.run_until([&] { return r.m->status(0).state != cia402::State::OperationEnabled; }, 100));
  }
}

TEST(MasterWithSimDrives, BootReadsTheDeviceStringsAndWritesLongValuesSegmented) {
  SimRig r(cia402::kModeCsp);
  MasterConfig c = r.m->config();
  const std::string name = "crank one, left side";  // 20 bytes: a segmented download
  for (std::size_t i = 0; i < 4; ++i)
    ASSERT_TRUE(c.drives[i].add_write(
        SdoWrite::bytes(0x2010, 0, reinterpret_cast<const std::uint8_t*>(name.data()), name.size())));
  r.params[3].device_strings = false;  // node 4 lacks 0x1008..0x100A: not an error
  r.set = std::make_unique<sd::DriveSet>(r.bus.port(1), *r.plant, r.params.data(), 4, sd::Advance::LockStep);
  ASSERT_TRUE(r.m->configure(c)) << r.m->error_text();
  r.set->start(static_cast<std::int64_t>(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 3000)) << r.err(0) << " / " << r.err(3);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_STREQ(r.m->status(i).device_name.data(), "delta-ct simulated CiA 402 servo drive");
    EXPECT_STREQ(r.m->status(i).hardware_version.data(), "sim hardware 1");
    EXPECT_STREQ(r.m->status(i).software_version.data(), "delta-ct sim drive 1.0");
  }
  EXPECT_STREQ(r.m->status(3).device_name.data(), "");
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& od = r.set->drive(i).objects();
    EXPECT_EQ(std::string(od.axis_name.data(), od.axis_name_len), name) << i;
    EXPECT_EQ(od.abort_connection, 3);
    EXPECT_EQ(od.cycle_period_us, 4000u);
    EXPECT_EQ(r.m->status(i).device_type, 0x00020192u);
  }
}
