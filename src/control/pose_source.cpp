#include "delta/control/pose_source.hpp"

namespace delta::control {

bool TrajectoryPoseSource::sample(std::uint64_t j, PoseMessage& out) const noexcept {
  if (j >= samples_.size()) return false;
  out.counter = static_cast<std::uint16_t>(j & 0xFFFFu);
  out.has_velocity = has_v_;
  out.has_acceleration = has_a_;
  out.sample = samples_[static_cast<std::size_t>(j)];
  if (!has_v_) {
    out.sample.pd.setZero();
    out.sample.phid = 0.0;
  }
  if (!has_a_) {
    out.sample.pdd.setZero();
    out.sample.phidd = 0.0;
  }
  return true;
}

bool TestTrajectorySource::sample(std::uint64_t j, PoseMessage& out) const noexcept {
  if (j >= n_) return false;
  out.counter = static_cast<std::uint16_t>(j & 0xFFFFu);
  out.has_velocity = true;
  out.has_acceleration = true;
  out.sample = model::test_trajectory(t0_ + static_cast<double>(j) * period_);
  return true;
}

bool PickPlaceSource::sample(std::uint64_t j, PoseMessage& out) const noexcept {
  if (j >= n_) return false;
  out.counter = static_cast<std::uint16_t>(j & 0xFFFFu);
  out.has_velocity = true;
  out.has_acceleration = true;
  const double t = t0_ + static_cast<double>(j) * period_;
  out.sample = model::pick_place(shape_, t);
  return true;
}

std::vector<model::CartesianSample> sample_test_trajectory(double period, double t0,
                                                           double duration) {
  std::vector<model::CartesianSample> v;
  const TestTrajectorySource src(period, t0, duration);
  v.reserve(static_cast<std::size_t>(src.size()));
  PoseMessage m;
  for (std::uint64_t j = 0; src.sample(j, m); ++j) v.push_back(m.sample);
  return v;
}

}  // namespace delta::control
