#pragma once
// delta-ident fit: the robot's base parameters from the node's telemetry.
//
// Data: the node's telemetry CSV (node/telemetry.hpp), the rows of the running state;
// columns t_s, state, x, y, z, q1..q4, qd1..qd4, tau1..tau4 (the measured joint
// position and speed and the drives' actual torque 0x6077 at the joint, all sampled at
// the same SYNC; x, y, z the node's forward kinematics of q1..q3, used to check that the
// telemetry belongs to the configured robot).
//
// Steps:
//   1. q and qd zero-phase low-pass filtered (Butterworth, 2nd order forward and
//      backward: no phase lag) at 5 x the cut-off (their noise only: Y of filtered states
//      is not the filtered Y, so the motion must pass unchanged), qdd the five-point
//      difference of the filtered qd;
//   2. the regressor Y(q, qd, qdd) per sample (regressor.hpp, the controller's model at
//      the configuration's reduction level and shaft model), its base columns;
//   3. parallel filtering: each column of Y and the measured torque through the same
//      zero-phase filter (the equation tau = Y theta is linear, so it still holds, and
//      the torque's quantisation and noise are filtered where Y's are);
//   3a. the torque's time offset against the states (a drive that reports its torque
//      later than its position and speed; the viscous friction, in phase with the speed,
//      takes up what it leaves): the filtered torque interpolated at t + delay (Lagrange,
//      5 samples) for the delay that minimises the weighted residual of step 4 within
//      +-kMaxDelayPeriods sample periods (grid, then golden section), or a given delay;
//   4. weighted least squares, weight of joint j 1 / sigma_j^2 from a first unweighted
//      pass, with every base parameter >= 0 (masses, inertias, the rods' m_BC1 / 2 =
//      m_BC - 4 Theta_BC / l_b^2 >= 0, friction): non-negative least squares on the
//      normal equations (Lawson-Hanson);
//   5. standard errors sigma^2 (W^T W)^-1 of the weighted problem (the free parameters);
//   6. back to robot.inertia: the regrouped parameter (Theta_BC) keeps the
//      configuration's value (reduced if needed for the others to stay >= 0), l_AB too
//      (m_AB = (m_AB l_AB) / l_AB, Theta_motor = Theta_AB - m_AB l_AB^2, or if that
//      were < 0, Theta_motor = 0 and l_AB = Theta_AB / (m_AB l_AB)); the payload the
//      robot carried during the runs (FitOptions::payload) is taken off m_P.
// Refusals (IdentError, nothing written): a missing column, a non-finite value, rows
// that are not the configured robot (x, y, z not FK(q) to 1e-6 m), an irregular sample
// period, too few samples, and too little excitation: the condition number of the
// column-normalised, weighted base regressor above FitOptions::max_condition.
// The fourth axis is independent of the cranks; if it did not move (|phidd| below
// 1 rad/s^2 and |phid| below 0.1 rad/s everywhere) its parameters are kept from the
// configuration and the fit says so.
#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <vector>

#include "delta/model/base_params.hpp"

namespace delta::ident {

struct IdentError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Largest condition number fit accepts by default (see FitOptions::max_condition).
inline constexpr double kMaxCondition = 1000.0;

/// One contiguous stretch of running rows.
struct Segment {
  std::vector<double> t;
  std::vector<model::Vec4> q, qd, tau;
  std::vector<int> line;  ///< file line of each row
};

struct Telemetry {
  std::string file;
  double period = 0.0;  ///< [s]
  std::vector<Segment> segments;
  std::size_t rows = 0;  ///< running rows
};

/// Reads and checks one telemetry file against robot P (throws IdentError).
Telemetry read_telemetry(const std::string& path, const model::Params& P);

struct FitOptions {
  double cutoff = 20.0;                  ///< [Hz] of the zero-phase low-pass
  double payload = 0.0;                  ///< [kg] on the platform during the runs
  double max_condition = kMaxCondition;  ///< refuse above
  std::size_t min_samples = 500;
  /// The torque's time offset against the states: a row's torque is that of the state
  /// `torque_delay` seconds earlier (> 0: the drive reports its torque late). With
  /// estimate_delay, fit finds it (the weighted residual's minimum over
  /// [-kMaxDelayPeriods, +kMaxDelayPeriods] sample periods) and torque_delay is unused.
  bool estimate_delay = true;
  double torque_delay = 0.0;  ///< [s]
};
/// The widest torque time offset the data hold (the filtered torque's neighbours kept
/// per sample): sample periods each way.
inline constexpr int kMaxDelayPeriods = 2;

/// The filtered data of a set of runs: the full regressor and the torque per sample,
/// row 4 k + j for joint j of sample k (the first and last 1.5 / cutoff seconds of each
/// segment, where the filters start and end, left out).
struct Prepared {
  Eigen::MatrixXd W;    ///< 4 n x kParamCount
  Eigen::VectorXd tau;  ///< 4 n, measured
  /// 4 n x (2 kMaxDelayPeriods + 1): the filtered measured torque of each row's joint at
  /// the samples -kMaxDelayPeriods..+kMaxDelayPeriods around it (the torque at a time
  /// offset: tau_at).
  Eigen::MatrixXd tau_near;
  std::vector<double> period;  ///< per run [s]
  /// The measured torque shifted by `delay` [s] (row k: the filtered torque at t_k + delay,
  /// Lagrange interpolation through the neighbours), |delay| <= kMaxDelayPeriods periods.
  [[nodiscard]] Eigen::VectorXd tau_at(double delay) const;
  std::vector<double> t;  ///< sample times (per run, as read)
  std::vector<int> run;   ///< run index of each sample
  double max_phidd = 0.0, max_phid = 0.0;
  [[nodiscard]] std::size_t samples() const { return t.size(); }
};

Prepared prepare(const model::Params& P, model::Reduction red, const std::vector<Telemetry>& runs,
                 const FitOptions& o);

struct FitResult {
  model::BaseParameters base;
  Eigen::VectorXd value, se;       ///< base parameters and their standard errors
  Eigen::VectorXd nominal;         ///< the configuration's base parameters
  std::vector<bool> at_bound;      ///< held at 0 by the constraint
  std::vector<bool> fitted;        ///< false: kept (fourth axis not excited)
  double condition = 0.0;
  bool fourth_axis = true;         ///< the fourth axis was excited and fitted
  model::Vec4 sigma{model::Vec4::Zero()};         ///< per joint residual RMS [N m]
  model::Vec4 torque_rms{model::Vec4::Zero()};    ///< per joint measured RMS [N m]
  std::size_t samples = 0;
  double torque_delay = 0.0;       ///< [s] the offset used (estimated or given)
  bool delay_estimated = false;
  double delay_bound = 0.0;        ///< [s] the estimate's search range (+-)
  model::Vec4 sigma_no_delay{model::Vec4::Zero()};  ///< residual RMS at offset 0 (estimated: for comparison)
  model::Params identified;        ///< robot parameters written to IDENTIFIED.yaml
  std::vector<std::string> notes;  ///< what was kept or adjusted
};

/// The fit (throws IdentError on too little excitation or too few samples).
FitResult fit(const model::Params& nominal, model::Reduction red, const Prepared& data, const FitOptions& o);

/// Torque prediction of parameters P on prepared data (the same filtering).
struct Prediction {
  std::vector<double> t;
  std::vector<model::Vec4> measured, predicted;
  double e_max = 0.0, e_rms = 0.0;  ///< E(t) = sum_i |tau_i - tau_i,meas| / max|tau_meas| (cranks)
  double peak = 0.0;                ///< max |tau_meas| of the cranks [N m]
  model::Vec4 rms{model::Vec4::Zero()};  ///< per joint RMS error [N m]
};
Prediction predict(const model::Params& P, model::Reduction red, const std::vector<Telemetry>& runs,
                   const FitOptions& o);
/// The error measures of prediction `a` against `ref`'s predicted torques (two models on
/// the same data) instead of the measured ones.
Prediction prediction_error(const Prediction& a, const Prediction& ref);

/// The configuration text with its `robot:` section rewritten to hold P (geometry,
/// inertia, friction, gravity), `comment` lines (without '#') at its top; everything
/// else of the file as it was. Throws IdentError if the file has no block-style robot
/// section at the top level.
std::string with_robot_section(const std::string& yaml, const model::Params& P,
                               const std::vector<std::string>& comment);

/// Zero-phase low-pass: 2nd-order Butterworth at `cutoff` [Hz] run forward and backward
/// over x sampled at `rate` [Hz], ends padded by odd reflection.
std::vector<double> zero_phase_lowpass(const std::vector<double>& x, double cutoff, double rate);

/// Non-negative least squares on normal equations: argmin 1/2 th' A th - c' th, th >= 0,
/// A symmetric positive definite (Lawson-Hanson active set).
Eigen::VectorXd nnls_normal(const Eigen::MatrixXd& A, const Eigen::VectorXd& c);

}  // namespace delta::ident
