// Simulated drive and plant in closed loop: CSP tracking, CST torque, torque limit,
// following error, heartbeat consumer, lock-step determinism; the inertia plant itself.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <thread>

#include "sim_bench.hpp"

using namespace simtest;

namespace {

constexpr double kCountsPerRad = 10.0 * 131072.0 / (2.0 * std::numbers::pi);  // default gear, encoder
constexpr double kT = 0.002;                                                  // SYNC period [s]

/// Smooth joint trajectory: rest, cosine-blended acceleration over ta to w, then
/// constant velocity w. Returns q, qd, qdd at t.
struct Ramp {
  double w = 2.0;   // [rad/s]
  double ta = 0.1;  // [s]
  void at(double t, double& q, double& qd, double& qdd) const {
    if (t <= 0) {
      q = qd = qdd = 0;
    } else if (t < ta) {
      const double a = std::numbers::pi / ta;
      qdd = 0.5 * w * a * std::sin(a * t);
      qd = 0.5 * w * (1.0 - std::cos(a * t));
      q = 0.5 * w * (t - std::sin(a * t) / a);
    } else {
      qdd = 0;
      qd = w;
      q = 0.5 * w * ta + w * (t - ta);
    }
  }
};

void enable(Bench& b, std::uint8_t node, std::int8_t mode) {
  ASSERT_EQ(b.write(node, c4::kModesOfOperation, 0, static_cast<std::uint8_t>(mode), 1), 0u);
  b.nmt(co::NmtCommand::Start);
  for (std::uint16_t cw : {c4::kCwShutdown, c4::kCwSwitchOn, c4::kCwEnableOperation}) {
    b.exchange({Bench::rpdo1(node, cw, 0)});
    b.sync();
  }
  ASSERT_EQ(b.set.drive(0).state(), c4::State::OperationEnabled);
}

struct Track {
  double max_err_rad = 0;       // |q_target(t_k) - q_actual(t_k)| over the constant-velocity part
  double max_drive_err = 0;     // the drive's own following error (counts), same part
  std::vector<CanFrame> tpdos;  // everything the drive sent
};

/// Streams the ramp in CSP for `cycles` SYNCs: the set-point for SYNC j is p(jT), sent
/// before SYNC j, as a master computing one cycle ahead does.
Track run_ramp(Bench& b, int cycles, bool feedforward, double inertia) {
  Track tr;
  const Ramp r;
  for (int j = 0; j < cycles; ++j) {
    double q, qd, qdd;
    r.at(j * kT, q, qd, qdd);
    const auto pos = static_cast<std::int32_t>(std::llround(q * kCountsPerRad));
    const auto vel = feedforward ? static_cast<std::int32_t>(std::llround(qd * kCountsPerRad)) : 0;
    // joint torque J qdd -> motor N m -> per mille of 3.2 N m rated
    const std::int16_t tff = feedforward ? static_cast<std::int16_t>(std::llround(inertia * qdd / 10.0 / 3.2 * 1000.0)) : std::int16_t{0};
    b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, pos), Bench::rpdo2(1, vel, tff, 0)});
    const auto f = b.sync();
    tr.tpdos.insert(tr.tpdos.end(), f.begin(), f.end());
    // The TPDO of SYNC j carries the position at jT, the target of SYNC j-1 was p((j-1)T):
    // compare the actual position with the reference at the same instant.
    const CanFrame* t1 = Bench::find(f, 0x181);
    EXPECT_NE(t1, nullptr);
    if (t1 && j * kT > 0.2) {
      double qa, qda, qdda;
      r.at(j * kT, qa, qda, qdda);
      const double actual = co::get_i32(&t1->data[2]) / kCountsPerRad;
      tr.max_err_rad = std::max(tr.max_err_rad, std::fabs(qa - actual));
      tr.max_drive_err = std::max(tr.max_drive_err, std::fabs(b.set.drive(0).following_error_counts()));
    }
  }
  return tr;
}

}  // namespace

TEST(SimMotion, CspTracksARampWithSmallFollowingError) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  enable(b, 1, c4::kModeCsp);
  const Track tr = run_ramp(b, 300, true, 0.05);
  std::printf("CSP ramp 2 rad/s, feed-forward: max |q_ref - q| = %.3e rad, drive following error %.3f counts\n",
              tr.max_err_rad, tr.max_drive_err);
  // 1 encoder count is 4.8e-6 rad at the joint; allow 10 counts.
  EXPECT_LT(tr.max_err_rad, 10.0 / kCountsPerRad) << tr.max_err_rad;
  EXPECT_LT(tr.max_drive_err, 10.0);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::OperationEnabled);
  const double q_end = b.plant.joint(0).q;
  EXPECT_NEAR(q_end, 0.5 * 2.0 * 0.1 + 2.0 * (300 * kT - 0.1), 1e-3);
}

TEST(SimMotion, CspWithoutFeedforwardLagsMore) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  enable(b, 1, c4::kModeCsp);
  const Track with_p_only = run_ramp(b, 300, false, 0.05);
  std::printf("CSP ramp 2 rad/s, no feed-forward: max |q_ref - q| = %.3e rad\n", with_p_only.max_err_rad);
  // Position loop only: the steady velocity error is w / kp = 2 rad/s / 250 1/s = 8e-3 rad,
  // minus what the velocity integrator removes; clearly more than with feed-forward.
  EXPECT_GT(with_p_only.max_err_rad, 50.0 / kCountsPerRad);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::OperationEnabled);
}

TEST(SimMotion, LinearInterpolationIsOneCycleLate) {
  auto p = default_drive(1);
  p.interpolation = sd::CspInterpolation::Linear;
  Bench b({p});
  b.map_standard(1);
  enable(b, 1, c4::kModeCsp);
  const Track tr = run_ramp(b, 300, true, 0.05);
  std::printf("CSP ramp 2 rad/s, linear interpolation: max |q_ref - q| = %.3e rad\n", tr.max_err_rad);
  // At constant velocity the actual position trails by w * T = 4e-3 rad.
  EXPECT_NEAR(tr.max_err_rad, 2.0 * kT, 2.0 * kT * 0.05);
}

TEST(SimMotion, CstAppliesTheTorqueToThePlant) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  enable(b, 1, c4::kModeCst);
  ASSERT_DOUBLE_EQ(b.plant.joint(0).q, 0.0);  // no torque while enabling (target 0)
  // 500 per mille target + 100 per mille offset of 3.2 N m = 1.92 N m motor, 19.2 N m joint.
  b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, 0), Bench::rpdo2(1, 0, 100, 500)});
  b.sync();
  const int n = 50;
  for (int i = 1; i < n; ++i) b.sync();
  EXPECT_DOUBLE_EQ(b.plant.applied_torque(0), 19.2);
  // J = 0.05 kg m^2 free inertia: q = a t^2 / 2 with a = 384 rad/s^2 after n cycles.
  const double t = n * kT;
  EXPECT_NEAR(b.plant.joint(0).q, 0.5 * 384.0 * t * t, 1e-9);
  EXPECT_NEAR(b.plant.joint(0).qd, 384.0 * t, 1e-9);
  const auto f = b.sync();
  ASSERT_NE(Bench::find(f, 0x281), nullptr);
  EXPECT_EQ(co::get_i16(&Bench::find(f, 0x281)->data[4]), 600);  // torque actual
}

TEST(SimMotion, TorqueLimitSaturates) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  ASSERT_EQ(b.write(1, c4::kMaxTorque, 0, 300, 2), 0u);
  enable(b, 1, c4::kModeCst);
  b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, 0), Bench::rpdo2(1, 0, 0, -1000)});
  b.sync();
  const auto f = b.sync();
  EXPECT_DOUBLE_EQ(b.plant.applied_torque(0), -0.3 * 3.2 * 10.0);
  const CanFrame* t1 = Bench::find(f, 0x181);
  const CanFrame* t2 = Bench::find(f, 0x281);
  ASSERT_NE(t1, nullptr);
  ASSERT_NE(t2, nullptr);
  EXPECT_NE(co::get_u16(&t1->data[0]) & c4::kSwInternalLimit, 0);
  EXPECT_EQ(co::get_i16(&t2->data[4]), -300);
  // Below the limit the flag goes away.
  b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, 0), Bench::rpdo2(1, 0, 0, 200)});
  b.sync();
  const auto g = b.sync();
  EXPECT_EQ(co::get_u16(&Bench::find(g, 0x181)->data[0]) & c4::kSwInternalLimit, 0);
  EXPECT_DOUBLE_EQ(b.plant.applied_torque(0), 0.2 * 3.2 * 10.0);
}

TEST(SimMotion, CspTorqueIsLimitedToo) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  ASSERT_EQ(b.write(1, c4::kMaxTorque, 0, 100, 2), 0u);
  enable(b, 1, c4::kModeCsp);
  b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, 20000), Bench::rpdo2(1, 0, 0, 0)});
  b.sync();
  EXPECT_DOUBLE_EQ(std::fabs(b.plant.applied_torque(0)), 0.1 * 3.2 * 10.0);
  EXPECT_TRUE(b.set.drive(0).torque_limited());
}

TEST(SimMotion, FollowingErrorFaultsWithEmcy) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  ASSERT_EQ(b.write(1, c4::kFollowingErrorWindow, 0, 5000, 4), 0u);
  enable(b, 1, c4::kModeCsp);
  // A step of 4000 counts stays inside the window, 6000 does not.
  b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, 4000)});
  auto f = b.sync();
  EXPECT_EQ(Bench::find(f, 0x081), nullptr);
  for (int i = 0; i < 100; ++i) b.sync();
  EXPECT_EQ(b.set.drive(0).state(), c4::State::OperationEnabled);
  EXPECT_NEAR(b.set.drive(0).position_counts(), 4000.0, 5.0);
  b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, 4000 + 6000)});
  f = b.sync();
  const CanFrame* e = Bench::find(f, 0x081);
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(co::parse_emcy(*e)->error_code, 0x8611);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::Fault);
  f = b.sync();
  const auto sw = co::get_u16(&Bench::find(f, 0x181)->data[0]);
  EXPECT_EQ(c4::decode_state(sw), c4::State::Fault);
  EXPECT_NE(sw & c4::kSwFollowingError, 0);
  EXPECT_DOUBLE_EQ(b.plant.applied_torque(0), 0.0);  // power stage off
}

TEST(SimMotion, EnablingFarFromTheTargetFaults) {
  sd::InertiaAxis ax;
  ax.q0 = 1.0;  // rad: 208000 counts away from the target 0
  Bench b({default_drive(1)}, sd::Advance::LockStep, {ax});
  b.map_standard(1);
  ASSERT_EQ(b.write(1, c4::kModesOfOperation, 0, 8, 1), 0u);
  b.nmt(co::NmtCommand::Start);
  for (std::uint16_t cw : {c4::kCwShutdown, c4::kCwSwitchOn, c4::kCwEnableOperation}) {
    b.exchange({Bench::rpdo1(1, cw, 0)});
    b.sync();
  }
  EXPECT_EQ(b.set.drive(0).state(), c4::State::Fault);
  EXPECT_EQ(b.set.drive(0).last_emcy(), 0x8611);
}

TEST(SimMotion, HeartbeatConsumerQuickStopsWhenTheMasterGoesSilent) {
  Bench b({default_drive(1)});
  b.map_standard(1);
  ASSERT_EQ(b.write(1, 0x1016, 1, (0x7Fu << 16) | 50, 4), 0u);  // master 127, 50 ms
  enable(b, 1, c4::kModeCst);
  // No heartbeat seen yet: no monitoring.
  for (int i = 0; i < 40; ++i) b.sync();
  EXPECT_EQ(b.set.drive(0).state(), c4::State::OperationEnabled);
  // Spin the axis up with torque, the master sending heartbeats every 10 ms.
  b.exchange({Bench::rpdo1(1, c4::kCwEnableOperation, 0), Bench::rpdo2(1, 0, 0, 300)});
  std::int64_t last_hb = 0;
  for (int i = 0; i < 50; ++i) {
    if (i % 5 == 0) {
      b.exchange({co::make_heartbeat(0x7F, co::NmtState::Operational)});
      last_hb = b.now;
    }
    b.sync();
  }
  EXPECT_EQ(b.set.drive(0).state(), c4::State::OperationEnabled);
  ASSERT_GT(b.plant.joint(0).qd, 10.0);
  // The master goes silent (SYNC keeps coming here so that the motion advances).
  std::int64_t emcy_at = -1;
  for (int i = 0; i < 40 && emcy_at < 0; ++i) {
    const auto f = b.sync();
    if (const CanFrame* e = Bench::find(f, 0x081)) {
      EXPECT_EQ(co::parse_emcy(*e)->error_code, 0x8130);
      EXPECT_EQ(co::parse_emcy(*e)->error_register, 0x11);
      emcy_at = b.now;
    }
  }
  // Detected at the first 2 ms poll more than 50 ms after the last heartbeat.
  ASSERT_GT(emcy_at, 0);
  EXPECT_GT(emcy_at - last_hb, 50'000'000);
  EXPECT_LE(emcy_at - last_hb, 52'000'000);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::QuickStopActive);
  EXPECT_EQ(b.set.drive(0).nmt_state(), co::NmtState::PreOperational);  // 0x1029:01 = 0
  // Decelerates on the quick stop ramp (0x6085 = 4e6 counts/s^2 = 19.2 rad/s^2 joint).
  const double v0 = b.plant.joint(0).qd;
  for (int i = 0; i < 10; ++i) b.sync();
  const double v1 = b.plant.joint(0).qd;
  const double decel = 4.0e6 / kCountsPerRad;
  EXPECT_NEAR(v0 - v1, decel * 10 * kT, 0.05 * decel * 10 * kT);
  const int n = static_cast<int>(std::ceil(v1 / decel / kT)) + 20;
  for (int i = 0; i < n; ++i) b.sync();
  EXPECT_EQ(b.set.drive(0).state(), c4::State::SwitchOnDisabled);  // option 2: then disabled
  EXPECT_LT(std::fabs(b.plant.joint(0).qd), 0.05);
}

TEST(SimMotion, SyncLossFaultIsOptional) {
  auto p = default_drive(1);
  p.sync_timeout_periods = 3.0;
  Bench b({p});
  b.map_standard(1);
  enable(b, 1, c4::kModeCsp);
  b.wait_ms(5);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::OperationEnabled);
  b.wait_ms(2);
  EXPECT_EQ(b.set.drive(0).state(), c4::State::Fault);
  EXPECT_EQ(b.set.drive(0).last_emcy(), 0x8700);
}

// ---- lock-step determinism ----------------------------------------------------------

namespace {

/// The same CSP ramp with the drive set on its own thread, the master waiting for each
/// TPDO with random pauses. Returns every frame the drives sent after the set-up.
std::vector<CanFrame> threaded_ramp(unsigned seed) {
  const sd::DriveParams p = default_drive(1);
  delta::io::LoopbackBus bus(2, 1024);
  const sd::InertiaAxis ax{};
  sd::InertiaPlant plant(&ax, 1);
  sd::DriveSet set(bus.port(1), plant, &p, 1, sd::Advance::LockStep);
  set.start(0);
  std::atomic<bool> stop{false};
  std::thread th([&] {
    while (!stop.load()) {
      set.poll(0);
      set.bus_wait(200'000);
    }
  });
  auto& m = bus.port(0);
  std::vector<CanFrame> got;
  auto expect = [&](std::uint32_t id) {
    CanFrame buf[16];
    for (int tries = 0; tries < 20000; ++tries) {
      if (!m.wait_readable(1'000'000)) continue;
      const std::size_t n = m.receive(buf, 16);
      for (std::size_t i = 0; i < n; ++i) {
        got.push_back(buf[i]);
        if (buf[i].id == id) return;
      }
    }
    ADD_FAILURE() << "no frame " << std::hex << id;
  };
  auto sdo = [&](std::uint16_t idx, std::uint8_t sub, std::uint32_t v, std::uint8_t size) {
    m.send(co::make_sdo_download(1, idx, sub, v, size));
    expect(0x581);
  };
  auto map = [&](bool rx, std::size_t n, std::initializer_list<std::uint32_t> e) {
    const auto comm = static_cast<std::uint16_t>((rx ? 0x1400 : 0x1800) + n);
    const auto mp = static_cast<std::uint16_t>((rx ? 0x1600 : 0x1A00) + n);
    const std::uint32_t cob = (rx ? co::kRpdoBase[n] : co::kTpdoBase[n]) + 1;
    sdo(comm, 1, cob | 0x80000000u, 4);
    sdo(mp, 0, 0, 1);
    std::uint8_t k = 1;
    for (auto x : e) sdo(mp, k++, x, 4);
    sdo(mp, 0, static_cast<std::uint32_t>(e.size()), 1);
    sdo(comm, 1, cob, 4);
  };
  map(true, 0, {0x60400010, 0x607A0020});
  map(true, 1, {0x60B10020, 0x60B20010, 0x60710010});
  map(false, 0, {0x60410010, 0x60640020});
  map(false, 1, {0x606C0020, 0x60770010});
  sdo(c4::kModesOfOperation, 0, 8, 1);
  m.send(co::make_nmt(co::NmtCommand::Start, 0));
  got.clear();
  std::srand(seed);
  const Ramp r;
  for (int j = 0; j < 120; ++j) {
    double q, qd, qdd;
    r.at(j * kT, q, qd, qdd);
    const std::uint16_t cw = j == 0 ? c4::kCwShutdown : j == 1 ? c4::kCwSwitchOn : c4::kCwEnableOperation;
    m.send(Bench::rpdo1(1, cw, static_cast<std::int32_t>(std::llround(q * kCountsPerRad))));
    m.send(Bench::rpdo2(1, static_cast<std::int32_t>(std::llround(qd * kCountsPerRad)),
                        static_cast<std::int16_t>(std::llround(0.05 * qdd / 10.0 / 3.2 * 1000.0)), 0));
    if (std::rand() % 3 == 0) std::this_thread::sleep_for(std::chrono::microseconds(std::rand() % 700));
    m.send(co::make_sync());
    expect(0x281);
  }
  stop = true;
  th.join();
  return got;
}

bool same_frames(const std::vector<CanFrame>& a, const std::vector<CanFrame>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].id != b[i].id || a[i].len != b[i].len ||
        std::memcmp(a[i].data.data(), b[i].data.data(), a[i].len) != 0)
      return false;
  }
  return true;
}

}  // namespace

TEST(SimLockStep, TwoRunsAreBitIdentical) {
  Track runs[2];
  double q[2], qd[2];
  for (int k = 0; k < 2; ++k) {
    Bench b({default_drive(1)});
    b.map_standard(1);
    enable(b, 1, c4::kModeCsp);
    runs[k] = run_ramp(b, 200, true, 0.05);
    q[k] = b.plant.joint(0).q;
    qd[k] = b.plant.joint(0).qd;
  }
  EXPECT_TRUE(same_frames(runs[0].tpdos, runs[1].tpdos));
  EXPECT_EQ(std::memcmp(&q[0], &q[1], sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&qd[0], &qd[1], sizeof(double)), 0);
}

TEST(SimLockStep, ThreadedRunsWithRandomDelaysAreBitIdentical) {
  const auto a = threaded_ramp(1);
  const auto b = threaded_ramp(7);
  ASSERT_GE(a.size(), 240u);  // two TPDOs per SYNC
  EXPECT_TRUE(same_frames(a, b));
  // ... and the axis really moved.
  const CanFrame* last = nullptr;
  for (const auto& f : a)
    if (f.id == 0x181) last = &f;
  ASSERT_NE(last, nullptr);
  EXPECT_GT(co::get_i32(&last->data[2]), 10000);
}

// ---- the plant ----------------------------------------------------------------------

TEST(SimPlant, ExactForConstantTorqueWhateverTheStep) {
  sd::InertiaAxis ax;
  ax.inertia = 0.2;
  ax.viscous = 0.7;
  ax.qd0 = 3.0;
  sd::InertiaPlant coarse(&ax, 1), fine(&ax, 1);
  const double tau = 1.3;
  coarse.step(0.5, &tau);
  for (int i = 0; i < 5000; ++i) fine.step(1e-4, &tau);
  // closed form: qd = u/b + (qd0 - u/b) e^{-bt/J}
  const double a = ax.viscous / ax.inertia, vinf = tau / ax.viscous;
  const double qd = vinf + (3.0 - vinf) * std::exp(-a * 0.5);
  const double q = vinf * 0.5 + (3.0 - vinf) * (1.0 - std::exp(-a * 0.5)) / a;
  EXPECT_NEAR(coarse.joint(0).qd, qd, 1e-12);
  EXPECT_NEAR(coarse.joint(0).q, q, 1e-12);
  EXPECT_NEAR(fine.joint(0).qd, qd, 1e-10);
  EXPECT_NEAR(fine.joint(0).q, q, 1e-10);
}

TEST(SimPlant, FrictionlessAndGravity) {
  sd::InertiaAxis ax[2];
  ax[0].inertia = 0.5;
  ax[1].inertia = 0.5;
  ax[1].gravity_torque = 2.0;
  sd::InertiaPlant p(ax, 2);
  const double tau[2] = {1.0, 0.0};
  p.step(0.1, tau);
  EXPECT_DOUBLE_EQ(p.joint(0).qd, 0.2);
  EXPECT_DOUBLE_EQ(p.joint(0).q, 0.5 * 2.0 * 0.01);
  EXPECT_DOUBLE_EQ(p.joint(1).qd, 0.4);  // G cos(0) / J * dt
  EXPECT_EQ(p.axes(), 2u);
  EXPECT_DOUBLE_EQ(p.applied_torque(0), 1.0);
}

TEST(SimLockStep, CyclePeriodFollows1006) {
  sd::InertiaAxis ax;
  ax.qd0 = 1.0;  // rad/s, no torque: q grows by qd per second of motion
  Bench b({default_drive(1)}, sd::Advance::LockStep, {ax});
  EXPECT_EQ(b.set.substeps_per_cycle(), 16u);  // 2 ms at 8 kHz
  b.sync();
  EXPECT_DOUBLE_EQ(b.plant.joint(0).q, 0.002);
  ASSERT_EQ(b.write(1, 0x1006, 0, 4000, 4), 0u);  // the master's 4 ms cycle
  EXPECT_EQ(b.set.substeps_per_cycle(), 32u);
  b.sync();
  EXPECT_NEAR(b.plant.joint(0).q, 0.006, 1e-15);
  EXPECT_EQ(b.set.cycles(), 2u);
}
