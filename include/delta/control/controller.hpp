#pragma once
// The control cycle. Controller::step() runs once per SYNC period:
//   pose for t(k+1) (bus, file or built-in) -> stream monitor -> IK, qd, qdd ->
//   tau_ff -> control law -> supervisor (limits, NaN guard, fault reactions) ->
//   per-drive setpoints and commands in SI units.
// The CANopen master fills CycleInput from the TPDOs and heartbeats and converts
// CycleOutput into RPDOs and controlwords. step() allocates nothing, takes no lock,
// logs nothing and throws nothing: what happened is returned as event codes.
//
// Timing (T = period; t(k) = the instant of SYNC k; "cycle k" = the step() that runs
// after SYNC k-1's TPDOs arrived and before the master sends SYNC k and then the RPDOs;
// see canopen/master.hpp for the order on the bus and sim/drives for the drive side):
//   feedback      the TPDO values read in cycle k were sampled by the drives at SYNC
//                 k - feedback_age_cycles (default 1: sampled at t(k-1), the drives
//                 answer a SYNC with TPDOs that the node drains at the start of the
//                 next cycle): the measured state is feedback_age_cycles T old.
//   pose          the pose delivered in cycle k (bus, file or built-in source) is the
//                 pose for t(k+1) (kPoseLeadCycles; the interpolator's contract).
//   act time      a setpoint computed in cycle k takes effect at SYNC
//                 k + setpoint_lead_cycles (default 1: synchronous RPDOs sent after
//                 SYNC k are applied by the drives at SYNC k+1), t_L below.
//   hold interval a CST torque is held by the drive from t(k + lead) to t(k + lead + 1);
//                 its feedforward is evaluated at the middle of that interval, the pose
//                 advanced by (setpoint_lead_cycles - kPoseLeadCycles + 1/2) T (see
//                 look-ahead below). CSP setpoints: see CSP timing below.
//   prediction    between the feedback instant t(k - age) and the act time lie
//                 H = feedback_age_cycles + setpoint_lead_cycles periods, and over each
//                 of them the drives hold a torque this controller already sent (cycles
//                 k-H .. k-1). CST modes carry the measured state across them with the
//                 model (predict_state(), a Smith-predictor-like state prediction), then
//                 half a period further to the middle of the hold interval at the
//                 desired acceleration, and compare it with the desired state there.
//   gains         entries < 0 (the default) follow the rule of control_law.hpp,
//                 w = 1 / (6 tau_d), with tau_d = T / 2 (the hold) when the delay is
//                 compensated and tau_d = (H + 1/2) T when it is not.
//   CSP timing    per drive, by what the drive does between two SYNCs (its interpolation,
//                 0x60C0; drives[].interpolation). With t_L = t(k + lead) the SYNC that
//                 latches the setpoints of cycle k, T the period and s in [0, T) the time
//                 since t_L, the drive's position demand and the setpoints are
//                   cubic   d(t_L + s) = the Hermite cubic from the last knot (target,
//                           velocity offset) to this one, the velocity feed-forward its
//                           slope, the torque offset ramped linearly from the last value
//                           to this one: this knot is reached at t_L + T, so target,
//                           velocity offset and torque offset are all for t_L + T. Without
//                           0x60B1 in its mapping (velocity_offset_mapped) the drive takes
//                           each knot's slope from its neighbours, (q_{k+1} - q_{k-1}) / 2T,
//                           so it interpolates towards a knot once the next one is in, a
//                           period later: target and torque offset for t_L + 2T (slope
//                           error q''' T^2 / 6, position error about 0.016 q''' T^3).
//                           Residual: d - q <= T^4 max|q''''| / 384 (no lag). The torque
//                           ramp is the chord of tau, off by tau'' s (T - s) / 2 (at most
//                           tau'' T^2 / 8): with torque_ramp_correction (default) each
//                           torque knot is lowered by tau'' T^2 / 12 (tau'' from the last,
//                           this and the next knot of the stream), so the ramp's mean over
//                           each period is that of tau to O(T^4).
//                   linear  d(t_L + s) = the straight line from the last target to this one
//                           (0x60C0 = 0, CiA 402's own): the target for t_L + T; the
//                           velocity offset, held over the period, is the line's slope
//                           (q(t_L + T) - q_sent(t_L)) / T, with the target sent the cycle
//                           before (so velocity feed-forward and position demand agree);
//                           the held torque offset is tau at the middle, t_L + T/2.
//                           Residual: the chord, d - q = q'' s (T - s) / 2 (zero at the
//                           SYNCs, at most q'' T^2 / 8, RMS q'' T^2 / (2 sqrt 30)), no lag.
//                   hold    d(t_L + s) = the target (no interpolation): target and offsets
//                           all for the middle, t_L + T/2, so the staircase is centred on
//                           the path: d - q = q' (T/2 - s), RMS |q'| T / sqrt 12, no lag (a
//                           target for t_L would lag by T/2, q' T / 2 on average).
//                 The node's pose of cycle k is for t(k+1), so these instants lie
//                 (lead - kPoseLeadCycles) T + T or + T/2 after it. CST modes: the torque
//                 for the middle of its hold, as above.
//   look-ahead    with a file or built-in pose source (and pose_lookahead, the default)
//                 the poses for those later instants are read from the source itself:
//                 the samples a whole number of periods on, exactly; half a period on, the
//                 quintic Hermite between two samples' positions, velocities and
//                 accelerations (error O(T^6)). With poses from the bus, or where the source
//                 has no such sample (its end, a stop, a gap), the pose is advanced at
//                 constant jerk, the jerk from the last two poses: error of an advance by
//                 dt about snap dt^4 / 8 in position and snap dt^2 in acceleration (the
//                 backward difference is the jerk of half a period before).
// delay_compensation = false restores the uncompensated laws (target for t(k+1), offsets
// and feedforward at the pose, measured state as read).
#include <array>
#include <atomic>
#include <cstdint>

#include "delta/canopen/cia402.hpp"
#include "delta/control/commands.hpp"
#include "delta/control/control_law.hpp"
#include "delta/control/events.hpp"
#include "delta/control/limits.hpp"
#include "delta/control/payload_estimator.hpp"
#include "delta/control/pose_frames.hpp"
#include "delta/control/pose_monitor.hpp"
#include "delta/control/pose_source.hpp"
#include "delta/control/rate_limit.hpp"
#include "delta/control/supervisor.hpp"
#include "delta/model/dynamics.hpp"

namespace delta::control {

inline constexpr std::size_t kDrives = 4;  ///< three cranks and the fourth axis
/// The pose delivered in cycle k is the pose for t(k + kPoseLeadCycles).
inline constexpr std::uint32_t kPoseLeadCycles = 1;
/// Longest prediction horizon feedback_age_cycles + setpoint_lead_cycles [cycles].
inline constexpr std::uint32_t kMaxPredictionCycles = 8;

/// What a CSP drive does with its target and offsets between two SYNCs (its interpolation,
/// 0x60C0); decides the instants the node computes them for (see CSP timing above).
enum class CspInterpolation : std::uint8_t {
  Linear,  ///< 0x60C0 = 0: a line from the last target to the latched one over the next
           ///< period; offsets held (the default)
  Cubic,   ///< a vendor's sub-mode: a Hermite cubic between (target, velocity offset) knots
           ///< over the next period, the torque offset ramped between them
  Hold,    ///< no interpolation: the latched target and offsets held over the period
};
const char* interpolation_name(CspInterpolation m);

struct ControllerConfig {
  double period = 2e-3;  ///< cycle period [s]
  /// Age of the feedback read in a cycle [cycles] (see Timing above); default from the
  /// cycle order: TPDOs of SYNC k-1 are read in cycle k.
  std::uint32_t feedback_age_cycles = 1;
  /// A setpoint computed in cycle k acts at SYNC k + setpoint_lead_cycles; default from the
  /// cycle order: RPDOs sent right after SYNC k, synchronous, applied at SYNC k+1.
  std::uint32_t setpoint_lead_cycles = 1;
  /// Align targets, offsets and feedforward with their act time and hold interval, and
  /// predict the measured state in CST (see Timing above).
  bool delay_compensation = true;
  /// Per drive: its CSP interpolation (see CSP timing above); CST drives ignore it.
  std::array<CspInterpolation, kDrives> interpolation{CspInterpolation::Linear, CspInterpolation::Linear,
                                                      CspInterpolation::Linear, CspInterpolation::Linear};
  /// Per drive: 0x60B1 is in its RPDOs; a cubic drive without it takes its knot slopes from
  /// the targets (see CSP timing above).
  std::array<bool, kDrives> velocity_offset_mapped{true, true, true, true};
  /// File and built-in sources: read the poses of later instants from the source instead
  /// of advancing the pose (see look-ahead above).
  bool pose_lookahead = true;
  /// Cubic drives: lower each torque-offset knot by tau'' T^2 / 12 (see CSP timing).
  bool torque_ramp_correction = true;
  ControlMode mode = ControlMode::CspTorque;
  model::Reduction reduction = model::Reduction::Full;
  double payload = 0.0;  ///< initial payload belief [kg]; set_payload() changes it
  /// The belief moves to a new payload at this rate [kg/s] (no torque step); 0 = at once.
  double payload_rate = 20.0;
  PdGains pd;
  CtGains ct;
  Limits limits;
  StopConfig stop;
  PoseMonitorConfig monitor;  ///< its period and workspace are taken from above
  std::uint32_t boot_timeout_cycles = 5000;
  std::uint32_t enable_timeout_cycles = 1000;
  std::uint32_t feedback_timeout_cycles = 3;  ///< cycles without fresh feedback -> disable
  double start_position_tolerance = 2e-3;  ///< first pose vs. actual pose [m]
  double start_phi_tolerance = 2e-2;       ///< [rad]
  double start_speed_max = 0.1;            ///< first pose's speed [m/s]
  double max_payload = 20.0;               ///< set_payload() refuses more [kg]
  /// control.payload_estimation: the online payload estimate (payload_estimator.hpp) from
  /// the drives' measured torque; its instant is that of the feedback (see Timing).
  PayloadEstimatorConfig payload_estimation;
};

/// Whole periods by which a cycle's CSP target for `drive` lies after its act time
/// (CSP timing): 1 where the drive interpolates towards the latched target (linear,
/// cubic with the velocity offsets), 2 for a cubic taking its slopes from the targets,
/// 0 for hold (half a period) and in CST or without delay compensation. For aligning
/// telemetry.
std::uint32_t knot_lead_cycles(const ControllerConfig& c, std::size_t drive);

/// Checks a configuration (finite, positive values, consistent ranges). Returns a
/// static description of the first problem, or nullptr if fine.
const char* validate(const ControllerConfig& c);

struct DriveFeedback {
  canopen::cia402::State state = canopen::cia402::State::Unknown;
  double position = 0.0;  ///< joint angle [rad]
  double velocity = 0.0;  ///< [rad/s]
  double torque = 0.0;    ///< [N m]
  bool fresh = false;         ///< a feedback PDO arrived for this cycle
  bool heartbeat_ok = true;   ///< the master's heartbeat consumer sees the drive
};

/// Operator requests; each acts in the cycle it is set (the caller clears them). What
/// each does in each state: control/commands.hpp.
struct Commands {
  bool start = false;     ///< Idle -> Booting -> Enabling -> Running; Stopped -> Running
  bool stop = false;      ///< Running -> controlled stop; Booting, Enabling -> Idle
  bool shutdown = false;  ///< stop if moving, then disable and go Idle
  bool reset = false;     ///< Fault -> fault reset -> Idle
};

/// What this cycle did with each command of CycleInput::cmd (None: not given).
struct CommandOutcomes {
  CommandOutcome start = CommandOutcome::None;
  CommandOutcome stop = CommandOutcome::None;   ///< also for shutdown
  CommandOutcome reset = CommandOutcome::None;
};

struct CycleInput {
  std::uint64_t sync_time_ns = 0;  ///< time of this cycle's SYNC (0 = unknown)
  bool bus_ready = false;          ///< the master has booted and configured all drives
  int boot_failed = -1;            ///< >= 0: this drive failed its boot (the others are held)
  std::array<DriveFeedback, kDrives> drives{};
  bool has_pose = false;           ///< a complete pose set arrived (bus input)
  PoseMessage pose{};
  std::uint64_t pose_rx_time_ns = 0;
  Commands cmd{};
};

struct DriveSetpoint {
  DriveCommand command = DriveCommand::None;
  std::int8_t mode = canopen::cia402::kModeCsp;  ///< 8 CSP or 10 CST
  double position = 0.0;         ///< target position [rad] (CSP)
  double velocity_offset = 0.0;  ///< [rad/s] (CSP)
  double torque_offset = 0.0;    ///< [N m] (CSP)
  double torque = 0.0;           ///< target torque [N m] (CST)
};

/// Per-cycle values for telemetry.
struct CycleDiagnostics {
  model::CartesianSample desired{};  ///< Cartesian target used this cycle
  JointTarget target{};              ///< q_d, qd_d, qdd_d, tau_ff at the act time
  JointTarget target_hold{};         ///< the same at the middle of the hold interval
  JointState predicted{};            ///< CST: measured state carried to the hold's middle
  JointState actual{};               ///< measured q, qd
  Vec4 tau_command{Vec4::Zero()};    ///< CST torque or CSP torque offset after the guard
  std::uint16_t pose_flags = 0;      ///< PoseFlag bits of this cycle
  GuardReport guard{};
  double payload_est = 0.0;          ///< the online estimate [kg]; NaN when estimation is off
  double payload_belief = 0.0;       ///< the payload the model used this cycle [kg]
};

struct CycleOutput {
  std::array<DriveSetpoint, kDrives> drives{};
  SupervisorState state = SupervisorState::Idle;
  bool setpoints_active = false;  ///< drives are meant to follow (enabled and not faulted)
  CommandOutcomes outcome;        ///< what the commands of this cycle did
  EventList events;
  CycleDiagnostics diag;
};

struct ControllerStats {
  std::uint64_t cycles = 0;
  std::array<std::uint64_t, 32> event_counts{};  ///< indexed by EventCode
  std::uint64_t guard_interventions = 0;
};

class Controller {
 public:
  /// Validates nothing: call validate(cfg) first. `P` must outlive the controller.
  Controller(const model::Params& P, const ControllerConfig& cfg);

  /// The pose source for file / built-in trajectories; nullptr (default) = bus input.
  /// Set before start; not owned.
  void set_pose_source(const PoseSource* src) { source_ = src; }

  /// One cycle. No allocation, no lock, no exception, no logging.
  void step(const CycleInput& in, CycleOutput& out) noexcept;

  /// The payload the model is to believe [kg]; safe from any thread. Refuses non-finite,
  /// negative or > max_payload values (returns false). The belief ramps to it at
  /// cfg.payload_rate, one step per cycle.
  bool set_payload(double kg) noexcept;
  /// The belief the model uses this cycle [kg] (any thread).
  [[nodiscard]] double payload() const noexcept { return payload_.value(); }
  /// Where the belief is going [kg] (any thread).
  [[nodiscard]] double payload_target() const noexcept { return payload_.target(); }
  /// The online payload estimate [kg] (control.payload_estimation); NaN when off. Safe
  /// from any thread.
  [[nodiscard]] double payload_estimate() const noexcept { return payload_est_.load(std::memory_order_relaxed); }
  [[nodiscard]] const PayloadEstimator& payload_estimator() const { return estimator_; }

  [[nodiscard]] SupervisorState state() const { return state_; }
  [[nodiscard]] const ControllerStats& stats() const { return stats_; }
  [[nodiscard]] const PoseMonitor& monitor() const { return monitor_; }
  /// The configuration in use: derived gains (entries < 0 given) filled in.
  [[nodiscard]] const ControllerConfig& config() const { return cfg_; }
  /// Effective loop delay the default gains were derived for [s] (see Timing).
  [[nodiscard]] double loop_delay() const { return loop_delay_; }

 private:
  enum class Reaction : std::uint8_t { QuickStop, Disable };

  void enter(SupervisorState s, CycleOutput& out);
  void fault(Reaction r, CycleOutput& out);
  void begin_stop(CycleOutput& out);
  bool next_pose(const CycleInput& in, CycleOutput& out, model::CartesianSample& s);
  /// The robot at rest at joint positions q (FK); false where FK fails.
  bool rest_at(const Vec4& q, model::CartesianSample& s) const;
  /// hold_ (and last_cmd_) at rest at q.
  bool hold_here(const Vec4& q);
  /// Enabling: the latched positions of the drives already enabled, the measured ones of
  /// the others; `any`: at least one latched.
  Vec4 enabling_positions(const JointState& a, bool& any) const;
  void emit(EventCode c, CycleOutput& out, int index = -1, double value = 0.0);
  void emit_edge(EventCode c, std::uint32_t& active, std::uint32_t bit, bool now,
                 CycleOutput& out, int index, double value);
  bool follow(const model::CartesianSample& s, const JointState& a, CycleOutput& out,
              LawOutput& law);
  model::Status predict(const JointState& a, double payload, double theta_phi, const Vec4& qdd_d,
                        JointState& out);
  [[nodiscard]] model::CartesianSample ahead(const model::CartesianSample& s, double dt) const;
  void derive_gains();
  void estimate_payload(const CycleInput& in, const JointState& a);
  void disabled_outputs(const JointState& a, CycleOutput& out);

  const model::Params& P_;
  ControllerConfig cfg_;
  RateLimitedValue payload_;
  const PoseSource* source_ = nullptr;
  PoseMonitor monitor_;
  ControllerStats stats_{};

  SupervisorState state_ = SupervisorState::Idle;
  Reaction reaction_ = Reaction::Disable;
  std::uint32_t state_cycles_ = 0;  ///< cycles spent in the current state
  std::array<std::uint32_t, kDrives> stale_feedback_{};
  /// Enabling: the drive was seen in operation enabled; latched_q_ its position then.
  std::array<bool, kDrives> latched_{};
  Vec4 latched_q_{Vec4::Zero()};
  bool shutdown_pending_ = false;
  bool reset_sent_ = false;

  // motion
  bool have_first_pose_ = false;   ///< Running: a valid first pose was accepted
  std::uint64_t source_index_ = 0;
  model::CartesianSample last_cmd_{};  ///< last Cartesian target that passed all checks
  model::CartesianSample hold_{};      ///< hold target (zero velocity)
  model::CartesianSample stop_from_{};
  double stop_t_ = 0.0;
  model::CartesianSample prev_pose_{};  ///< for differentiating poses without velocity
  model::CartesianSample prev_prev_pose_{};
  std::uint32_t pose_history_ = 0;
  Vec4 prev_position_{Vec4::Zero()};
  JointState last_actual_{};  ///< last fresh, finite feedback per drive
  model::KinData kd_des_{};
  model::KinData kd_act_{};
  model::KinData kd_pred_{};

  // delay compensation
  double loop_delay_ = 0.0;
  std::array<Vec4, kMaxPredictionCycles> sent_torque_{};  ///< ring: torques the drives hold
  std::uint64_t sent_count_ = 0;  ///< cycles recorded into sent_torque_
  bool got_pose_ = false;          ///< this cycle's target is a pose of the stream
  bool from_source_ = false;       ///< ... and sample source_index_ - 1 of the pose source
  bool prev_from_stream_ = false;  ///< so was the last cycle's
  model::CartesianSample prev_stream_{};
  Vec3 jerk_{Vec3::Zero()};  ///< of the stream [m/s^3]; zero when not known
  bool stream_knot_before_ = false;  ///< the last cycle's target was a pose of the stream
  double phi_jerk_ = 0.0;    ///< [rad/s^3]

  // payload estimation: the model's torque without payload (tau0) and per kg (y) at the
  // instant each cycle's target is for, kept until the feedback of that instant arrives
  struct ModelInstant {
    std::uint64_t cycle = 0;
    bool valid = false;
    Vec3 tau0{Vec3::Zero()};
    Vec3 y{Vec3::Zero()};
  };
  static constexpr std::size_t kInstants = 16;  ///< > feedback age + setpoint lead + knot lead (2) + 1
  std::array<ModelInstant, kInstants> instants_{};
  std::uint64_t instant_lead_ = 1;  ///< cycles from a target's cycle to its instant
  PayloadEstimator estimator_;
  std::atomic<double> payload_est_{0.0};
  double adapt_target_ = 0.0;  ///< the payload target adapt set last (another one: the operator's)

  // edge-triggered conditions
  std::uint32_t limit_active_ = 0;
  std::uint32_t pose_active_ = 0;
};

}  // namespace delta::control
