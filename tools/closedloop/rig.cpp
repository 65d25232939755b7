#include "rig.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "delta/canopen/cia402.hpp"
#include "delta/model/dynamics.hpp"

namespace delta::closedloop {

std::array<sim::drives::DriveParams, 4> bench_drives(const node::NodeConfig& cfg, double rate_hz, double payload,
                                                    const model::Vec3& p0, double J_phi, double bandwidth) {
  return bench_drives(cfg, cfg.robot.params, rate_hz, payload, p0, J_phi, bandwidth);
}

sim::mujoco::DeltaPlantOptions plant_options(const model::Params& robot) {
  sim::mujoco::DeltaPlantOptions o;
  o.viscous = robot.raw.friction.viscous;
  o.coulomb = robot.raw.friction.coulomb;
  o.smoothing = robot.raw.friction.smoothing;
  return o;
}

std::array<sim::drives::DriveParams, 4> bench_drives(const node::NodeConfig& cfg, const model::Params& P,
                                                    double rate_hz, double payload, const model::Vec3& p0, double J_phi,
                                                    double bandwidth) {
  model::KinData kd;
  model::Mat3 M;
  model::Vec3 h;
  const bool ok = model::inverse_kinematics(P, p0, kd).ok() &&
                  model::differential_kinematics(P, model::Vec3::Zero(), model::Vec3::Zero(), kd).ok() &&
                  model::joint_space_model(P, model::mass_model(P, model::Reduction::Full, payload, p0), kd, M, h).ok();
  if (!ok) throw std::runtime_error("start pose: no joint-space model");
  std::array<sim::drives::DriveParams, 4> p{};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& sc = cfg.master.drives[i].scaling;
    p[i].node_id = cfg.master.drives[i].node_id;
    p[i].cycle_period_s = 1e-9 * static_cast<double>(cfg.master.cycle_period_ns);
    p[i].gear_ratio = sc.gear_ratio;
    p[i].counts_per_rev = sc.counts_per_rev;
    p[i].direction = sc.direction;
    if (sc.rated_torque_mNm > 0) p[i].rated_torque_mNm = static_cast<std::uint32_t>(std::lround(sc.rated_torque_mNm));
    p[i].internal_rate_hz = rate_hz;
    const double J = i < 3 ? M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)) : J_phi;
    p[i].kv_velocity = bandwidth * J / (sc.gear_ratio * sc.gear_ratio);
  }
  return p;
}

bool drives_powered(sim::drives::DriveSet& set) {
  for (std::size_t i = 0; i < set.size(); ++i) {
    const auto s = set.drive(i).state();
    if (s != canopen::cia402::State::OperationEnabled && s != canopen::cia402::State::QuickStopActive) return false;
  }
  return true;
}

}  // namespace delta::closedloop
