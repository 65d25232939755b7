#pragma once
// delta-ident excite: an excitation trajectory for identification.
//
// Each of x, y, z and phi follows a finite Fourier series of base period P with H
// harmonics about the home pose,
//     f(t) = sum_k a_k sin(k w t) + b_k (cos(k w t) - 1),   w = 2 pi / P,
// with sum_k k a_k = 0 and sum_k k^2 b_k = 0, so that f, f' and f'' are zero at t = 0 and,
// the series being periodic, at every multiple of P: the trajectory starts and ends at
// rest at home, derivatives exact. The coefficients are optimised for the condition
// number of the stacked, column-normalised base regressor (base_params.hpp) over one
// period, each candidate scaled to the largest amplitude that keeps every limit (the
// workspace, joint positions, speeds and torques of the model, the pose stream's speed
// and acceleration bounds) within `usage` of its value: a (1+1) evolution strategy with
// step-size adaptation, seeded, so the result is reproducible. Load-time code.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "delta/model/base_params.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::ident {

/// The limits an excitation keeps (the configuration's limits section and pose monitor).
struct ExciteLimits {
  model::Vec3 box_min{-0.40, -0.40, -1.10}, box_max{0.40, 0.40, -0.45};
  double radius = 0.40;
  double phi_min = -100.0, phi_max = 100.0;
  model::Vec4 q_min{-0.90, -0.90, -0.90, -100.0}, q_max{1.40, 1.40, 1.40, 100.0};
  model::Vec4 qd_max{40.0, 40.0, 40.0, 60.0};
  model::Vec4 tau_max{150.0, 150.0, 150.0, 5.0};
  double v_max = 10.0, a_max = 300.0;          ///< [m/s], [m/s^2]
  double phid_max = 60.0, phidd_max = 2000.0;  ///< [rad/s], [rad/s^2]
};

struct ExciteSpec {
  double period = 1.0;      ///< base period P of the series [s]
  int harmonics = 6;        ///< H
  double duration = 20.0;   ///< [s], rounded up to whole periods
  double sample = 1e-3;     ///< sample period of the file (the control period) [s]
  unsigned seed = 1;
  int evaluations = 400;    ///< candidates the optimiser tries
  double usage = 0.7;       ///< fraction of each limit the trajectory may use, (0, 1]
  model::Vec3 home{0.0, 0.0, -0.7556};
  double phi_home = 0.0;
};

/// The Fourier trajectory; coefficients per axis (x, y, z, phi), already constrained.
class FourierTrajectory {
 public:
  FourierTrajectory() = default;
  /// From unconstrained coefficients `x` (4 axes x (H sines, H cosines)), scaled by `scale`.
  FourierTrajectory(const ExciteSpec& spec, const Eigen::VectorXd& x, double scale);
  [[nodiscard]] model::CartesianSample at(double t) const;
  [[nodiscard]] double period() const { return period_; }

 private:
  double period_ = 1.0;
  int H_ = 0;
  model::Vec3 home_{model::Vec3::Zero()};
  double phi_home_ = 0.0;
  Eigen::Matrix<double, 4, Eigen::Dynamic> a_, b_;
};

/// Fraction of the tightest limit a trajectory uses at the samples t (> 1: violated; +inf:
/// unreachable or singular), and which limit that is.
struct LimitUse {
  double use = 0.0;
  std::string which;
};
LimitUse limit_use(const model::Params& P, const ExciteLimits& L, const FourierTrajectory& f,
                   const std::vector<double>& t);

/// Condition number of the column-normalised base regressor stacked over samples t.
double excitation_condition(const model::Params& P, const model::BaseParameters& b, const FourierTrajectory& f,
                            const std::vector<double>& t);

struct ExciteResult {
  FourierTrajectory trajectory;
  double condition = 0.0;  ///< at the file's samples
  LimitUse use;            ///< at the file's samples
  int evaluations = 0;
  double initial_condition = 0.0;  ///< of the optimiser's first candidate
};

/// The optimised excitation; `progress` (may be empty) is called now and then with the
/// evaluations done and the best condition number so far. Throws std::runtime_error when
/// no amplitude keeps the limits (home out of reach, limits too tight).
ExciteResult optimise_excitation(const model::Params& P, model::Reduction red, const ExciteLimits& L,
                                 const ExciteSpec& spec, const std::function<void(int, double)>& progress = {});

/// Samples of the excitation at the file's sample period over the whole duration.
std::vector<model::CartesianSample> excitation_samples(const ExciteSpec& spec, const FourierTrajectory& f);

}  // namespace delta::ident
