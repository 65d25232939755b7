#pragma once
// The closed-loop bench: the trajectory the runs follow, the figures of one run from the
// node's telemetry, the check of a candump capture, and the table over the runs.
// Load-time code (allocates, may throw std::runtime_error with a one-line reason); none
// of it runs in the control cycle.
//
// Units: SI (m, rad, s, N m); path errors in the results are stored in metres.
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "delta/config/trajectory_csv.hpp"
#include "delta/model/params.hpp"
#include "delta/model/pick_place.hpp"
#include "delta/model/trajectory.hpp"

namespace delta::closedloop {

// ---------------------------------------------------------------- trajectories

/// The report's test trajectory (50)-(52) entered from rest: with s = min(t / ramp, 1)
/// and w = 10 s^3 - 15 s^4 + 6 s^5 (w, w', w'' continuous, zero at 0),
///   p(t) = p0 + w(t) (p_test(t) - p0),  p0 = p_test(0)   (phi likewise)
/// with exact first and second derivatives, so the motion starts at rest at p0 and is
/// exactly the report's trajectory from t = ramp on (control/ramp_in.hpp, the blend the
/// soak's looping source uses too). Samples t = k period, 0 <= t <= duration.
std::vector<model::CartesianSample> ramped_test_trajectory(double period, double ramp, double duration);

/// The pick-and-place cycle (model/pick_place.hpp) from its start, at rest at the pick
/// point: samples t = k period, 0 <= t <= duration (no blend: it starts at rest).
std::vector<model::CartesianSample> pick_place_trajectory(double period, const model::PickPlaceShape& shape,
                                                          double duration);

/// A Lissajous path for long real-time runs (the test trajectory is a 10 s chirp):
/// x = 0.25 sin(2 pi 2.5 t), y = 0.25 sin(2 pi 1.7 t), z = -0.7556 + 0.1 sin(2 pi 5 t + pi/2),
/// entered from rest with the same blend over `ramp`.
std::vector<model::CartesianSample> ramped_lissajous(double period, double ramp, double duration);

/// A trajectory CSV for `sim --trajectory-in` (config/trajectory_csv.hpp format, with or
/// without derivatives): refused unless sampled at the control period `period` (the node's
/// pose file contract) and non-empty. Throws std::runtime_error naming file and line.
config::TrajectoryFile read_run_trajectory(const std::string& path, double period);

/// One step of `sim --payload-schedule`: the simulated robot's payload is `kg` from
/// trajectory time `t` (seconds since the first running cycle) on.
struct PayloadChange {
  double t = 0.0;
  double kg = 0.0;
};
/// Parses "T:KG,T:KG,..." (empty text: no change). Times finite, >= 0 and increasing;
/// masses finite and >= 0. Throws std::runtime_error naming the entry.
std::vector<PayloadChange> parse_payload_schedule(const std::string& text);

/// The validated robot parameters of a YAML file's `robot` section (and `model`, which
/// does not matter to a plant); any delta-ct configuration file will do. Throws
/// std::runtime_error with the file:line: key: reason of the configuration error.
model::Params load_plant_params(const std::string& path);

// ---------------------------------------------------------------- telemetry

/// One telemetry row of the node (node/telemetry.hpp columns), the values the bench uses.
struct Row {
  std::uint64_t cycle = 0;
  double t = 0.0;
  int state = 0;
  std::array<double, 4> p_d{};  ///< desired x, y, z, phi
  std::array<double, 3> p{};    ///< FK of the measured crank angles (NaN if it failed)
  std::array<double, 4> q_d{}, q{}, tau_ff{}, tau_cmd{}, tau{};
  double payload_est = 0.0, payload_belief = 0.0;  ///< NaN when the columns are absent
};

/// Reads the node's telemetry CSV by column name (throws on a missing column or a bad number).
std::vector<Row> read_telemetry(const std::string& path);

/// Figures of one run.
struct Metrics {
  std::size_t samples = 0;    ///< cycles in the measured window
  double rms_m = 0.0;         ///< RMS Cartesian path error |p_d(t) - FK(q(t))| [m]
  double max_m = 0.0;         ///< maximum of it [m]
  double rms_q = 0.0;         ///< RMS crank angle error over the three cranks [rad]
  double peak_tau = 0.0;      ///< largest measured crank torque |0x6077| [N m]
  double peak_cmd = 0.0;      ///< largest commanded crank torque or torque offset [N m]
  double t_first = 0.0, t_last = 0.0;  ///< trajectory time span of the window [s]
  std::array<double, 5> rms_by_lag{};  ///< rms_m for lags 0..4 (alignment check)
};

/// Path error of a run. The desired pose of control cycle n is the target for the next
/// SYNC (its RPDOs act from there on); the feedback sampled at that SYNC reaches the node
/// one cycle later. So the desired pose of row n is compared with the measured pose of
/// row n + lag, lag = 2; rms_by_lag shows the neighbours as a check of the alignment.
/// Rows are matched in order to the trajectory samples (exact values); the window is the
/// Running rows whose sample time is >= t_from. Throws if no row matched.
/// The crank error compares the telemetry's q_d (the target for its act time) of row
/// n - q_lead with the angles of row n + lag: q_lead = control::knot_lead_cycles, the
/// periods by which a row's q_d lies after its act time (1 for linear and cubic CSP
/// drives: the target of the next row's pose; 2 for a cubic one without 0x60B1).
Metrics evaluate(const std::vector<Row>& rows, const std::vector<model::CartesianSample>& traj,
                 double t_from, int lag = 2, int q_lead = 0);

/// Trajectory time of each row: its desired pose matched, in order, to the samples (NaN
/// for rows that follow none: not running, hold, stop). Throws if no row matched.
std::vector<double> row_times(const std::vector<Row>& rows, const std::vector<model::CartesianSample>& traj);

/// How the online payload estimate followed a payload schedule (telemetry payload_est).
/// For change i (to kg_i at trajectory time t_i, until the next change or the end):
/// motion_s the first time from t_i on that the desired speed exceeds 0.01 m/s; settle_s
/// the time from then until the estimate stays within tol_i of kg_i (5 % of kg_i, or
/// 0.025 kg when kg_i is 0) to the end of the interval, 0 if it already was, NaN if
/// never; end_err_kg |estimate - kg_i| at the interval's last row.
struct PayloadFollow {
  double t = 0.0, kg = 0.0, tol = 0.0;
  double motion_s = 0.0, settle_s = 0.0, end_err_kg = 0.0;
};
std::vector<PayloadFollow> payload_follow(const std::vector<Row>& rows, const std::vector<double>& t_row,
                                          const std::vector<model::CartesianSample>& traj,
                                          const std::vector<PayloadChange>& schedule);

/// The robot's crank angles at one drive substep of an in-process run.
struct PlantSample {
  std::size_t iteration = 0;  ///< the loop iteration (node cycle k, SYNC k) the substep follows
  double since_sync = 0.0;    ///< [s] after that SYNC, at the end of the substep
  std::array<double, 3> q{};  ///< [rad]
};

/// The path error between the SYNCs too: |p_d(t) - FK(q(t))| at every substep, with p_d
/// the quintic Hermite of the trajectory samples around t (model::hermite5; the samples
/// must carry derivatives). Alignment (producer mode): iteration k's node cycle sends
/// SYNC k, after which the drives move the robot for one period on the setpoints of cycle
/// k - 1, whose pose is for SYNC k: a substep s after SYNC k is at trajectory time
/// t(row of iteration k - 1) + s. `row_iteration[n]` is the iteration of telemetry row n.
/// The window: substeps after a Running row with trajectory time >= t_from.
struct ContinuousMetrics {
  std::size_t samples = 0;
  double rms_m = 0.0, max_m = 0.0;
};
ContinuousMetrics evaluate_continuous(const model::Params& P, const std::vector<Row>& rows,
                                      const std::vector<std::size_t>& row_iteration,
                                      const std::vector<PlantSample>& plant,
                                      const std::vector<model::CartesianSample>& traj, double period, double t_from);

// ---------------------------------------------------------------- capture

struct CaptureCheck {
  std::size_t frames = 0, syncs = 0, rpdos = 0, tpdos = 0, error_frames = 0;
  std::size_t setpoints_after_stop = 0;  ///< RPDOs with a motion setpoint after the drive left operation enabled
  std::size_t out_of_limits = 0;         ///< RPDO values outside the joint / torque limits
  bool enabled_seen = false;             ///< every drive reported operation enabled at some point
  bool disabled_at_end = false;          ///< every drive reported not enabled at the end
  std::vector<std::string> problems;     ///< one line each (at most a few)
};

/// Checks a `candump -L` log of one run, decoding the frames itself (not with the
/// project's codecs): the default PDO layouts (canopen/pdo.hpp), node ids 1..4, drives
/// CSP (RPDO1 controlword + target position, RPDO2 velocity + torque offsets) or CST
/// (RPDO1 controlword + target torque). Joint scaling: gear, counts per motor rev and the
/// rated torque (per mille) of the bench. q limits [rad] and torque limits [N m] per drive.
struct CaptureLimits {
  bool cst = false;
  double gear = 10.0, counts_per_rev = 131072.0, rated_mNm = 6000.0;
  std::array<double, 4> q_min{-0.9, -0.9, -0.9, -100.0}, q_max{1.4, 1.4, 1.4, 100.0};
  std::array<double, 4> tau_max{200.0, 200.0, 200.0, 5.0};
};
CaptureCheck check_capture(const std::string& candump_log, const CaptureLimits& lim);

// ---------------------------------------------------------------- results

/// key=value lines of one run (name, mode, reduction, belief, rms_m, ...).
using Result = std::map<std::string, std::string>;
std::string format_result(const Result& r);
Result parse_result(const std::string& text);

/// The table over the runs (Markdown) and the ratios; `ok` false when a target
/// is missed or a run is absent (the reasons are in the text).
struct Table {
  std::string text;
  bool ok = true;
};
Table make_table(const std::vector<Result>& runs);

/// The interpolation bench's one table (tools/closedloop/interpolation-bench.sh): a row per
/// trajectory (motion), rate (period_s, bus, pdo) and drive interpolation as configured
/// (drives; csp_none runs cubic drives linearly, having no offsets for slopes), the RMS path
/// error of its runs none (csp_none), velocity FF (csp_velocity) and CT-FF (csp_torque,
/// model level 0), at the SYNCs and between them (rms_cont_m), and the ratios. `ok` false
/// when a cell is missing, or where CT-FF is not at least 5x below velocity FF on the
/// pick-and-place cycle with cubic drives at 500 Hz on classic CAN or 1 kHz on CAN FD.
Table make_grid(const std::vector<Result>& runs);

}  // namespace delta::closedloop
