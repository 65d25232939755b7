// The master against simulated CiA 402 devices on the in-process loopback bus, with a
// simulated clock (1 ms steps): boot, PDO configuration, cycle, heartbeats, faults, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "delta/canopen/master.hpp"
#include "delta/io/loopback.hpp"
#include "fake_drive.hpp"

using namespace delta::canopen;
using delta::canopen::test::FakeDrive;

namespace {
constexpr std::uint64_t kMs = 1'000'000;

DriveScaling scaling() {
  DriveScaling s;
  s.gear_ratio = 10.0;
  s.counts_per_rev = 131072.0;
  s.direction = 1;
  s.zero_offset_rad = 0.0;
  s.torque_limit_Nm = 30.0;
  return s;  // rated torque: read from 0x6076
}

MasterConfig config(std::int8_t mode, std::size_t drives = 4) {
  MasterConfig c;
  c.cycle_period_ns = 4 * kMs;  // 250 Hz: four CSP drives with offsets fit classic CAN
  c.heartbeat_period_ms = 50;
  c.sdo_timeout_ns = 20 * kMs;
  c.boot_timeout_ns = 200 * kMs;
  c.enable_timeout_ns = 100 * kMs;
  c.bus = {1'000'000, 0};
  c.drive_count = drives;
  for (std::size_t i = 0; i < drives; ++i) {
    c.drives[i] = default_drive_config(static_cast<std::uint8_t>(i + 1), mode);
    c.drives[i].scaling = scaling();
    c.drives[i].producer_heartbeat_ms = 20;
    c.drives[i].heartbeat_timeout_ns = 50 * kMs;
  }
  return c;
}

std::string err(const Master& m, std::size_t i) {
  char buf[256];
  format_drive_error(m.status(i).node, m.status(i).error, buf, sizeof buf);
  return buf;
}

struct Rig {
  delta::io::LoopbackBus bus{2, 1024};
  std::unique_ptr<Master> m = std::make_unique<Master>();
  std::vector<FakeDrive> drives;
  FrameSink sink;
  std::uint64_t t = 0;
  std::vector<CanFrame> sent;  ///< everything the master put on the bus

  explicit Rig(std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) drives.emplace_back(static_cast<std::uint8_t>(i + 1));
  }

  void step(std::uint64_t dt = kMs) {
    t += dt;
    auto& dp = bus.port(1);
    auto send = [&](const CanFrame& f) { dp.send(f); };
    CanFrame buf[64];
    for (std::size_t n; (n = dp.receive(buf, 64)) > 0;)
      for (std::size_t k = 0; k < n; ++k)
        for (auto& d : drives) d.on_frame(buf[k], send);
    for (auto& d : drives) d.tick(t, send);
    auto& mp = bus.port(0);
    for (std::size_t n; (n = mp.receive(buf, 64)) > 0;)
      for (std::size_t k = 0; k < n; ++k) m->on_frame(buf[k], t);
    sink.clear();
    m->poll(t, sink);
    for (const CanFrame& f : sink) {
      mp.send(f);
      sent.push_back(f);
    }
  }
  template <typename Pred>
  bool run_until(Pred p, std::uint64_t max_ms) {
    for (std::uint64_t k = 0; k < max_ms; ++k) {
      if (p()) return true;
      step();
    }
    return p();
  }
};
}  // namespace

TEST(Master, RefusesBadConfigurations) {
  Master m;
  MasterConfig c = config(cia402::kModeCsp);
  c.drives[1].node_id = 1;
  EXPECT_FALSE(m.configure(c));
  EXPECT_NE(std::string(m.error_text()).find("used twice"), std::string::npos) << m.error_text();

  c = config(cia402::kModeCsp);
  c.drives[2].tpdo[0].enabled = false;
  EXPECT_FALSE(m.configure(c));
  EXPECT_NE(std::string(m.error_text()).find("statusword"), std::string::npos) << m.error_text();

  c = config(cia402::kModeCsp);
  c.drives[0].scaling.gear_ratio = 0.0;
  EXPECT_FALSE(m.configure(c));
  EXPECT_NE(std::string(m.error_text()).find("gear ratio"), std::string::npos) << m.error_text();

  c = config(cia402::kModeCsp);
  c.drives[0].rpdo[0].map = default_rpdo1(cia402::kModeCst);  // CSP without target position
  EXPECT_FALSE(m.configure(c));
  EXPECT_NE(std::string(m.error_text()).find("0x607A"), std::string::npos) << m.error_text();

  c = config(cia402::kModeCsp);
  c.drives[0].rpdo[0].map.fd = true;
  EXPECT_FALSE(m.configure(c));
  EXPECT_NE(std::string(m.error_text()).find("classic bus"), std::string::npos) << m.error_text();
}

TEST(Master, RefusesBusOverloadWithTheFigure) {
  Master m;
  MasterConfig c = config(cia402::kModeCsp);
  c.cycle_period_ns = 1 * kMs;  // 1 kHz, four drives, classic 1 Mbit/s: does not fit
  ASSERT_FALSE(m.configure(c));
  const std::string e = m.error_text();
  EXPECT_NE(e.find("bus load"), std::string::npos) << e;
  EXPECT_NE(e.find("exceeds the ceiling of 80.0 %"), std::string::npos) << e;
  // 500 Hz: 16 six-byte PDOs + SYNC + heartbeats = 1923.6 us worst case of 2000 us.
  c.cycle_period_ns = 2 * kMs;
  ASSERT_FALSE(m.configure(c));
  EXPECT_NE(std::string(m.error_text()).find("bus load 96.2 % (1923.6 us of the 2000.0 us cycle)"),
            std::string::npos)
      << m.error_text();
  // CST (no RPDO2) at 500 Hz fits, and so does CSP at 250 Hz.
  MasterConfig cst = config(cia402::kModeCst);
  cst.cycle_period_ns = 2 * kMs;
  EXPECT_TRUE(m.configure(cst)) << m.error_text();
  EXPECT_LT(m.load().load, 0.8);
  c.cycle_period_ns = 4 * kMs;
  EXPECT_TRUE(m.configure(c)) << m.error_text();
  // SYNC 55 bits, 16 PDOs of 6 bytes at 115 bits, heartbeats (1 byte, 65 bits) of the master
  // every 50 ms and of four drives every 20 ms, at 1 bit/us, per 4000 us.
  EXPECT_NEAR(m.load().load, (55.0 + 16.0 * 115.0 + (4.0 / 50.0 + 4.0 * 4.0 / 20.0) * 65.0) / 4000.0, 1e-12);
}

TEST(Master, BootsFourDrivesAndConfiguresTheirPdos) {
  Rig r(4);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp))) << r.m->error_text();
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
  for (std::size_t i = 0; i < 4; ++i) {
    const DriveStatus& s = r.m->status(i);
    EXPECT_EQ(s.boot, BootStep::Operational);
    EXPECT_EQ(s.error.kind, DriveErrorKind::None) << err(*r.m, i);
    EXPECT_EQ(s.identity.vendor, 0x29Au);
    EXPECT_EQ(s.identity.product, 0x1234u);
    EXPECT_EQ(s.identity.serial, 0xC0FFEEu);
    EXPECT_DOUBLE_EQ(s.rated_torque_mNm, 1270.0);
    const FakeDrive& d = r.drives[i];
    EXPECT_EQ(d.nmt(), NmtState::Operational);
    EXPECT_EQ(d.od_.at({0x6060, 0}), 8u);
    EXPECT_EQ(d.od_.at({0x1017, 0}), 20u);
    EXPECT_EQ(d.od_.at({0x1016, 1}), (127u << 16) | 300u);
    // RPDO1: enabled, synchronous, controlword + target position.
    EXPECT_EQ(d.od_.at({0x1400, 1}), 0x200u + d.node());
    EXPECT_EQ(d.od_.at({0x1400, 2}), 1u);
    EXPECT_EQ(d.od_.at({0x1600, 0}), 2u);
    EXPECT_EQ(d.od_.at({0x1600, 2}), 0x607A0020u);
    EXPECT_EQ(d.od_.at({0x1A01, 1}), 0x606C0020u);
    // Unused PDOs disabled.
    EXPECT_TRUE(d.od_.at({0x1402, 1}) & 0x80000000u);
    EXPECT_TRUE(d.od_.at({0x1803, 1}) & 0x80000000u);
  }
  // NMT reset communication went out before anything else for each node.
  ASSERT_FALSE(r.sent.empty());
  bool reset_seen = false;
  for (const CanFrame& f : r.sent)
    if (auto n = parse_nmt(f); n && n->cmd == NmtCommand::ResetCommunication) reset_seen = true;
  EXPECT_TRUE(reset_seen);
}

TEST(Master, CspCycleEnablesStreamsAndScales) {
  Rig r(4);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  r.drives[2].set_position(5000);
  r.step();
  r.step();
  r.step();
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100)) << cia402::state_name(r.m->status(0).state);
  // While enabling, the master held the drive's actual position: no jump.
  EXPECT_EQ(r.drives[2].last_rx.target_position, 5000);
  for (std::size_t i = 0; i < 4; ++i) {
    JointSetpoint sp;
    sp.q_rad = 0.1 * static_cast<double>(i + 1);
    sp.qd_rad_s = 0.5;
    sp.tau_Nm = 2.54;  // 0.254 N m at the motor = 200 per mille of 1.27 N m
    EXPECT_TRUE(r.m->set_setpoint(i, sp));
  }
  for (int k = 0; k < 16; ++k) r.step();  // setpoint -> RPDO after the next SYNC -> applied at the one after
  const double counts_per_rad = 10.0 * 131072.0 / (2.0 * 3.14159265358979323846);
  for (std::size_t i = 0; i < 4; ++i) {
    const FakeDrive& d = r.drives[i];
    EXPECT_EQ(d.last_rx.controlword, cia402::kCwEnableOperation);
    EXPECT_EQ(d.last_rx.target_position, static_cast<std::int32_t>(std::lround(0.1 * static_cast<double>(i + 1) * counts_per_rad)));
    EXPECT_EQ(d.last_rx.torque_offset, 200);
    EXPECT_EQ(d.last_rx.velocity_offset, static_cast<std::int32_t>(std::lround(0.5 * counts_per_rad)));
    const JointFeedback fb = r.m->feedback(i);
    EXPECT_NEAR(fb.q_rad, 0.1 * static_cast<double>(i + 1), 1.0 / counts_per_rad);
    EXPECT_NEAR(fb.tau_Nm, 2.54, 1e-12);
    EXPECT_EQ(fb.state, cia402::State::OperationEnabled);
  }
  // Cycle order on the wire: each SYNC is followed by this cycle's RPDOs.
  std::size_t sync_at = 0;
  for (std::size_t k = r.sent.size(); k-- > 0;)
    if (r.sent[k].id == kSyncId) {
      sync_at = k;
      break;
    }
  ASSERT_GT(sync_at, 0u);
  ASSERT_LT(sync_at + 8, r.sent.size() + 1);
  for (std::size_t k = 1; k <= 8; ++k) {
    const std::uint32_t fn = r.sent[sync_at + k].id & 0x780;
    EXPECT_TRUE(fn == 0x200 || fn == 0x300) << std::hex << r.sent[sync_at + k].id;
  }
  // SYNC period: one every 2 ms.
  EXPECT_GE(r.drives[0].syncs, 3u);
}

TEST(Master, CstModeSendsTargetTorque) {
  Rig r(4);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCst)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  EXPECT_EQ(r.drives[0].od_.at({0x6060, 0}), 10u);
  EXPECT_TRUE(r.drives[0].od_.at({0x1401, 1}) & 0x80000000u);  // no RPDO2 in CST
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
  JointSetpoint sp;
  sp.tau_Nm = -6.35;  // -500 per mille
  r.m->set_setpoint(1, sp);
  sp.tau_Nm = 100.0;  // beyond the 30 N m limit
  EXPECT_FALSE(r.m->set_setpoint(2, sp));
  EXPECT_EQ(r.m->status(2).saturations, 1u);
  for (int k = 0; k < 16; ++k) r.step();  // setpoint -> RPDO after the next SYNC -> applied at the one after
  EXPECT_EQ(r.drives[1].last_rx.target_torque, -500);
  EXPECT_EQ(r.drives[2].last_rx.target_torque, static_cast<std::int16_t>(std::lround(3.0 * 1e6 / 1270.0)));
  EXPECT_NEAR(r.m->feedback(1).tau_Nm, -6.35, 1e-12);
}

TEST(Master, UnsupportedModeIsRefusedAndNothingEnabled) {
  Rig r(2);
  r.drives[1].od_[{cia402::kSupportedModes, 0}] = cia402::supported_bit(cia402::kModeCsp);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCst, 2)));
  r.run_until([&] { return r.m->status(1).boot == BootStep::Failed && r.m->status(0).boot == BootStep::Configured; },
              1000);
  ASSERT_EQ(r.m->status(1).boot, BootStep::Failed);
  EXPECT_EQ(r.m->status(1).error.kind, DriveErrorKind::ModeUnsupported);
  EXPECT_EQ(err(*r.m, 1),
            "node 2: mode 10 (CST) not supported (0x6502 supported modes = 0x00000080); nothing enabled");
  // Nothing was written to the refusing drive after the read: mode untouched, PDOs off.
  EXPECT_TRUE(r.drives[1].writes.empty());
  EXPECT_FALSE(r.m->enable(1, r.t));
  for (int k = 0; k < 20; ++k) r.step();
  EXPECT_EQ(r.drives[1].nmt(), NmtState::PreOperational);
  EXPECT_EQ(r.drives[1].state(), cia402::State::SwitchOnDisabled);
  // The other drive is configured but not started: a robot runs with all its drives or none.
  EXPECT_EQ(r.m->status(0).boot, BootStep::Configured);
  EXPECT_EQ(r.drives[0].nmt(), NmtState::PreOperational);
  EXPECT_TRUE(r.m->boot_failed());
}

TEST(Master, SdoAbortDuringBootNamesNodeObjectAndCode) {
  Rig r(1);
  r.drives[0].abort_index = 0x1A01;
  r.drives[0].abort_code = kAbortNoMap;
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  r.run_until([&] { return r.m->status(0).boot == BootStep::Failed; }, 1000);
  ASSERT_EQ(r.m->status(0).error.kind, DriveErrorKind::SdoAbort);
  EXPECT_EQ(err(*r.m, 0), "node 1: SDO write 0x1A01:00 aborted: 0x06040041 object cannot be mapped to the PDO");
  EXPECT_NE(r.drives[0].nmt(), NmtState::Operational);
}

TEST(Master, SdoTimeoutDuringBoot) {
  Rig r(1);
  r.drives[0].silent_index = 0x6502;
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  r.run_until([&] { return r.m->status(0).boot == BootStep::Failed; }, 1000);
  ASSERT_EQ(r.m->status(0).error.kind, DriveErrorKind::SdoTimeout);
  EXPECT_EQ(err(*r.m, 0), "node 1: SDO read 0x6502:00 timed out (0x05040000 SDO protocol timed out)");
}

TEST(Master, NoBootUpFromADeadNode) {
  Rig r(1);
  r.drives[0].answer_nmt = false;
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  r.run_until([&] { return r.m->status(0).boot == BootStep::Failed; }, 1000);
  EXPECT_EQ(r.m->status(0).error.kind, DriveErrorKind::NoBootUp);
  EXPECT_GE(r.t, 200 * kMs);  // not before the boot time-out
}

TEST(Master, LostHeartbeatIsReportedWithinTheTimeout) {
  Rig r(2);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 2)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  for (int k = 0; k < 100; ++k) r.step();
  EXPECT_FALSE(r.m->status(0).heartbeat_lost);
  EXPECT_LE(r.m->heartbeat_age_ns(0, r.t), static_cast<std::int64_t>(21 * kMs));
  r.drives[0].heartbeat_enabled = false;
  const std::uint64_t stop = r.t;
  ASSERT_TRUE(r.run_until([&] { return r.m->status(0).heartbeat_lost; }, 200));
  // The last heartbeat came at most one period (20 ms) before `stop`; the 50 ms time-out
  // must fire no later than 50 ms after that heartbeat plus one poll.
  EXPECT_LE(r.t - stop, 51 * kMs);
  EXPECT_GE(r.t - stop, 30 * kMs);
  EXPECT_EQ(r.m->status(0).error.kind, DriveErrorKind::HeartbeatLost);
  EXPECT_NE(err(*r.m, 0).find("node 1: heartbeat lost"), std::string::npos);
  EXPECT_FALSE(r.m->status(1).heartbeat_lost);
  EXPECT_FALSE(r.m->enable(0, r.t));
}

// With rx_timestamps the consumer time runs from the heartbeat's reception: a heartbeat
// received 30 ms before the call that hands it in is 30 ms old at once, and the time-out
// fires 50 ms after its reception, not 50 ms after the call. Without, it ages from the call.
TEST(Master, HeartbeatAgesFromItsReceiveTimestampWhenTheBusStampsOnTheCycleClock) {
  for (const bool stamps : {true, false}) {
    Rig r(1);
    MasterConfig c = config(cia402::kModeCsp, 1);
    c.rx_timestamps = stamps;
    ASSERT_TRUE(r.m->configure(c));
    ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
    r.drives[0].heartbeat_enabled = false;
    for (int k = 0; k < 25; ++k) r.step();  // the drive's last heartbeat is 25..45 ms old
    CanFrame hb = make_heartbeat(1, NmtState::Operational);
    hb.timestamp_ns = r.t - 30 * kMs;
    r.m->on_frame(hb, r.t);
    EXPECT_EQ(r.m->heartbeat_age_ns(0, r.t), stamps ? static_cast<std::int64_t>(30 * kMs) : 0) << stamps;
    const std::uint64_t handed_in = r.t;
    ASSERT_TRUE(r.run_until([&] { return r.m->status(0).heartbeat_lost; }, 200)) << stamps;
    // The time-out is 50 ms after the reference (reception or hand-in), within one 1 ms step.
    const std::uint64_t ref = stamps ? handed_in - 30 * kMs : handed_in;
    EXPECT_GT(r.t - ref, 50 * kMs) << stamps;
    EXPECT_LE(r.t - ref, 51 * kMs) << stamps;
    // A stamp later than the call (a frame that came in after the cycle's instant) counts
    // as the call's time, never as a heartbeat from the future.
    Rig f(1);
    ASSERT_TRUE(f.m->configure(c));
    ASSERT_TRUE(f.run_until([&] { return f.m->all_operational(); }, 1000));
    CanFrame late = make_heartbeat(1, NmtState::Operational);
    late.timestamp_ns = f.t + 5 * kMs;
    f.m->on_frame(late, f.t);
    EXPECT_EQ(f.m->heartbeat_age_ns(0, f.t), 0) << stamps;
  }
}

TEST(Master, EmcyFaultIsReportedAndResetOnRisingEdge) {
  Rig r(1);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  ASSERT_TRUE(r.m->enable(0, r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
  r.drives[0].fault(0x8611, 0x20, [&](const CanFrame& f) { r.bus.port(1).send(f); });
  ASSERT_TRUE(r.run_until([&] { return r.m->status(0).state == cia402::State::Fault; }, 20));
  const DriveStatus& s = r.m->status(0);
  ASSERT_TRUE(s.has_emcy);
  char buf[128];
  format_emcy(s.last_emcy, buf, sizeof buf);
  EXPECT_STREQ(buf, "node 1: EMCY 0x8611 following error (register 0x20)");
  // The next cycle sees the drop-out and stops asking for operation enabled.
  ASSERT_TRUE(r.run_until([&] { return r.m->status(0).dropped_out; }, 8));
  r.m->fault_reset(0, r.t);
  ASSERT_TRUE(r.run_until([&] { return r.m->status(0).state != cia402::State::Fault; }, 20));
  ASSERT_TRUE(r.m->enable(0, r.t));
  EXPECT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
}

TEST(Master, EnableTimeoutNamesTheLastState) {
  Rig r(1);
  r.drives[0].never_enable = true;
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  ASSERT_TRUE(r.m->enable(0, r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->status(0).enable_timed_out; }, 200));
  EXPECT_EQ(err(*r.m, 0), "node 1: did not reach operation enabled in time (last state: ready to switch on)");
}

TEST(Master, ExternalSyncDrivesTheCycle) {
  Rig r(1);
  MasterConfig c = config(cia402::kModeCsp, 1);
  c.sync_producer = false;
  ASSERT_TRUE(r.m->configure(c));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  for (const CanFrame& f : r.sent) EXPECT_NE(f.id, kSyncId);  // the master never sends SYNC
  EXPECT_EQ(r.m->sync_count(), 0u);
  // A SYNC from another node: the master serves one cycle (its RPDOs) in the next poll.
  r.m->on_frame(make_sync(), r.t);
  EXPECT_TRUE(r.m->cycle_pending());
  FrameSink out;
  const PollResult pr = r.m->poll(r.t, out);
  EXPECT_TRUE(pr.cycle);
  EXPECT_EQ(r.m->sync_count(), 1u);
  ASSERT_GE(out.size(), 2u);
  EXPECT_EQ(out[0].id, 0x201u);
  EXPECT_EQ(out[1].id, 0x301u);
  FrameSink again;
  EXPECT_FALSE(r.m->poll(r.t, again).cycle);  // one SYNC, one cycle
}

TEST(Master, GarbageFramesChangeNothing) {
  Rig r(1);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  ASSERT_TRUE(r.m->enable(0, r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
  const DriveStatus before = r.m->status(0);
  const ProcessValues pv = r.m->process_values(0);
  // Unknown ids, wrong DLCs, RTRs, TPDOs too short, SDO responses nobody asked for.
  std::vector<CanFrame> junk;
  CanFrame f;
  f.id = 0x123;
  f.len = 8;
  junk.push_back(f);
  f.id = 0x181;  // TPDO1 of node 1 with DLC 2
  f.len = 2;
  junk.push_back(f);
  f.id = 0x701;  // heartbeat with DLC 3
  f.len = 3;
  junk.push_back(f);
  f.id = 0x181;
  f.len = 6;
  f.flags = CanFrame::kRtr;
  junk.push_back(f);
  f.flags = 0;
  f.id = 0x081;  // EMCY with DLC 4
  f.len = 4;
  junk.push_back(f);
  junk.push_back(make_sdo_upload_response(1, 0x6041, 0, 0, 2));
  f.id = 0x1FFFFFF;
  f.flags = CanFrame::kExt;
  f.len = 8;
  junk.push_back(f);
  for (const auto& j : junk) r.m->on_frame(j, r.t);
  const DriveStatus after = r.m->status(0);
  EXPECT_EQ(after.tpdo_errors, before.tpdo_errors + 1);  // the short TPDO1 is counted
  EXPECT_EQ(after.emcy_count, before.emcy_count);
  EXPECT_EQ(after.state, cia402::State::OperationEnabled);
  EXPECT_EQ(r.m->process_values(0).position_actual, pv.position_actual);
  EXPECT_EQ(after.error.kind, DriveErrorKind::None);
  EXPECT_GE(r.m->frames_ignored(), 5u);
  for (int k = 0; k < 10; ++k) r.step();
  EXPECT_TRUE(r.m->all_enabled());
}

TEST(Master, DriveRestartIsDetectedAndRebooted) {
  Rig r(1);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  // The drive resets itself: boot-up message, PDO configuration lost.
  r.drives[0] = FakeDrive(1);
  r.bus.port(1).send(make_heartbeat(1, NmtState::BootUp));
  r.step();
  r.step();
  EXPECT_EQ(r.m->status(0).error.kind, DriveErrorKind::UnexpectedBootUp);
  EXPECT_NE(r.m->status(0).boot, BootStep::Operational);
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  EXPECT_EQ(r.drives[0].od_.at({0x1600, 0}), 2u);  // configured again
}

// A drive that restarts while enabled is no longer reported in operation enabled: the
// supervisor quick-stops the others in the same cycle instead of waiting for lost feedback.
TEST(Master, RestartedDriveIsNotReportedEnabled) {
  Rig r(1);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 1)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
  ASSERT_EQ(r.m->feedback(0).state, cia402::State::OperationEnabled);
  r.drives[0] = FakeDrive(1);
  r.bus.port(1).send(make_heartbeat(1, NmtState::BootUp));
  r.step();
  EXPECT_EQ(r.m->status(0).error.kind, DriveErrorKind::UnexpectedBootUp);
  EXPECT_NE(r.m->feedback(0).state, cia402::State::OperationEnabled);
  EXPECT_NE(r.m->status(0).state, cia402::State::OperationEnabled);
  EXPECT_FALSE(r.m->all_enabled());
}

TEST(Master, BootWithoutResetAcceptsARunningDrive) {
  Rig r(1);
  r.drives[0].od_[{0x1017, 0}] = 20;  // already producing heartbeats, operational
  r.drives[0].on_frame(make_nmt(NmtCommand::Start, 1), [](const CanFrame&) {});
  MasterConfig c = config(cia402::kModeCsp, 1);
  c.drives[0].reset_communication = false;
  ASSERT_TRUE(r.m->configure(c));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
  bool reset = false, preop = false;
  for (const CanFrame& f : r.sent)
    if (auto n = parse_nmt(f)) {
      reset = reset || n->cmd == NmtCommand::ResetCommunication;
      preop = preop || n->cmd == NmtCommand::PreOperational;
    }
  EXPECT_FALSE(reset);
  EXPECT_TRUE(preop);  // taken to pre-operational before its PDOs are reconfigured
  EXPECT_EQ(r.drives[0].nmt(), NmtState::Operational);
}

TEST(Master, NmtCommandsAndUserSdoAfterBoot) {
  Rig r(2);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 2)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  r.m->nmt(NmtCommand::Stop, 2);
  r.step();
  r.step();
  EXPECT_EQ(r.drives[1].nmt(), NmtState::Stopped);
  EXPECT_EQ(r.drives[0].nmt(), NmtState::Operational);
  // A transfer the caller submits is answered to the caller, not swallowed by the master.
  ASSERT_TRUE(r.m->sdo(0).read(0x1018, 4, 77));
  std::optional<SdoResult> res;
  ASSERT_TRUE(r.run_until([&] { return (res = r.m->sdo(0).take_result()).has_value(); }, 10));
  EXPECT_EQ(res->status, SdoStatus::Ok);
  EXPECT_EQ(res->value, 0xC0FFEEu);
  EXPECT_EQ(res->tag, 77u);
}

TEST(Master, IdentityMismatchAndZeroRatedTorqueAreRefused) {
  {
    Rig r(1);
    MasterConfig c = config(cia402::kModeCsp, 1);
    c.drives[0].expected.vendor = 0x0000029A;
    c.drives[0].expected.product = 0x00005678;
    ASSERT_TRUE(r.m->configure(c));
    r.run_until([&] { return r.m->status(0).boot == BootStep::Failed; }, 1000);
    EXPECT_EQ(err(*r.m, 0), "node 1: identity 0x1018:02 is 0x00001234, expected 0x00005678");
    EXPECT_TRUE(r.drives[0].writes.empty());
  }
  {
    // An identity taken from an EDS names where it came from.
    Rig r(1);
    MasterConfig c = config(cia402::kModeCsp, 1);
    c.drives[0].expected.vendor = 0x000000AC;
    std::snprintf(c.drives[0].expected_source.data(), c.drives[0].expected_source.size(), "%s", "acme.eds:17");
    ASSERT_TRUE(r.m->configure(c));
    r.run_until([&] { return r.m->status(0).boot == BootStep::Failed; }, 1000);
    EXPECT_EQ(err(*r.m, 0), "node 1: identity 0x1018:01 is 0x0000029A, expected 0x000000AC (acme.eds:17)");
  }
  {
    Rig r(1);
    r.drives[0].od_[{cia402::kRatedTorque, 0}] = 0;
    ASSERT_TRUE(r.m->configure(config(cia402::kModeCst, 1)));
    r.run_until([&] { return r.m->status(0).boot == BootStep::Failed; }, 1000);
    EXPECT_EQ(r.m->status(0).error.kind, DriveErrorKind::RatedTorqueZero);
    EXPECT_NE(r.drives[0].nmt(), NmtState::Operational);
  }
  {
    // A configured rated torque is used as given and 0x6076 is not read.
    Rig r(1);
    r.drives[0].abort_index = cia402::kRatedTorque;
    MasterConfig c = config(cia402::kModeCst, 1);
    c.drives[0].scaling.rated_torque_mNm = 2000.0;
    ASSERT_TRUE(r.m->configure(c));
    ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
    EXPECT_DOUBLE_EQ(r.m->status(0).rated_torque_mNm, 2000.0);
  }
}

// ---- PDO layouts from presets: what is mapped is what is sent and used

namespace {
MasterConfig preset_config(PdoPreset p, std::int64_t period_ns) {
  MasterConfig c = config(cia402::kModeCsp);
  c.cycle_period_ns = period_ns;
  for (std::size_t i = 0; i < c.drive_count; ++i) c.drives[i].set_pdo_layout(pdo_preset_layout(p, false, period_ns));
  return c;
}

std::size_t count_id(const std::vector<CanFrame>& v, std::uint32_t id, std::size_t from = 0) {
  std::size_t n = 0;
  for (std::size_t k = from; k < v.size(); ++k) n += v[k].id == id;
  return n;
}
}  // namespace

TEST(Master, Torque8SendsOneFrameEachWayAndUsesWhatIsMapped) {
  Rig r(4);
  ASSERT_TRUE(r.m->configure(preset_config(PdoPreset::CspTorque8, 2 * kMs))) << r.m->error_text();
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
  const FakeDrive& d0 = r.drives[0];
  EXPECT_EQ(d0.od_.at({0x1600, 0}), 3u);
  EXPECT_EQ(d0.od_.at({0x1600, 3}), 0x60400010u);
  EXPECT_EQ(d0.od_.at({0x1A00, 3}), 0x60770010u);
  EXPECT_TRUE(d0.od_.at({0x1401, 1}) & 0x80000000u);
  EXPECT_TRUE(d0.od_.at({0x1801, 1}) & 0x80000000u);
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
  for (std::size_t i = 0; i < 4; ++i) {
    JointSetpoint sp;
    sp.q_rad = 0.05;
    sp.qd_rad_s = 0.5;  // not mapped: not sent
    sp.tau_Nm = 2.54;   // 200 per mille
    r.m->set_setpoint(i, sp);
  }
  const std::size_t from = r.sent.size();
  for (int k = 0; k < 16; ++k) r.step();
  for (std::size_t k = from; k < r.sent.size(); ++k) {
    const CanFrame& f = r.sent[k];
    const std::uint32_t fn = f.id & 0x780;
    EXPECT_NE(fn, 0x300u) << "no RPDO2 in csp_torque8";
    if (fn == 0x200) {
      EXPECT_EQ(f.len, 8u);
      EXPECT_EQ(get_u16(&f.data[6]), cia402::kCwEnableOperation);  // controlword last
      EXPECT_EQ(get_i16(&f.data[4]), 200);                          // torque offset at byte 4
    }
  }
  EXPECT_EQ(count_id(r.sent, 0x201, from), 8u);  // one per SYNC, 8 SYNCs in 16 ms
  EXPECT_EQ(r.drives[1].last_rx.velocity_offset, 0);
  EXPECT_EQ(r.drives[1].last_rx.torque_offset, 200);
  const JointFeedback fb = r.m->feedback(1);
  EXPECT_NEAR(fb.tau_Nm, 2.54, 1e-12);  // 0x6077 is mapped
  EXPECT_TRUE(fb.velocity_estimated);   // 0x606C is not
  EXPECT_NEAR(fb.qd_rad_s, 0.0, 1e-12);  // at rest on its target
}

TEST(Master, VelocityIsEstimatedFromPositionsWithout0x606C) {
  // The drive's position follows its target, a parabola q = a t^2 / 2 one sample per
  // SYNC: the three-point estimate is the exact slope at the sample (up to the counts).
  Rig r(1);
  MasterConfig c = preset_config(PdoPreset::CspTorque8, 2 * kMs);
  c.drive_count = 1;
  ASSERT_TRUE(r.m->configure(c)) << r.m->error_text();
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  ASSERT_TRUE(r.m->enable(0, r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
  const double a = 40.0, T = 2e-3;
  std::uint64_t cycle = r.m->sync_count(), j = 0;
  double worst = 0.0;
  for (int k = 0; k < 400; ++k) {
    if (r.m->sync_count() != cycle) {
      cycle = r.m->sync_count();
      ++j;
      JointSetpoint sp;
      sp.q_rad = 0.5 * a * std::pow(static_cast<double>(j) * T, 2.0);
      r.m->set_setpoint(0, sp);
      const JointFeedback fb = r.m->feedback(0);
      if (j > 10 && fb.q_rad > 1e-3) {
        EXPECT_TRUE(fb.velocity_estimated);
        const double exact = std::sqrt(2.0 * a * fb.q_rad);  // q = a t^2 / 2 -> qd = a t
        worst = std::max(worst, std::abs(fb.qd_rad_s - exact));
      }
    }
    r.step();
  }
  EXPECT_GT(j, 150u);
  // One count (4.8e-6 rad) in each of 3 q(k) - 4 q(k-1) + q(k-2) over 2 T, and the
  // rounding of q itself inside the square root; a two-point difference would be a T / 2
  // = 0.04 rad/s late.
  EXPECT_LT(worst, 0.01);
}

TEST(Master, Velocity8SendsTheControlwordOnlyWhenItChanges) {
  Rig r(4);
  ASSERT_TRUE(r.m->configure(preset_config(PdoPreset::CspVelocity8, 2 * kMs))) << r.m->error_text();
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
  EXPECT_EQ(r.drives[0].od_.at({0x1401, 2}), 255u);  // event-driven on the drive too
  EXPECT_EQ(r.drives[0].od_.at({0x1601, 1}), 0x60400010u);
  for (int k = 0; k < 20; ++k) r.step();
  // Switch on disabled: the master sends shutdown (0x06), then nothing while that holds.
  EXPECT_EQ(r.drives[1].last_rx.controlword, cia402::kCwShutdown);
  const std::size_t idle = r.sent.size();
  for (int k = 0; k < 20; ++k) r.step();
  EXPECT_EQ(count_id(r.sent, 0x302, idle), 0u);
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 100));
  const std::size_t enabled = r.sent.size();
  for (int k = 0; k < 100; ++k) {
    JointSetpoint sp;
    sp.q_rad = 1e-3 * k;
    sp.qd_rad_s = 0.5;
    for (std::size_t i = 0; i < 4; ++i) r.m->set_setpoint(i, sp);
    r.step();
  }
  EXPECT_EQ(count_id(r.sent, 0x302, enabled), 0u);   // streaming: the controlword stays 0x0F
  EXPECT_EQ(count_id(r.sent, 0x202, enabled), 50u);  // the setpoints every SYNC
  EXPECT_EQ(r.drives[1].last_rx.velocity_offset,
            static_cast<std::int32_t>(std::lround(0.5 * 10.0 * 131072.0 / (2.0 * 3.14159265358979323846))));
  // Every controlword frame at least the inhibit time (two cycles) after the previous one.
  std::uint64_t last = 0;
  std::size_t n = 0;
  std::uint64_t t = 0;
  for (const CanFrame& f : r.sent) {
    if (f.id == kSyncId) t += 2 * kMs;  // the frames' time: the SYNC grid
    if (f.id != 0x302) continue;
    if (n++ > 0) {
      EXPECT_GE(t - last, 4 * kMs) << "frame " << n;
    }
    last = t;
  }
  EXPECT_GE(n, 3u);  // shutdown, switch on, enable operation
  // In each cycle a drive's controlword frame comes before its setpoint frame: who waits
  // for the setpoints of a cycle (a lock-step SYNC clock) has seen the controlword too.
  for (std::size_t i = 0; i < r.sent.size(); ++i) {
    if (r.sent[i].id != 0x302) continue;
    bool setpoint_after = false;
    for (std::size_t j = i + 1; j < r.sent.size() && r.sent[j].id != kSyncId; ++j)
      setpoint_after = setpoint_after || r.sent[j].id == 0x202;
    EXPECT_TRUE(setpoint_after) << "controlword frame " << i << " after the cycle's setpoint";
  }
  r.m->quick_stop_all();
  const std::size_t stop = r.sent.size();
  for (int k = 0; k < 10; ++k) r.step();
  EXPECT_GE(count_id(r.sent, 0x302, stop), 1u);
  EXPECT_EQ(r.drives[1].last_rx.controlword & 0x07, cia402::kCwQuickStop);
}

TEST(Master, Velocity8KeepsTheInhibitTimeWhenServingQueuedSyncs) {
  // A SYNC consumer that fell behind serves the bus's SYNCs in bursts, several at one
  // instant: its controlword frames still leave at least the inhibit time (two periods)
  // apart on the bus.
  Rig r(4);
  MasterConfig c = preset_config(PdoPreset::CspVelocity8, 2 * kMs);
  c.sync_producer = false;
  ASSERT_TRUE(r.m->configure(c)) << r.m->error_text();
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
  ASSERT_TRUE(r.m->enable_all(r.t));
  std::vector<std::uint64_t> at;  // when each controlword frame of drive 2 left
  for (int burst = 0; burst < 60 && !r.m->all_enabled(); ++burst) {
    for (int k = 0; k < 3; ++k) {  // three SYNCs of the bus, served at one instant
      const CanFrame s = make_sync();
      for (auto& d : r.drives) d.on_frame(s, [&](const CanFrame& f) { r.bus.port(1).send(f); });
      r.m->on_frame(s, r.t);
      const std::size_t before = r.sent.size();
      r.step(0);
      for (std::size_t j = before; j < r.sent.size(); ++j)
        if (r.sent[j].id == 0x302) at.push_back(r.t);
    }
    r.step(6 * kMs);  // the bursts' spacing: the three periods they stand for
  }
  ASSERT_TRUE(r.m->all_enabled()) << err(*r.m, 1);
  ASSERT_GE(at.size(), 3u);  // shutdown, switch on, enable operation
  for (std::size_t i = 1; i < at.size(); ++i) EXPECT_GE(at[i] - at[i - 1], 4 * kMs) << "frame " << i;
}

TEST(Master, TorqueFeedbackIsNanWithout0x6077) {
  Rig r(1);
  MasterConfig c = preset_config(PdoPreset::CspVelocity8, 2 * kMs);
  c.drive_count = 1;
  c.drives[0].tpdo[0].map = PdoMapping{};
  c.drives[0].tpdo[0].map.add(0x6041, 0, 16);
  c.drives[0].tpdo[0].map.add(0x6064, 0, 32);
  ASSERT_TRUE(r.m->configure(c)) << r.m->error_text();
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  for (int k = 0; k < 10; ++k) r.step();
  EXPECT_TRUE(std::isnan(r.m->feedback(0).tau_Nm));
  EXPECT_EQ(r.m->feedback(0).state, cia402::State::ReadyToSwitchOn);  // the statusword is mapped
}

TEST(Master, BusLoadCountsTheMappingAndEventDrivenPdosAtTheirWorstCase) {
  // Heartbeats: the master every 50 ms, four drives every 20 ms, 65 bits each.
  const double hb = (2.0 / 50.0 + 4.0 * 2.0 / 20.0) * 65.0;
  Master m;
  ASSERT_TRUE(m.configure(preset_config(PdoPreset::CspTorque8, 2 * kMs))) << m.error_text();
  // SYNC 55 bits, 8 frames of 8 bytes at 135 bits, per 2000 us.
  EXPECT_NEAR(m.load().load, (55.0 + 8.0 * 135.0 + hb) / 2000.0, 1e-12);
  EXPECT_NEAR(m.streaming_load().load, m.load().load, 1e-12);
  EXPECT_LE(m.load().load, 0.70);
  ASSERT_TRUE(m.configure(preset_config(PdoPreset::CspVelocity8, 2 * kMs))) << m.error_text();
  // + 4 controlword frames of 2 bytes (75 bits) at most every other cycle; none while streaming.
  EXPECT_NEAR(m.load().load, (55.0 + 8.0 * 135.0 + 4.0 * 0.5 * 75.0 + hb) / 2000.0, 1e-12);
  EXPECT_NEAR(m.streaming_load().load, (55.0 + 8.0 * 135.0 + hb) / 2000.0, 1e-12);
  EXPECT_LE(m.load().load, 0.70);
  // Without the inhibit time an event-driven RPDO counts once per cycle.
  MasterConfig c = preset_config(PdoPreset::CspVelocity8, 2 * kMs);
  for (std::size_t i = 0; i < 4; ++i) c.drives[i].rpdo[1].inhibit_100us = 0;
  ASSERT_TRUE(m.configure(c));
  EXPECT_NEAR(m.load().load, (55.0 + 8.0 * 135.0 + 4.0 * 75.0 + hb) / 2000.0, 1e-12);
  // An event-driven TPDO needs an inhibit time (the drive's, 0x1800:3).
  c.drives[2].tpdo[0].transmission_type = 255;
  EXPECT_FALSE(m.configure(c));
  EXPECT_NE(std::string(m.error_text()).find("node 3: TPDO1 is event-driven without an inhibit time"),
            std::string::npos)
      << m.error_text();
  c.drives[2].tpdo[0].inhibit_100us = 10;  // at most every 1 ms: two per 2 ms cycle
  ASSERT_TRUE(m.configure(c)) << m.error_text();
  EXPECT_NEAR(m.load().load, (55.0 + 9.0 * 135.0 + 4.0 * 75.0 + hb) / 2000.0, 1e-12);
}

// ---- the boot on request, all drives or none, and the quiet state at the end --------------

TEST(Master, BootOnRequestSendsNothingToTheDrivesBeforeBeginBoot) {
  Rig r(2);
  MasterConfig c = config(cia402::kModeCsp, 2);
  c.boot_on_request = true;
  ASSERT_TRUE(r.m->configure(c));
  for (int k = 0; k < 200; ++k) r.step();
  for (const CanFrame& f : r.sent) {
    EXPECT_NE(f.id, 0x000u) << "NMT before begin_boot()";
    EXPECT_NE(f.id & 0x780, 0x600u) << "SDO before begin_boot()";
  }
  EXPECT_EQ(r.drives[0].nmt(), NmtState::PreOperational);
  r.m->begin_boot(r.t);
  EXPECT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
}

TEST(Master, NoDriveStartsUntilEveryDriveIsConfigured) {
  Rig r(3);
  r.drives[2].answer_nmt = false;  // node 3 is dead: its boot times out after 3 s
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 3)));
  r.run_until([&] { return r.m->status(2).boot == BootStep::Failed; }, 5000);
  ASSERT_EQ(r.m->status(2).boot, BootStep::Failed);
  EXPECT_EQ(r.m->status(0).boot, BootStep::Configured);
  EXPECT_EQ(r.m->status(1).boot, BootStep::Configured);
  for (const CanFrame& f : r.sent)
    if (auto n = parse_nmt(f)) {
      EXPECT_NE(n->cmd, NmtCommand::Start) << "node " << unsigned(n->node) << " was started";
    }
  EXPECT_EQ(r.drives[0].nmt(), NmtState::PreOperational);
  EXPECT_FALSE(r.m->enable(0, r.t));
  // The drive comes back: a new boot starts all three together.
  r.drives[2].answer_nmt = true;
  r.m->begin_boot(r.t);
  EXPECT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 5000)) << err(*r.m, 2);
}

TEST(Master, AbandonBootLeavesEveryDriveNotYetOperationalPreOperational) {
  Rig r(2);
  MasterConfig c = config(cia402::kModeCsp, 2);
  c.boot_on_request = true;
  ASSERT_TRUE(r.m->configure(c));
  r.m->begin_boot(r.t);
  for (int k = 0; k < 10; ++k) r.step();  // in the middle of the SDO configuration
  ASSERT_EQ(r.m->status(0).boot, BootStep::Sdo);
  r.m->abandon_boot();
  for (int k = 0; k < 500; ++k) r.step();
  EXPECT_EQ(r.m->status(0).boot, BootStep::Idle);
  EXPECT_EQ(r.drives[0].nmt(), NmtState::PreOperational);
  EXPECT_EQ(r.drives[1].nmt(), NmtState::PreOperational);
  for (const CanFrame& f : r.sent)
    if (auto n = parse_nmt(f)) {
      EXPECT_NE(n->cmd, NmtCommand::Start);
    }
}

TEST(Master, QuiesceDisablesDisarmsTheConsumerAndGoesPreOperational) {
  Rig r(2);
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 2)));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000));
  ASSERT_TRUE(r.m->enable_all(r.t));
  ASSERT_TRUE(r.run_until([&] { return r.m->all_enabled(); }, 200));
  EXPECT_EQ(r.drives[0].od_.at({0x1016, 1}), (127u << 16) | 300u);  // armed by the boot
  r.m->quiesce(r.t);
  EXPECT_FALSE(r.m->enable(0, r.t));  // nothing enables once quiescing
  ASSERT_TRUE(r.run_until([&] { return r.m->quiesce_done(); }, 1000));
  for (int k = 0; k < 3; ++k) r.step();  // the last NMT frame reaches the drives
  for (std::size_t i = 0; i < 2; ++i) {
    const QuietReport& q = r.m->status(i).quiet;
    EXPECT_TRUE(q.heard && q.enabled_here && q.disabled && q.consumer_off && q.preoperational) << i;
    EXPECT_EQ(r.drives[i].od_.at({0x1016, 1}), 0u);
    EXPECT_EQ(r.drives[i].nmt(), NmtState::PreOperational);
    EXPECT_EQ(r.drives[i].state(), cia402::State::ReadyToSwitchOn);
  }
  // Order on the wire for node 1: the disable controlword, then 0x1016:1 = 0, then NMT pre-operational.
  std::size_t disable_at = 0, sdo_at = 0, preop_at = 0;
  for (std::size_t k = 0; k < r.sent.size(); ++k) {
    const CanFrame& f = r.sent[k];
    if (f.id == 0x201 && f.data[0] == 0x06 && disable_at == 0) disable_at = k;
    if (f.id == 0x601 && f.data[0] == 0x23 && f.data[1] == 0x16 && f.data[2] == 0x10 && f.data[3] == 1 && f.data[4] == 0)
      sdo_at = k;
    if (auto n = parse_nmt(f); n && n->cmd == NmtCommand::PreOperational && n->node == 1) preop_at = k;
  }
  EXPECT_GT(disable_at, 0u);
  EXPECT_GT(sdo_at, disable_at);
  EXPECT_GT(preop_at, sdo_at);
}

TEST(Master, QuiesceLeavesADriveNeverHeardAlone) {
  Rig r(2);
  r.drives[1].answer_nmt = false;
  r.drives[1].heartbeat_enabled = false;
  MasterConfig c = config(cia402::kModeCsp, 2);
  c.boot_on_request = true;
  ASSERT_TRUE(r.m->configure(c));
  r.m->quiesce(r.t);
  ASSERT_TRUE(r.run_until([&] { return r.m->quiesce_done(); }, 1000));
  EXPECT_FALSE(r.m->status(1).quiet.heard);
  EXPECT_FALSE(r.m->status(1).quiet.preoperational);
  for (const CanFrame& f : r.sent) EXPECT_NE(f.id, 0x602u) << "SDO to a drive never heard";
}

// ---- what the boot writes and reads beyond the PDOs

TEST(Master, BootWritesTheSafetyReactionsAndTheCyclePeriod) {
  Rig r(2);
  MasterConfig c = config(cia402::kModeCsp, 2);
  c.drives[0].max_torque_Nm = 25.4;  // through gear 10 at 1.27 N m rated (read at boot): 2000 per mille
  c.drives[1].abort_connection_option.reset();  // leave the drive's own
  c.drives[1].quick_stop_option = 6;
  c.drives[1].write_cycle_period = false;
  ASSERT_TRUE(r.m->configure(c)) << r.m->error_text();
  ASSERT_TRUE(r.run_until([&] { return r.m->all_operational(); }, 1000)) << err(*r.m, 0);
  const FakeDrive& a = r.drives[0];
  EXPECT_EQ(a.od_.at({0x6007, 0}), 3u);  // quick stop on a lost connection
  EXPECT_EQ(a.od_.at({0x605A, 0}), 2u);
  EXPECT_EQ(a.od_.at({0x6072, 0}), 2000u);
  EXPECT_EQ(a.od_.at({0x1006, 0}), 4000u);  // the 4 ms cycle in us
  // In order, after 0x6060 and before the PDOs.
  std::vector<std::uint16_t> order;
  for (const auto& w : a.writes) order.push_back(w.first);
  ASSERT_GE(order.size(), 6u);
  EXPECT_EQ(std::vector<std::uint16_t>(order.begin(), order.begin() + 6),
            (std::vector<std::uint16_t>{0x6060, 0x6007, 0x605A, 0x6072, 0x1006, 0x1400}));
  const FakeDrive& b = r.drives[1];
  EXPECT_EQ(b.od_.at({0x6007, 0}), 1u);  // untouched: the drive's default
  EXPECT_EQ(b.od_.at({0x605A, 0}), 6u);
  EXPECT_EQ(b.od_.at({0x6072, 0}), 1000u);  // no max_torque configured
  EXPECT_EQ(b.od_.at({0x1006, 0}), 0u);
  EXPECT_EQ(r.m->status(0).device_type, 0x00020192u);
  EXPECT_STREQ(r.m->status(0).device_name.data(), "");  // 0x1008 absent: not an error
  EXPECT_EQ(r.m->status(0).error.kind, DriveErrorKind::None);
}

TEST(Master, ADeviceOfAnotherProfileIsRefused) {
  Rig r(2);
  r.drives[1].od_[{0x1000, 0}] = 0x00040191;  // CiA 401, I/O module
  ASSERT_TRUE(r.m->configure(config(cia402::kModeCsp, 2)));
  r.run_until([&] { return r.m->status(1).boot == BootStep::Failed && r.m->status(0).boot == BootStep::Configured; },
              1000);
  EXPECT_EQ(r.m->status(1).boot, BootStep::Failed);
  EXPECT_EQ(r.m->status(1).error.kind, DriveErrorKind::DeviceTypeMismatch);
  EXPECT_EQ(err(*r.m, 1),
            "node 2: device type 0x1000 is 0x00040191: device profile 401, not CiA 402 (402 in the low 16 bits); "
            "nothing enabled");
  EXPECT_EQ(r.drives[1].od_.at({0x6060, 0}), 0u);  // nothing written after it
  EXPECT_EQ(r.m->status(0).boot, BootStep::Configured);  // the healthy one is not started alone
  EXPECT_EQ(r.drives[0].nmt(), NmtState::PreOperational);
  EXPECT_FALSE(r.m->enable(1, r.t));
  // A drive without 0x1000 (mandatory in CiA 301) is refused too, naming the abort.
  Rig q(1);
  q.drives[0].od_.erase({0x1000, 0});
  ASSERT_TRUE(q.m->configure(config(cia402::kModeCsp, 1)));
  q.run_until([&] { return q.m->status(0).boot == BootStep::Failed; }, 1000);
  EXPECT_EQ(err(*q.m, 0),
            "node 1: SDO read 0x1000:00 aborted: 0x06020000 object does not exist in the object dictionary");
}
