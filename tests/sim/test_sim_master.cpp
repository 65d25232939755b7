// The project's CANopen master (canopen/master.hpp) against four simulated drives on the
// loopback bus, in lock-step: boot, enable, stream CSP set-points, an unsupported mode,
// an injected fault with its EMCY and reset, the master going silent.
#include <cmath>
#include <memory>
#include <numbers>

#include "delta/canopen/master.hpp"
#include "sim_bench.hpp"

using namespace simtest;

namespace {

// 4 ms: four drives with CSP + offsets at 2 ms exceed the master's classic-CAN budget.
constexpr double kT = 0.004;

struct System {
  explicit System(std::vector<sd::DriveParams> params, std::int8_t mode = c4::kModeCsp,
                  std::int8_t mode_of_node3 = 0, bool fd = false)
      : bus(2, 1024), plant(axes(params.size()).data(), params.size()),
        set(bus.port(1), plant, params.data(), params.size(), sd::Advance::LockStep),
        master(std::make_unique<co::Master>()) {
    co::MasterConfig mc;
    mc.cycle_period_ns = static_cast<std::int64_t>(kT * 1e9);
    mc.fd = fd;
    mc.drive_count = params.size();
    for (std::size_t i = 0; i < params.size(); ++i) {
      const std::int8_t m = (i == 2 && mode_of_node3 != 0) ? mode_of_node3 : mode;
      mc.drives[i] = co::default_drive_config(params[i].node_id, m, fd);
      mc.drives[i].scaling.gear_ratio = params[i].gear_ratio;
      mc.drives[i].scaling.counts_per_rev = params[i].counts_per_rev;
      mc.drives[i].scaling.rated_torque_mNm = 0;  // read 0x6076 at boot
    }
    configured = master->configure(mc);
    set.start(now);
  }
  static std::vector<sd::InertiaAxis> axes(std::size_t n) { return std::vector<sd::InertiaAxis>(n); }

  /// 0.5 ms of simulated time: master poll, frames to the drives, answers back.
  co::PollResult step() {
    now += 500'000;
    co::FrameSink out;
    const auto r = master->poll(now, out);
    for (const auto& f : out) EXPECT_EQ(bus.port(0).send(f), delta::io::SendResult::Ok);
    set.poll(now);
    CanFrame buf[64];
    for (std::size_t n; (n = bus.port(0).receive(buf, 64)) > 0;)
      for (std::size_t k = 0; k < n; ++k) {
        if (buf[k].id == 0x080 + 1 || buf[k].id == 0x080 + 2 || buf[k].id == 0x080 + 3 || buf[k].id == 0x080 + 4)
          emcys.push_back(buf[k]);
        master->on_frame(buf[k], now);
      }
    return r;
  }
  template <typename Pred>
  bool run_until(Pred p, int max_steps) {
    for (int i = 0; i < max_steps; ++i) {
      step();
      if (p()) return true;
    }
    return false;
  }

  std::uint64_t now = 1'000'000'000;
  delta::io::LoopbackBus bus;
  sd::InertiaPlant plant;
  sd::DriveSet set;
  std::unique_ptr<co::Master> master;
  bool configured = false;
  std::vector<CanFrame> emcys;
};

std::vector<sd::DriveParams> four() {
  std::vector<sd::DriveParams> p;
  for (std::uint8_t n = 1; n <= 4; ++n) {
    p.push_back(default_drive(n));
    p.back().cycle_period_s = kT;
  }
  return p;
}

}  // namespace

TEST(SimWithMaster, BootsEnablesAndTracksCsp) {
  System s(four());
  ASSERT_TRUE(s.configured) << s.master->error_text();
  ASSERT_TRUE(s.run_until([&] { return s.master->all_operational(); }, 4000));
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(s.master->status(i).rated_torque_mNm, 3200.0);
    EXPECT_EQ(s.master->status(i).identity.serial, i + 1);
    EXPECT_EQ(s.set.drive(i).nmt_state(), co::NmtState::Operational);
    EXPECT_EQ(s.set.drive(i).mode_display(), c4::kModeCsp);
  }
  ASSERT_TRUE(s.master->enable_all(s.now));
  ASSERT_TRUE(s.run_until([&] { return s.master->all_enabled(); }, 4000));
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(s.set.drive(i).state(), c4::State::OperationEnabled);

  // A smooth ramp on every joint: cosine-blended acceleration over 0.1 s to w_i, then
  // constant speed, with speed and J qdd feed-forward. At constant speed the drive's
  // extrapolating interpolator is exact, so what remains is the units and the timing.
  const double ta = 0.1, J = 0.05;
  auto ref = [&](double wi, double t, double& q, double& qd, double& qdd) {
    const double a = std::numbers::pi / ta;
    if (t <= 0) { q = qd = qdd = 0; }
    else if (t < ta) {
      qdd = 0.5 * wi * a * std::sin(a * t);
      qd = 0.5 * wi * (1.0 - std::cos(a * t));
      q = 0.5 * wi * (t - std::sin(a * t) / a);
    } else { qdd = 0; qd = wi; q = 0.5 * wi * ta + wi * (t - ta); }
  };
  std::uint64_t s0 = 0;
  double max_err = 0;
  int cycles = 0;
  while (cycles < 300) {
    const auto r = s.step();
    if (!r.cycle) continue;
    if (s0 == 0) s0 = r.sync_count;
    ++cycles;
    const double t_fb = static_cast<double>(r.sync_count - s0) * kT;  // motion time of this TPDO
    // The set-point given now goes out with the next SYNC (k+1) and acts from SYNC k+2.
    const double t_sp = t_fb + 2 * kT;
    for (std::size_t i = 0; i < 4; ++i) {
      const double wi = 1.0 + 0.5 * static_cast<double>(i);
      double q, qd, qdd;
      ref(wi, t_fb, q, qd, qdd);
      const co::JointFeedback fb = s.master->feedback(i);
      if (t_fb > 0.25) max_err = std::max(max_err, std::fabs(fb.q_rad - q));
      ref(wi, t_sp, q, qd, qdd);
      s.master->set_setpoint(i, co::JointSetpoint{q, qd, J * qdd});
    }
  }
  std::printf("master + 4 simulated drives, CSP ramps 1..2.5 rad/s: max |q_ref - q| = %.3e rad\n", max_err);
  EXPECT_LT(max_err, 5.0 * 2 * std::numbers::pi / (10.0 * 131072));  // 5 encoder counts
  EXPECT_GT(s.plant.joint(3).q, 2.0);  // it really moved
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(s.set.drive(i).state(), c4::State::OperationEnabled);
  EXPECT_TRUE(s.emcys.empty());
}

TEST(SimWithMaster, UnsupportedModeIsRefusedAndNothingEnabled) {
  auto p = four();
  p[2].supported_modes = c4::supported_bit(c4::kModeCsp);
  System s(p, c4::kModeCsp, c4::kModeCst);
  ASSERT_TRUE(s.configured) << s.master->error_text();
  s.run_until([&] { return s.master->status(2).boot == co::BootStep::Failed; }, 4000);
  EXPECT_EQ(s.master->status(2).boot, co::BootStep::Failed);
  EXPECT_EQ(s.master->status(2).error.kind, co::DriveErrorKind::ModeUnsupported);
  EXPECT_FALSE(s.master->enable(2, s.now));
  s.run_until([] { return false; }, 200);
  EXPECT_NE(s.set.drive(2).state(), c4::State::OperationEnabled);
  EXPECT_NE(s.set.drive(2).nmt_state(), co::NmtState::Operational);
}

TEST(SimWithMaster, FaultIsReportedAndReset) {
  auto p = four();
  p[1].faults.fault_at_s = 1.0;  // communication clock after start
  p[1].faults.fault_code = 0x4310;
  System s(p);
  ASSERT_TRUE(s.configured) << s.master->error_text();
  ASSERT_TRUE(s.run_until([&] { return s.master->all_operational(); }, 4000));
  ASSERT_TRUE(s.master->enable_all(s.now));
  ASSERT_TRUE(s.run_until([&] { return s.master->all_enabled(); }, 4000));
  ASSERT_TRUE(s.run_until([&] { return s.master->status(1).has_emcy; }, 4000));
  EXPECT_EQ(s.master->status(1).last_emcy.error_code, 0x4310);
  ASSERT_TRUE(s.run_until([&] { return s.master->status(1).state == c4::State::Fault; }, 100));
  s.master->fault_reset(1, s.now);
  ASSERT_TRUE(s.run_until([&] { return s.set.drive(1).state() != c4::State::Fault; }, 2000));
  ASSERT_TRUE(s.master->enable(1, s.now));
  EXPECT_TRUE(s.run_until([&] { return s.set.drive(1).state() == c4::State::OperationEnabled; }, 2000));
}

TEST(SimWithMaster, DrivesQuickStopWhenTheMasterGoesSilent) {
  System s(four());
  ASSERT_TRUE(s.configured) << s.master->error_text();
  ASSERT_TRUE(s.run_until([&] { return s.master->all_operational(); }, 4000));
  ASSERT_TRUE(s.master->enable_all(s.now));
  ASSERT_TRUE(s.run_until([&] { return s.master->all_enabled(); }, 4000));
  s.emcys.clear();
  // The master stops: only the drives' timers run from now on.
  for (int i = 0; i < 1000 && s.emcys.size() < 4; ++i) {
    s.now += 1'000'000;
    s.set.poll(s.now);
    CanFrame buf[64];
    for (std::size_t n; (n = s.bus.port(0).receive(buf, 64)) > 0;)
      for (std::size_t k = 0; k < n; ++k)
        if ((buf[k].id & 0x780) == 0x080 && buf[k].id != 0x080) s.emcys.push_back(buf[k]);
  }
  ASSERT_EQ(s.emcys.size(), 4u);
  for (const auto& e : s.emcys) EXPECT_EQ(co::parse_emcy(e)->error_code, 0x8130);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(s.set.drive(i).state(), c4::State::QuickStopActive);
}

// CST through the master configured for a CAN FD bus, drives answering with FD TPDOs
// (the master also takes classic frames for FD mappings, so this checks the CST path and
// the FD configuration, not the frame type; SimPdo.FdPdosOnRequest checks that).
TEST(SimWithMaster, CstOnAnFdConfiguration) {
  auto p = four();
  for (auto& d : p) d.fd_pdos = true;
  System s(p, c4::kModeCst, 0, true);
  ASSERT_TRUE(s.configured) << s.master->error_text();
  ASSERT_TRUE(s.run_until([&] { return s.master->all_operational(); }, 4000));
  ASSERT_TRUE(s.master->enable_all(s.now));
  ASSERT_TRUE(s.run_until([&] { return s.master->all_enabled(); }, 4000));
  for (std::size_t i = 0; i < 4; ++i) s.master->set_setpoint(i, co::JointSetpoint{0, 0, 4.0 + static_cast<double>(i)});
  s.run_until([] { return false; }, 40);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(s.set.drive(i).mode_display(), c4::kModeCst);
    // 4..7 N m at the crank, quantised to 1 per mille of 3.2 N m at the motor (0.032 N m)
    EXPECT_NEAR(s.plant.applied_torque(i), 4.0 + static_cast<double>(i), 0.016 + 1e-12);
    EXPECT_NEAR(s.master->feedback(i).tau_Nm, 4.0 + static_cast<double>(i), 0.016 + 1e-12);
    EXPECT_EQ(s.master->status(i).tpdo_errors, 0u);
  }
}
