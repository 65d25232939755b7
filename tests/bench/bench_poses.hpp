#pragma once
// What the benchmarks of this directory (one binary, delta_bench) share: the robot, and
// the poses they cycle through, 1000 samples of the report's 10 s test trajectory
// (50)-(52) at t = 0.01 k + 0.001 s, so that branch predictors and caches see a
// realistic mix; and those poses' kinematics for the benchmarks that start from them.
// Each is built once, on first use, outside the timed loops.
#include <vector>

#include "delta/model/kinematics.hpp"
#include "delta/model/params.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::bench {

inline const model::Params& params() {
  static const model::Params P = model::default_params();
  return P;
}

inline const std::vector<model::CartesianSample>& poses() {
  static const std::vector<model::CartesianSample> s = [] {
    std::vector<model::CartesianSample> v;
    for (int k = 0; k < 1000; ++k) v.push_back(model::test_trajectory(0.01 * k + 0.001));
    return v;
  }();
  return s;
}

/// The kinematics of one cycle: inverse kinematics (q, Jacobian), then qd (15) and qdd (16).
inline model::Status cycle_kinematics(const model::Params& P, const model::CartesianSample& s, model::KinData& kd) {
  model::Status st = model::inverse_kinematics(P, s.p, kd);
  if (st.ok()) st = model::differential_kinematics(P, s.pd, s.pdd, kd);
  return st;
}

/// cycle_kinematics() of every pose of poses(), in the same order.
inline const std::vector<model::KinData>& pose_kinematics() {
  static const std::vector<model::KinData> k = [] {
    const auto& s = poses();
    std::vector<model::KinData> v(s.size());
    for (std::size_t i = 0; i < s.size(); ++i) cycle_kinematics(params(), s[i], v[i]);
    return v;
  }();
  return k;
}

}  // namespace delta::bench
