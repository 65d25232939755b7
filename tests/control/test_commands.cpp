// Operator commands in every supervisor state: what each does and what the cycle says it
// did (CycleOutput::outcome, control/commands.hpp). A stop during the boot or while
// enabling keeps the robot from moving; start in fault and reset while running say
// that they change nothing. The payload belief ramps to a new value.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "control_rig.hpp"

using namespace delta;
using namespace delta::control;
using namespace delta::control::test;
using O = CommandOutcome;
using S = SupervisorState;

namespace {

constexpr double kDt = 2e-3;

enum class Cmd { Start, Stop, Reset, Shutdown };

/// A rig brought to state `s` (streaming the test trajectory where it moves).
struct StateRig : Rig {
  const TestTrajectorySource src{kDt, 0.0, 2.0};
  std::uint64_t j = 0;

  explicit StateRig(S s) {
    make();
    set_actual(joints_at(P, sample0()), Vec4::Zero(), State::SwitchOnDisabled);
    step();
    if (s == S::Idle) return;
    in.cmd.start = true;
    step();
    if (s == S::Booting) return;
    in.bus_ready = true;
    step();
    if (s == S::Enabling) return;
    set_actual(joints_at(P, sample0()), Vec4::Zero(), State::OperationEnabled);
    step();
    EXPECT_EQ(out.state, S::Running);
    for (int k = 0; k < 50; ++k) cycle();
    if (s == S::Running) return;
    if (s == S::Fault) {
      in.drives[2].state = State::Fault;
      cycle();
      in.drives[2].state = State::SwitchOnDisabled;
      EXPECT_EQ(out.state, S::Fault);
      return;
    }
    in.cmd.stop = true;
    cycle();
    EXPECT_EQ(out.state, S::Stopping);
    if (s == S::Stopping) return;
    for (int k = 0; k < 1000 && out.state == S::Stopping; ++k) cycle();
    EXPECT_EQ(out.state, S::Stopped);
  }
  [[nodiscard]] model::CartesianSample sample0() const {
    PoseMessage m;
    src.sample(0, m);
    return m.sample;
  }
  void cycle() {
    send_pose(src, j++);
    step();
    plant_follows();
  }
  /// One cycle with the command; its outcome.
  O apply(Cmd what) {
    in.cmd.start = what == Cmd::Start;
    in.cmd.stop = what == Cmd::Stop;
    in.cmd.reset = what == Cmd::Reset;
    in.cmd.shutdown = what == Cmd::Shutdown;
    cycle();
    switch (what) {
      case Cmd::Start: return out.outcome.start;
      case Cmd::Stop:
      case Cmd::Shutdown: return out.outcome.stop;
      case Cmd::Reset: return out.outcome.reset;
    }
    return O::None;
  }
};

struct Case {
  S state;
  Cmd cmd;
  O outcome;
  S after;
};

}  // namespace

TEST(Commands, EveryCommandInEveryStateSaysWhatItDid) {
  const Case cases[] = {
      {S::Idle, Cmd::Start, O::Starting, S::Booting},
      {S::Idle, Cmd::Stop, O::NothingToStop, S::Idle},
      {S::Idle, Cmd::Reset, O::NoFault, S::Idle},
      {S::Booting, Cmd::Start, O::AlreadyStarting, S::Booting},
      {S::Booting, Cmd::Stop, O::BootAbandoned, S::Idle},
      {S::Booting, Cmd::Shutdown, O::BootAbandoned, S::Idle},
      {S::Booting, Cmd::Reset, O::NoFault, S::Booting},
      {S::Enabling, Cmd::Start, O::AlreadyStarting, S::Enabling},
      {S::Enabling, Cmd::Stop, O::EnableAbandoned, S::Idle},
      {S::Enabling, Cmd::Reset, O::NoFault, S::Enabling},
      {S::Running, Cmd::Start, O::AlreadyRunning, S::Running},
      {S::Running, Cmd::Stop, O::Stopping, S::Stopping},
      {S::Running, Cmd::Reset, O::NoFault, S::Running},
      {S::Stopping, Cmd::Start, O::StartWhileStopping, S::Stopping},
      {S::Stopping, Cmd::Stop, O::AlreadyStopping, S::Stopping},
      {S::Stopping, Cmd::Reset, O::NoFault, S::Stopping},
      {S::Stopped, Cmd::Start, O::Resuming, S::Running},
      {S::Stopped, Cmd::Stop, O::AlreadyStopped, S::Stopped},
      {S::Stopped, Cmd::Reset, O::NoFault, S::Stopped},
      {S::Fault, Cmd::Start, O::StartInFault, S::Fault},
      {S::Fault, Cmd::Stop, O::StopInFault, S::Fault},
      {S::Fault, Cmd::Reset, O::ResetDone, S::Idle},
  };
  for (const Case& c : cases) {
    StateRig r(c.state);
    ASSERT_EQ(r.out.state, c.state) << state_name(c.state);
    const O o = r.apply(c.cmd);
    EXPECT_EQ(o, c.outcome) << state_name(c.state) << " cmd " << static_cast<int>(c.cmd) << ": " << outcome_text(o);
    EXPECT_EQ(r.out.state, c.after) << state_name(c.state) << " cmd " << static_cast<int>(c.cmd);
    // Only the command given has an outcome.
    if (c.cmd != Cmd::Start) {
      EXPECT_EQ(r.out.outcome.start, O::None);
    }
    if (c.cmd != Cmd::Reset) {
      EXPECT_EQ(r.out.outcome.reset, O::None);
    }
  }
}

TEST(Commands, OkAndRefusedFollowTheRule) {
  // refused = nothing changed and the command's aim is not reached
  for (O o : {O::StartWhileStopping, O::StartInFault, O::StartShuttingDown, O::StartOverridden, O::ResetRefused})
    EXPECT_FALSE(outcome_ok(o)) << outcome_text(o);
  for (O o : {O::Starting, O::AlreadyStarting, O::AlreadyRunning, O::Resuming, O::NothingToStop, O::BootAbandoned,
              O::EnableAbandoned, O::Stopping, O::AlreadyStopping, O::AlreadyStopped, O::StopInFault, O::NoFault,
              O::ResetDone})
    EXPECT_TRUE(outcome_ok(o)) << outcome_text(o);
  EXPECT_STREQ(outcome_word(O::Stopping), "stopping");
  EXPECT_STREQ(outcome_word(O::StartInFault), "refused");
}

TEST(Commands, StopWhileBootingKeepsTheRobotFromMoving) {
  // The stop comes during the boot; the bus becomes ready right after: no drive is ever
  // commanded to enable, the supervisor stays idle.
  StateRig r(S::Booting);
  EXPECT_EQ(r.apply(Cmd::Stop), O::BootAbandoned);
  r.in.bus_ready = true;
  for (int k = 0; k < 50; ++k) {
    r.cycle();
    ASSERT_EQ(r.out.state, S::Idle) << k;
    expect_all_commands(r.out, DriveCommand::Disable);
  }
}

TEST(Commands, StopWhileEnablingDisablesAndNeverRuns) {
  StateRig r(S::Enabling);
  EXPECT_EQ(r.apply(Cmd::Stop), O::EnableAbandoned);
  // the drives report enabled a cycle later (they were on their way): still nothing runs
  r.set_actual(joints_at(r.P, r.sample0()), Vec4::Zero(), State::OperationEnabled);
  for (int k = 0; k < 50; ++k) {
    r.cycle();
    ASSERT_EQ(r.out.state, S::Idle) << k;
    expect_all_commands(r.out, DriveCommand::Disable);
    EXPECT_FALSE(r.out.setpoints_active);
  }
}

TEST(Commands, ResetWhileADriveIsUnheardIsRefused) {
  StateRig r(S::Fault);
  r.in.drives[1].heartbeat_ok = false;
  EXPECT_EQ(r.apply(Cmd::Reset), O::ResetRefused);
  EXPECT_EQ(r.out.state, S::Fault);
  r.in.drives[1].heartbeat_ok = true;
  EXPECT_EQ(r.apply(Cmd::Reset), O::ResetDone);
  EXPECT_EQ(r.out.state, S::Idle);
}

TEST(Commands, StopInTheSameCycleAsStartWins) {
  StateRig r(S::Idle);
  r.in.cmd.start = true;
  r.in.cmd.stop = true;
  r.cycle();
  EXPECT_EQ(r.out.outcome.start, O::StartOverridden);
  EXPECT_EQ(r.out.outcome.stop, O::NothingToStop);
  EXPECT_EQ(r.out.state, S::Idle);
}

TEST(RateLimitedValue, MovesAtMostRateTimesDtAndSettles) {
  RateLimitedValue v(0.5, 20.0);
  v.set_target(16.0);
  EXPECT_DOUBLE_EQ(v.value(), 0.5);
  EXPECT_NEAR(v.time_to_target(), 15.5 / 20.0, 1e-12);
  int steps = 0;
  double prev = v.value();
  while (v.value() != 16.0 && steps < 10000) {
    const double x = v.step(kDt);
    EXPECT_LE(std::abs(x - prev), 20.0 * kDt * (1 + 1e-12));
    prev = x;
    ++steps;
  }
  EXPECT_EQ(v.value(), 16.0);
  EXPECT_EQ(steps, static_cast<int>(std::ceil(15.5 / (20.0 * kDt) - 1e-9)));
  v.set_target(1.0);  // and down again
  v.step(kDt);
  EXPECT_NEAR(v.value(), 16.0 - 0.04, 1e-12);
  RateLimitedValue step(0.5, 0.0);  // rate 0: no ramp
  step.set_target(16.0);
  EXPECT_EQ(step.step(kDt), 16.0);
}

namespace {

/// Running and holding at rest (no pose source: the hold target); returns the largest
/// change of crank 1's feedforward torque between two cycles after a payload change to
/// `kg`, and the torque at the end.
std::pair<double, double> payload_change(double rate, double kg, int cycles) {
  Rig r;
  r.cfg.payload_rate = rate;
  r.cfg.payload = 0.5;
  r.make();
  model::CartesianSample home;
  home.p = Vec3(0.0, 0.0, -0.7556);
  r.bring_up(joints_at(r.P, home));
  for (int k = 0; k < 5; ++k) {
    r.step();
    r.plant_follows();
  }
  double prev = r.out.diag.target.tau_ff[0];
  EXPECT_TRUE(r.c->set_payload(kg));
  double worst = 0.0;
  for (int k = 0; k < cycles; ++k) {
    r.step();
    r.plant_follows();
    const double t = r.out.diag.target.tau_ff[0];
    worst = std::max(worst, std::abs(t - prev));
    prev = t;
  }
  EXPECT_EQ(r.c->payload(), kg);
  return {worst, prev};
}

}  // namespace

TEST(PayloadRamp, APayloadChangeRampsTheTorqueInsteadOfSteppingIt) {
  // Without a ramp the 0.5 -> 16 kg change is one step of the feedforward (about 19 N m).
  const auto [step, tau_step] = payload_change(0.0, 16.0, 10);
  EXPECT_GT(step, 15.0);
  // At 20 kg/s the belief needs 388 cycles of 2 ms: each cycle's torque change is that
  // step divided by the cycles, within rounding; it ends at the same torque.
  const int n = static_cast<int>(std::ceil(15.5 / (20.0 * kDt)));
  const auto [ramp, tau_ramp] = payload_change(20.0, 16.0, n + 10);
  EXPECT_LT(ramp, 1.01 * step / (15.5 / (20.0 * kDt)));
  EXPECT_NEAR(tau_ramp, tau_step, 1e-9 * std::abs(tau_step));
}
