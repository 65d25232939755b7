#pragma once
// Pose sources the node reads itself instead of the bus: a trajectory loaded before
// start (a vector of samples, read by index, no allocation after loading), the
// report's test trajectory (50)-(52) and the pick-and-place cycle (model/pick_place.hpp). Sample j is the target for the (j+1)-th SYNC
// after the start of the motion.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "delta/control/pose_frames.hpp"
#include "delta/model/pick_place.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::control {

class PoseSource {
 public:
  virtual ~PoseSource() = default;
  /// Fills `out` with sample j; false when j is past the end. Never allocates.
  virtual bool sample(std::uint64_t j, PoseMessage& out) const noexcept = 0;
  /// Number of samples (UINT64_MAX for an endless source).
  [[nodiscard]] virtual std::uint64_t size() const noexcept = 0;
};

/// Samples loaded before start. The counter of sample j is j mod 65536.
class TrajectoryPoseSource final : public PoseSource {
 public:
  TrajectoryPoseSource() = default;
  /// `has_velocity` / `has_acceleration`: whether the file gave derivatives (if not,
  /// the controller differentiates the positions).
  explicit TrajectoryPoseSource(std::vector<model::CartesianSample> samples,
                                bool has_velocity = true, bool has_acceleration = true)
      : samples_(std::move(samples)), has_v_(has_velocity), has_a_(has_acceleration) {}

  bool sample(std::uint64_t j, PoseMessage& out) const noexcept override;
  [[nodiscard]] std::uint64_t size() const noexcept override { return samples_.size(); }
  [[nodiscard]] const std::vector<model::CartesianSample>& samples() const { return samples_; }

 private:
  std::vector<model::CartesianSample> samples_;
  bool has_v_ = true;
  bool has_a_ = true;
};

/// The test trajectory evaluated on the fly: sample j = test_trajectory(t0 + j period),
/// for j * period <= duration.
class TestTrajectorySource final : public PoseSource {
 public:
  explicit TestTrajectorySource(double period, double t0 = 0.0,
                                double duration = model::kTestTrajectoryDuration)
      : period_(period), t0_(t0), n_(static_cast<std::uint64_t>(duration / period + 1e-9) + 1) {}
  bool sample(std::uint64_t j, PoseMessage& out) const noexcept override;
  [[nodiscard]] std::uint64_t size() const noexcept override { return n_; }

 private:
  double period_;
  double t0_;
  std::uint64_t n_;
};

/// The pick-and-place cycle evaluated on the fly: sample j = pick_place(shape, t0 + j period),
/// for j * period <= duration. Starts at rest at the pick point when t0 is a multiple of
/// the cycle (or inside a dwell).
class PickPlaceSource final : public PoseSource {
 public:
  PickPlaceSource(const model::PickPlaceShape& shape, double period, double t0, double duration)
      : shape_(shape), period_(period), t0_(t0), n_(static_cast<std::uint64_t>(duration / period + 1e-9) + 1) {}
  bool sample(std::uint64_t j, PoseMessage& out) const noexcept override;
  [[nodiscard]] std::uint64_t size() const noexcept override { return n_; }

 private:
  model::PickPlaceShape shape_;
  double period_;
  double t0_;
  std::uint64_t n_;
};

/// The test trajectory sampled at `period` over [t0, t0 + duration] (load time).
std::vector<model::CartesianSample> sample_test_trajectory(
    double period, double t0 = 0.0, double duration = model::kTestTrajectoryDuration);

}  // namespace delta::control
