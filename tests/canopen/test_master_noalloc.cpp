// The master's cyclic path allocates nothing: set_setpoint(), poll() (SYNC, RPDOs from the
// PDO plan, event-driven ones included, CiA 402 driver, heartbeats, SDO client), on_frame()
// (TPDOs, heartbeats, EMCY) and feedback() (with the velocity estimate), counted with the
// allocation hooks of the rt layer, for the PDO presets.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "delta/canopen/master.hpp"
#include "delta/rt/alloc_guard.hpp"
#include "fake_drive.hpp"

using namespace delta::canopen;

namespace {
/// The cycle with PDO layout `p` (csp_velocity8: the event-driven controlword; csp_torque8
/// and csp_velocity8: the velocity estimated from positions).
void cyclic_path_does_not_allocate(PdoPreset p) {
  ASSERT_TRUE(delta::rt::alloc_hooks_installed());
  MasterConfig c;
  c.cycle_period_ns = 4'000'000;
  c.heartbeat_period_ms = 50;
  c.drive_count = 4;
  for (std::size_t i = 0; i < 4; ++i) {
    c.drives[i] = default_drive_config(static_cast<std::uint8_t>(i + 1), cia402::kModeCsp);
    c.drives[i].scaling.gear_ratio = 10.0;
    c.drives[i].producer_heartbeat_ms = 20;
    c.drives[i].set_pdo_layout(pdo_preset_layout(p, false, c.cycle_period_ns));
  }
  auto m = std::make_unique<Master>();
  ASSERT_TRUE(m->configure(c)) << m->error_text();
  std::vector<test::FakeDrive> drives;
  for (std::uint8_t n = 1; n <= 4; ++n) drives.emplace_back(n);
  std::vector<CanFrame> to_master;
  to_master.reserve(1024);
  auto out = std::make_unique<FrameSink>();
  std::uint64_t t = 0, allocations = 0;
  for (int k = 0; k < 3000; ++k) {
    t += 1'000'000;
    {
      delta::rt::NoAllocScope scope;
      for (const CanFrame& f : to_master) m->on_frame(f, t);
      if (m->all_operational() && !m->all_enabled() && k % 50 == 0) m->enable_all(t);
      for (std::size_t i = 0; i < 4; ++i) m->set_setpoint(i, JointSetpoint{0.1 + 1e-5 * k, 0.2, 1.5});
      out->clear();
      m->poll(t, *out);
      for (std::size_t i = 0; i < 4; ++i) (void)m->feedback(i);
      allocations += scope.allocations();
    }
    to_master.clear();
    for (const CanFrame& f : *out)
      for (auto& d : drives) d.on_frame(f, [&](const CanFrame& g) { to_master.push_back(g); });
    for (auto& d : drives) d.tick(t, [&](const CanFrame& g) { to_master.push_back(g); });
    if (k == 2000) drives[3].fault(0x8611, 0x20, [&](const CanFrame& g) { to_master.push_back(g); });
  }
  EXPECT_TRUE(m->all_operational());
  EXPECT_TRUE(m->status(3).has_emcy);
  EXPECT_EQ(m->status(0).state, cia402::State::OperationEnabled);
  EXPECT_EQ(allocations, 0u);
}
}  // namespace

TEST(MasterNoAlloc, CyclicPathDoesNotAllocate) { cyclic_path_does_not_allocate(PdoPreset::CspOffsets); }
TEST(MasterNoAlloc, CyclicPathDoesNotAllocateWithTorque8) { cyclic_path_does_not_allocate(PdoPreset::CspTorque8); }
TEST(MasterNoAlloc, CyclicPathDoesNotAllocateWithVelocity8) { cyclic_path_does_not_allocate(PdoPreset::CspVelocity8); }
