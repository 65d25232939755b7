#pragma once
// Test rig of the node: the robot and node configuration parsed from YAML text (the
// shipped robot sections plus test settings), the node on port 0 of a loopback bus and
// four simulated CiA 402 drives (sim layer, lock-step: the motion advances one period
// per SYNC) on port 1, on a simulated clock.
//
// The plant behind the drives is the controller's own rigid-body model (joint-space
// M(q), h(q, qd) of the three cranks, Theta_Tphi for the fourth axis), integrated with
// semi-implicit Euler at the drives' substep, with a holding brake applied while any
// drive is neither in operation enabled nor quick-stopping: so computed torque meets the plant it
// models and tracking errors measure the loop, the bus and the scaling, not model error.
// Or (Rig::whole_brake false) a holding brake per axis, driven by each drive
// (DriveParams::brake): a braked axis stands still, the others move with it held.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "config_test_util.hpp"
#include "delta/io/loopback.hpp"
#include "delta/node/config.hpp"
#include "delta/node/node.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/drives/plant.hpp"

namespace delta::node::test {

/// robot/model sections of config/delta.yaml + `node_part`.
inline NodeConfig make_config(const std::string& node_part) {
  return read_node_config(config::parse_string(robot_part() + node_part, "rig.yaml"));
}

/// The delta robot's joint-space model as a plant (cranks coupled, phi separate).
class ModelPlant final : public sim::drives::Plant {
 public:
  ModelPlant(const model::Params& P, double payload, const model::Vec4& q0) : P_(P), payload_(payload) {
    a_.q = q0;
    a_.qd.setZero();
    theta_phi_ = model::mass_model(P, model::Reduction::Full, payload, model::Vec3(0, 0, -0.7)).Theta_Tphi;
  }
  [[nodiscard]] std::size_t axes() const noexcept override { return 4; }
  void step(double dt, const double* tau) noexcept override {
    if (brake_) {  // a holding brake: nothing moves while the drives are off
      a_.qd.setZero();
      return;
    }
    model::Mat3 M;
    model::Vec3 h;
    if (!control::actual_joint_model(P_, model::Reduction::Full, payload_, a_, kd_, M, h).ok()) {
      ++failures_;
      return;
    }
    model::Vec3 rhs = model::Vec3(tau[0], tau[1], tau[2]) - h;
    // A braked crank: qdd = 0 (its row and column out of the system, the others as coupled).
    for (int j = 0; j < 3; ++j)
      if (axis_brake_[static_cast<std::size_t>(j)]) {
        M.row(j).setZero();
        M.col(j).setZero();
        M(j, j) = 1.0;
        rhs[j] = 0.0;
      }
    const model::Vec3 qdd = M.ldlt().solve(rhs);
    a_.qd.head<3>() += dt * qdd;
    a_.q.head<3>() += dt * a_.qd.head<3>();
    a_.qd[3] = axis_brake_[3] ? 0.0 : a_.qd[3] + dt * tau[3] / theta_phi_;
    a_.q[3] += dt * a_.qd[3];
  }
  bool set_brake(std::size_t axis, bool engaged) noexcept override {
    if (axis >= 4) return false;
    axis_brake_[axis] = engaged;
    if (engaged) a_.qd[static_cast<Eigen::Index>(axis)] = 0.0;
    return true;
  }
  [[nodiscard]] sim::drives::JointState joint(std::size_t i) const noexcept override {
    const auto k = static_cast<Eigen::Index>(i);
    return {a_.q[k], a_.qd[k]};
  }
  [[nodiscard]] std::uint64_t failures() const { return failures_; }
  void hold(bool on) { brake_ = on; }

 private:
  const model::Params& P_;
  double payload_;
  double theta_phi_ = 1e-3;
  control::JointState a_;
  model::KinData kd_{};
  std::uint64_t failures_ = 0;
  bool brake_ = true;
  std::array<bool, 4> axis_brake_{};
};

inline model::Vec4 joints_at(const model::Params& P, const model::CartesianSample& s) {
  model::KinData kd;
  EXPECT_TRUE(model::inverse_kinematics(P, s.p, kd).ok());
  model::Vec4 q;
  q << kd.q, s.phi;
  return q;
}

struct Rig {
  NodeConfig cfg;
  io::LoopbackBus bus{2, 1024};
  std::unique_ptr<ModelPlant> plant;
  std::array<sim::drives::DriveParams, 4> params{};
  std::unique_ptr<sim::drives::DriveSet> set;
  std::unique_ptr<Node> node;
  std::uint64_t t = 1'000'000'000;  ///< simulated clock [ns]
  std::uint64_t period = 0;
  std::vector<control::SupervisorState> states;  ///< state sequence (changes only)
  bool whole_brake = true;  ///< the whole robot held until every drive is powered (else per-axis brakes)

  /// `start` = the pose the robot rests at; `tweak` edits the drive parameters.
  template <typename Tweak>
  Rig(const std::string& yaml, const model::CartesianSample& start, Tweak tweak) : cfg(make_config(yaml)) {
    period = static_cast<std::uint64_t>(cfg.master.cycle_period_ns);
    plant = std::make_unique<ModelPlant>(cfg.robot.params, cfg.control.payload, joints_at(cfg.robot.params, start));
    for (std::size_t i = 0; i < 4; ++i) {
      auto& p = params[i];
      p.node_id = cfg.master.drives[i].node_id;
      p.cycle_period_s = 1e-9 * static_cast<double>(period);
      p.gear_ratio = cfg.master.drives[i].scaling.gear_ratio;
      p.counts_per_rev = cfg.master.drives[i].scaling.counts_per_rev;
      p.direction = cfg.master.drives[i].scaling.direction;
      tweak(i, p);
    }
    set = std::make_unique<sim::drives::DriveSet>(bus.port(1), *plant, params.data(), 4, sim::drives::Advance::LockStep);
    node = std::make_unique<Node>(cfg, bus.port(0));
    std::string err;
    EXPECT_TRUE(node->configure(err)) << err;
    set->start(static_cast<std::int64_t>(t));
    states.push_back(node->state());
  }
  Rig(const std::string& yaml, const model::CartesianSample& start)
      : Rig(yaml, start, [](std::size_t, sim::drives::DriveParams&) {}) {}

  /// One period: the node's cycle, then the drives handle what it sent.
  CycleReport step() {
    bool powered = true;
    for (std::size_t i = 0; i < 4; ++i) {
      const auto s = set->drive(i).state();
      powered = powered && (s == canopen::cia402::State::OperationEnabled || s == canopen::cia402::State::QuickStopActive);
    }
    plant->hold(whole_brake && !powered);
    const CycleReport r = node->cycle(t);
    set->poll(static_cast<std::int64_t>(t));
    if (r.state != states.back()) states.push_back(r.state);
    t += period;
    return r;
  }
  template <typename P>
  bool run_until(P p, int max_cycles) {
    for (int k = 0; k < max_cycles && !p(); ++k) step();
    return p();
  }
  bool reach(control::SupervisorState s, int max_cycles) {
    return run_until([&] { return node->state() == s; }, max_cycles);
  }
};

}  // namespace delta::node::test
