#include "delta/node/node.hpp"

#include <cmath>
#include <cstring>
#include <limits>

#include "delta/config/trajectory_csv.hpp"

namespace delta::node {
namespace {

using control::EventCode;
using control::SupervisorState;

// Log codes of the node (shown as [code N]); controller events are 3000 + EventCode.
constexpr std::uint16_t kCodeEventBase = 3000;
constexpr std::uint16_t kCodeDriveError = 3100;
constexpr std::uint16_t kCodeEmcy = 3101;

/// A static format string per controller event (only numbers cross the log queue).
const char* event_format(EventCode c) {
  switch (c) {
    case EventCode::StateChanged: return "state {} -> {} (0 idle, 1 booting, 2 enabling, 3 running, 4 stopping, 5 stopped, 6 fault)";
    case EventCode::PoseMissing: return "pose missing (index {}, value {})";
    case EventCode::PoseLate: return "pose late (index {}, {} s after SYNC)";
    case EventCode::PoseRepeated: return "pose repeated (index {}, value {})";
    case EventCode::PoseOutOfOrder: return "pose counter went backwards (index {}, value {})";
    case EventCode::PoseSkipped: return "pose counter skipped (index {}, {} values)";
    case EventCode::PoseJump: return "pose jump beyond the stream bounds (index {}, value {})";
    case EventCode::PoseNonFinite: return "non-finite pose (index {}, value {})";
    case EventCode::PoseOutOfWorkspace: return "pose outside the workspace (index {}, value {})";
    case EventCode::PoseStale: return "pose stream stale (index {}, {} cycles): controlled stop";
    case EventCode::StartRejected: return "start rejected: first pose too far or too fast (index {}, {} m away)";
    case EventCode::TargetUnreachable: return "target unreachable (chain {}, value {})";
    case EventCode::TargetSingular: return "target singular (chain {}, value {})";
    case EventCode::JointLimit: return "joint limit (joint {}, q {} rad)";
    case EventCode::VelocityLimit: return "velocity limit (joint {}, qd {} rad/s)";
    case EventCode::TorqueLimit: return "torque limit (joint {}, tau {} N m)";
    case EventCode::PositionStepLimit: return "position step limited (joint {}, q {} rad)";
    case EventCode::NonFiniteOutput: return "non-finite setpoint replaced (joint {}, value {})";
    case EventCode::ActualStateInvalid: return "measured state invalid for the model (chain {}, value {})";
    case EventCode::DriveFault: return "drive {} fault or dropped out (state {}): quick stop all";
    case EventCode::HeartbeatLost: return "drive {} heartbeat lost (value {}): quick stop all";
    case EventCode::FeedbackLost: return "drive {} feedback lost ({} cycles): disable all";
    case EventCode::EnableTimeout: return "drive {} did not reach operation enabled (state {})";
    case EventCode::BootTimeout: return "drives not booted in time (index {}, value {})";
    case EventCode::StopComplete: return "controlled stop complete (index {}, value {})";
    case EventCode::StopFallback: return "stop path not feasible: quick stop (index {}, value {})";
    case EventCode::TrajectoryEnd: return "trajectory end (index {}, value {})";
    case EventCode::BadPayload: return "payload refused (index {}, value {} kg)";
    case EventCode::BootFailed: return "boot failed (drive {}, value {}): no drive started, nothing enabled";
  }
  return "event (index {}, value {})";
}

rt::LogLevel event_level(EventCode c) {
  switch (c) {
    case EventCode::StateChanged:
    case EventCode::StopComplete:
    case EventCode::TrajectoryEnd: return rt::LogLevel::Info;
    case EventCode::DriveFault:
    case EventCode::HeartbeatLost:
    case EventCode::FeedbackLost:
    case EventCode::EnableTimeout:
    case EventCode::BootTimeout:
    case EventCode::BootFailed:
    case EventCode::StopFallback:
    case EventCode::NonFiniteOutput: return rt::LogLevel::Error;
    default: return rt::LogLevel::Warn;
  }
}

rt::LogArg arg_i(std::int64_t v) {
  rt::LogArg a;
  a.kind = rt::LogArg::Kind::Int;
  a.i = v;
  return a;
}
rt::LogArg arg_u(std::uint64_t v) {
  rt::LogArg a;
  a.kind = rt::LogArg::Kind::Uint;
  a.u = v;
  return a;
}
rt::LogArg arg_d(double v) {
  rt::LogArg a;
  a.kind = rt::LogArg::Kind::Double;
  a.d = v;
  return a;
}

template <std::size_t N>
void copy4(std::array<double, 4>& dst, const model::Vec4& v) {
  for (std::size_t i = 0; i < N; ++i) dst[i] = v[static_cast<Eigen::Index>(i)];
}

}  // namespace

Node::Node(const NodeConfig& cfg, io::Transport& bus, rt::LogQueue* log, TelemetryRing* telemetry)
    : cfg_(cfg),
      bus_(bus),
      log_(log),
      telemetry_(telemetry),
      master_(std::make_unique<canopen::Master>()),
      controller_(std::make_unique<control::Controller>(cfg_.robot.params, cfg_.control)),
      assembler_(cfg_.pose.layout),
      sink_(std::make_unique<canopen::FrameSink>()) {
  last_cmd_.fill(control::DriveCommand::None);
}

Node::~Node() = default;

bool Node::configure(std::string& error) {
  if (const char* why = control::validate(cfg_.control)) {
    error = std::string("control: ") + why;
    return false;
  }
  // The heartbeat consumer times count from the frames' reception where the bus stamps
  // them on the cycle's clock (SocketCAN; not the in-process loopback of the simulations).
  cfg_.master.rx_timestamps = bus_.monotonic_rx_timestamps();
  // The drives boot when the supervisor leaves idle (a start), not before.
  cfg_.master.boot_on_request = true;
  if (!master_->configure(cfg_.master)) {
    error = std::string("bus: ") + master_->error_text();
    return false;
  }
  switch (cfg_.pose.source) {
    case PoseInputKind::Bus: source_.reset(); break;
    case PoseInputKind::TestTrajectory:
      source_ = std::make_unique<control::TestTrajectorySource>(cfg_.control.period, cfg_.pose.t0, cfg_.pose.duration);
      break;
    case PoseInputKind::PickPlace:
      source_ = std::make_unique<control::PickPlaceSource>(cfg_.pose.pick_place, cfg_.control.period, cfg_.pose.t0,
                                                           cfg_.pose.duration);
      break;
    case PoseInputKind::File: {
      try {
        config::TrajectoryFile f = config::read_trajectory_csv(cfg_.pose.file);
        if (f.samples.empty()) {
          error = cfg_.pose.file + ": no samples";
          return false;
        }
        // Sample j is the pose for the (j+1)-th SYNC: the file must be sampled at the period.
        for (std::size_t j = 1; j < f.samples.size(); ++j) {
          const double dt = f.samples[j].t - f.samples[j - 1].t;
          if (std::abs(dt - cfg_.control.period) > 1e-6 * cfg_.control.period + 1e-9) {
            error = config::format_error(cfg_.pose.file, f.lines[j], "t",
                                         "step " + std::to_string(dt) + " s (expected the control period " +
                                             std::to_string(cfg_.control.period) + " s)");
            return false;
          }
        }
        const bool d = f.has_derivatives;
        source_ = std::make_unique<control::TrajectoryPoseSource>(std::move(f.samples), d, d);
      } catch (const config::ConfigError& e) {
        error = e.what();
        return false;
      }
      break;
    }
  }
  controller_->set_pose_source(source_.get());
  return true;
}

void Node::drain(std::uint64_t now) noexcept {
  const bool consumer = !cfg_.master.sync_producer;
  for (int batch = 0; batch < 16; ++batch) {
    const bool leftover = rx_pos_ < rx_n_;  // frames behind the last cycle's SYNC come first
    if (!leftover) {
      rx_pos_ = 0;
      rx_n_ = bus_.receive(rx_.data(), rx_.size());
      if (rx_n_ == 0) break;
    }
    const bool more = leftover || rx_n_ == rx_.size();  // the transport may hold more
    while (rx_pos_ < rx_n_) {
      const canopen::CanFrame& f = rx_[rx_pos_++];
      if (cfg_.pose.source == PoseInputKind::Bus && assembler_.push(f)) continue;
      if (consumer && f.id == canopen::kSyncId && (f.flags & (canopen::CanFrame::kErr | canopen::CanFrame::kExt)) == 0) {
        if (master_->cycle_pending()) ++syncs_missed_;  // a second SYNC before we served the first
        sync_seen_ = true;
        sync_rx_ns_ = f.timestamp_ns;
        master_->on_frame(f, now);
        // Consumer: this SYNC's cycle sees exactly the frames before it on the bus; the
        // ones behind it (e.g. the drives' TPDOs for this SYNC) wait for the next cycle,
        // however fast they came (deterministic in lock-step, see delta-sync).
        return;
      }
      master_->on_frame(f, now);
    }
    if (!more) break;
  }
}

void Node::apply_commands(std::uint64_t now) noexcept {
  using control::DriveCommand;
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    const control::DriveSetpoint& d = out_.drives[i];
    const DriveCommand c = d.command;
    switch (c) {
      case DriveCommand::None: break;
      case DriveCommand::Enable:
        // Retried each cycle until the master accepts it (the drive has booted).
        if (last_cmd_[i] != DriveCommand::Enable && !master_->enable(i, now)) continue;
        break;
      case DriveCommand::Disable:
        if (last_cmd_[i] != DriveCommand::Disable) master_->disable(i);
        break;
      case DriveCommand::QuickStop:
        if (last_cmd_[i] != DriveCommand::QuickStop) master_->quick_stop(i);
        break;
      case DriveCommand::FaultReset: master_->fault_reset(i, now); break;
    }
    last_cmd_[i] = c;
    canopen::JointSetpoint sp;
    if (d.mode == canopen::cia402::kModeCst) {
      sp.q_rad = d.position;
      sp.tau_Nm = d.torque;
    } else {
      sp.q_rad = d.position;
      sp.qd_rad_s = d.velocity_offset;
      sp.tau_Nm = d.torque_offset;
    }
    master_->set_setpoint(i, sp);
  }
}

void Node::control_step(std::uint64_t now, std::int64_t latency_ns) noexcept {
  ++control_cycles_;
  // Feedback of the last SYNC.
  in_.sync_time_ns = check_pose_delay_ ? (cfg_.master.sync_producer ? now : sync_rx_ns_) : 0;
  in_.bus_ready = master_->all_operational();
  in_.boot_failed = -1;
  for (std::size_t i = 0; i < kDriveCount && in_.boot_failed < 0; ++i)
    if (master_->status(i).boot == canopen::BootStep::Failed) in_.boot_failed = static_cast<int>(i);
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    const canopen::JointFeedback fb = master_->feedback(i);
    const canopen::DriveStatus& st = master_->status(i);
    control::DriveFeedback& d = in_.drives[i];
    d.state = fb.state;
    d.position = fb.q_rad;
    d.velocity = fb.qd_rad_s;
    d.torque = fb.tau_Nm;
    d.fresh = fb.fresh;
    d.heartbeat_ok = !st.heartbeat_lost;
  }
  // The pose for t(k+1) from the bus (file and built-in sources are read by the controller).
  in_.has_pose = false;
  if (cfg_.pose.source == PoseInputKind::Bus) {
    std::uint64_t rx = 0;
    if (assembler_.take(in_.pose, rx) == control::PoseAssembleStatus::Complete) {
      in_.has_pose = true;
      in_.pose_rx_time_ns = check_pose_delay_ ? rx : 0;
    }
  }
  // The daemon's requests and the operator's command (one at a time, with a ticket).
  const std::uint32_t req = requests_.exchange(0, std::memory_order_relaxed);
  const std::uint64_t slot = command_slot_.exchange(0, std::memory_order_acq_rel);
  const auto op = static_cast<OperatorCommand>(slot & 0xFFu);
  const bool closing = shutting_down_.load(std::memory_order_relaxed);
  in_.cmd.start = ((req & kRequestStart) != 0 || op == OperatorCommand::Start) && !closing;
  in_.cmd.stop = (req & kRequestStop) != 0 || op == OperatorCommand::Stop;
  in_.cmd.shutdown = (req & kRequestShutdown) != 0;
  in_.cmd.reset = (req & kRequestReset) != 0 || op == OperatorCommand::Reset;

  const SupervisorState before = controller_->state();
  controller_->step(in_, out_);
  if (slot != 0) {
    control::CommandOutcome o = control::CommandOutcome::None;
    switch (op) {
      case OperatorCommand::Start:
        o = closing ? control::CommandOutcome::StartShuttingDown : out_.outcome.start;
        break;
      case OperatorCommand::Stop: o = out_.outcome.stop; break;
      case OperatorCommand::Reset: o = out_.outcome.reset; break;
      case OperatorCommand::None: break;
    }
    command_result_.store(((slot >> 8) << 32) | (static_cast<std::uint64_t>(o) << 16) |
                              (static_cast<std::uint64_t>(op) << 8) | static_cast<std::uint64_t>(out_.state),
                          std::memory_order_release);
  }
  if (out_.state == SupervisorState::Fault && before != SupervisorState::Fault) ++faults_;
  // The master boots the drives while the supervisor is in booting, and gives up what is
  // not operational yet when a stop takes the supervisor back to idle.
  if (out_.state == SupervisorState::Booting && before != SupervisorState::Booting) master_->begin_boot(now);
  if (before == SupervisorState::Booting && out_.state == SupervisorState::Idle) master_->abandon_boot();
  if (out_.state == SupervisorState::Fault && before == SupervisorState::Booting) {
    boot_failed_ = true;
    boot_failed_drive_ = in_.boot_failed;
  }
  state_.store(static_cast<std::uint8_t>(out_.state), std::memory_order_relaxed);
  apply_commands(now);
  log_events(now);
  record_telemetry(now, latency_ns);
}

void Node::log_events(std::uint64_t now) noexcept {
  events_dropped_ += out_.events.dropped;
  if (log_ == nullptr) return;
  for (std::size_t k = 0; k < out_.events.size; ++k) {
    const control::Event& e = out_.events.items[k];
    rt::LogRecord r;
    r.t_ns = static_cast<std::int64_t>(now);
    r.fmt = event_format(e.code);
    r.code = static_cast<std::uint16_t>(kCodeEventBase + static_cast<unsigned>(e.code));
    r.level = event_level(e.code);
    if (e.code == EventCode::StateChanged) {  // index = old state, value = new state
      r.args[0] = arg_u(static_cast<std::uint64_t>(e.index));
      r.args[1] = arg_u(static_cast<std::uint64_t>(e.value));
    } else {
      r.args[0] = arg_i(e.index);
      r.args[1] = arg_d(e.value);
    }
    r.nargs = 2;
    if (!log_->push(r)) ++events_dropped_;
  }
}

void Node::watch_drives(std::uint64_t now) noexcept {
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    const canopen::DriveStatus& st = master_->status(i);
    if (st.error_count != seen_errors_[i]) {
      seen_errors_[i] = st.error_count;
      if (log_ != nullptr) {
        rt::LogRecord r;
        r.t_ns = static_cast<std::int64_t>(now);
        r.fmt = "node {}: drive error kind {} (object 0x{:04X}, code 0x{:08X}); details: deltactl status";
        r.code = kCodeDriveError;
        r.level = rt::LogLevel::Error;
        r.args[0] = arg_u(st.node);
        r.args[1] = arg_u(static_cast<std::uint64_t>(st.error.kind));
        r.args[2] = arg_u(st.error.index);
        r.args[3] = arg_u(st.error.code);
        r.nargs = 4;
        if (!log_->push(r)) ++events_dropped_;
      }
    }
    if (st.emcy_count != seen_emcy_[i]) {
      seen_emcy_[i] = st.emcy_count;
      if (log_ != nullptr) {
        rt::LogRecord r;
        r.t_ns = static_cast<std::int64_t>(now);
        r.fmt = "node {}: EMCY 0x{:04X} (error register 0x{:02X})";
        r.code = kCodeEmcy;
        r.level = st.last_emcy.error_code == 0 ? rt::LogLevel::Info : rt::LogLevel::Error;
        r.args[0] = arg_u(st.node);
        r.args[1] = arg_u(st.last_emcy.error_code);
        r.args[2] = arg_u(st.last_emcy.error_register);
        r.nargs = 3;
        if (!log_->push(r)) ++events_dropped_;
      }
    }
  }
}

void Node::record_telemetry(std::uint64_t now, std::int64_t latency_ns) noexcept {
  if (telemetry_ == nullptr || cfg_.telemetry.decimation == 0 ||
      (control_cycles_ - 1) % cfg_.telemetry.decimation != 0)
    return;
  const control::CycleDiagnostics& g = out_.diag;
  TelemetryRecord r;
  r.cycle = control_cycles_ - 1;
  r.t_ns = static_cast<std::int64_t>(now);
  r.latency_ns = latency_ns;
  r.state = static_cast<std::uint8_t>(out_.state);
  r.pose_flags = g.pose_flags;
  r.guard = static_cast<std::uint8_t>((g.guard.non_finite ? 1 : 0) | (g.guard.position ? 2 : 0) |
                                      (g.guard.step ? 4 : 0) | (g.guard.velocity ? 8 : 0) |
                                      (g.guard.torque ? 16 : 0));
  r.p_d = {g.desired.p.x(), g.desired.p.y(), g.desired.p.z(), g.desired.phi};
  model::Vec3 p;
  if (model::forward_kinematics(cfg_.robot.params, g.actual.q.head<3>(), p).ok())
    r.p = {p.x(), p.y(), p.z()};
  else
    r.p.fill(std::numeric_limits<double>::quiet_NaN());
  copy4<4>(r.q_d, g.target.q);
  copy4<4>(r.qd_d, g.target.qd);
  copy4<4>(r.q, g.actual.q);
  copy4<4>(r.qd, g.actual.qd);
  copy4<4>(r.tau_ff, g.target.tau_ff);
  copy4<4>(r.tau_cmd, g.tau_command);
  for (std::size_t i = 0; i < kDriveCount; ++i) r.tau[i] = in_.drives[i].torque;
  r.payload_est = g.payload_est;
  r.payload_belief = g.payload_belief;
  telemetry_->push(r);
}

void Node::publish(std::uint64_t now) noexcept {
  const std::uint64_t s = seq_.load(std::memory_order_relaxed);
  seq_.store(s + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  NodeStatus& b = board_;
  b.cycles = control_cycles_;
  b.polls = polls_;
  b.time_ns = static_cast<std::int64_t>(now);
  b.state = controller_->state();
  b.mode = cfg_.control.mode;
  b.payload = controller_->payload();
  b.payload_target = controller_->payload_target();
  b.payload_est = controller_->payload_estimate();
  b.all_operational = master_->all_operational();
  b.all_enabled = master_->all_enabled();
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    const canopen::DriveStatus& st = master_->status(i);
    const canopen::JointFeedback fb = master_->feedback(i);
    DriveSnapshot& d = b.drives[i];
    d.node = st.node;
    d.boot = st.boot;
    d.nmt_known = st.nmt_known;
    d.nmt = st.nmt;
    d.state = st.state;
    d.statusword = st.statusword;
    d.controlword = st.controlword;
    d.heartbeat_lost = st.heartbeat_lost;
    d.has_emcy = st.has_emcy;
    d.last_emcy = st.last_emcy;
    d.emcy_count = st.emcy_count;
    d.error = st.error;
    d.error_count = st.error_count;
    d.saturations = st.saturations;
    d.quiet = st.quiet;
    d.rated_torque_mNm = st.rated_torque_mNm;
    d.identity = st.identity;
    d.device_type = st.device_type;
    d.device_name = st.device_name;
    d.hardware_version = st.hardware_version;
    d.software_version = st.software_version;
    d.q = fb.q_rad;
    d.qd = fb.qd_rad_s;
    d.tau = fb.tau_Nm;
  }
  b.bus_load = master_->load();
  b.sync_count = master_->sync_count();
  b.sync_overruns = master_->sync_overruns();
  b.syncs_missed = syncs_missed_;
  const io::TransportStats& ts = bus_.stats();
  b.tx_frames = ts.tx_frames;
  b.rx_frames = ts.rx_frames;
  b.tx_dropped = ts.tx_dropped;
  b.sink_dropped = sink_dropped_;
  b.error_frames = ts.error_frames;
  b.bus_off = ts.bus_off;
  b.pose = controller_->monitor().counters();
  b.guard_interventions = controller_->stats().guard_interventions;
  b.events_dropped = events_dropped_;
  b.telemetry_dropped = telemetry_ != nullptr ? telemetry_->dropped() : 0;
  b.faults = faults_;
  b.boot_failed = boot_failed_;
  b.boot_failed_drive = boot_failed_drive_;
  b.quiescing = master_->quiescing();
  b.quiet = master_->quiesce_done();
  std::atomic_thread_fence(std::memory_order_release);
  seq_.store(s + 2, std::memory_order_release);
}

std::uint32_t Node::post_command(OperatorCommand c) noexcept {
  if (c == OperatorCommand::None) return 0;
  std::uint32_t t = next_ticket_.fetch_add(1, std::memory_order_relaxed) + 1;
  if (t == 0) t = next_ticket_.fetch_add(1, std::memory_order_relaxed) + 1;  // 0 means "none"
  std::uint64_t empty = 0;
  const std::uint64_t v = (static_cast<std::uint64_t>(t) << 8) | static_cast<std::uint64_t>(c);
  return command_slot_.compare_exchange_strong(empty, v, std::memory_order_acq_rel) ? t : 0;
}

bool Node::withdraw_command(std::uint32_t ticket) noexcept {
  std::uint64_t v = command_slot_.load(std::memory_order_acquire);
  while (v != 0 && (v >> 8) == ticket)
    if (command_slot_.compare_exchange_weak(v, 0, std::memory_order_acq_rel)) return true;
  return false;
}

bool Node::command_result(std::uint32_t ticket, CommandResult& out) const noexcept {
  const std::uint64_t v = command_result_.load(std::memory_order_acquire);
  if (ticket == 0 || (v >> 32) != ticket) return false;
  out.ticket = ticket;
  out.outcome = static_cast<control::CommandOutcome>((v >> 16) & 0xFFu);
  out.command = static_cast<OperatorCommand>((v >> 8) & 0xFFu);
  out.state = static_cast<control::SupervisorState>(v & 0xFFu);
  return true;
}

const char* operator_command_name(OperatorCommand c) {
  switch (c) {
    case OperatorCommand::None: return "none";
    case OperatorCommand::Start: return "start";
    case OperatorCommand::Stop: return "stop";
    case OperatorCommand::Reset: return "reset";
  }
  return "?";
}

void Node::read_status(NodeStatus& out) const noexcept {
  for (;;) {
    const std::uint64_t s0 = seq_.load(std::memory_order_acquire);
    if (s0 & 1u) continue;
    std::memcpy(static_cast<void*>(&out), static_cast<const void*>(&board_), sizeof out);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == s0) return;
  }
}

CycleReport Node::cycle(std::uint64_t now_ns, std::int64_t latency_ns) noexcept {
  CycleReport rep;
  ++polls_;
  const io::TransportStats& ts = bus_.stats();
  const std::uint64_t rx0 = ts.rx_frames;
  drain(now_ns);
  rep.received = static_cast<std::size_t>(ts.rx_frames - rx0);
  // Producer: every call is one SYNC period. Consumer: only when a SYNC came in.
  const bool run = cfg_.master.sync_producer || master_->cycle_pending();
  if (run) control_step(now_ns, latency_ns);
  sync_seen_ = false;
  watch_drives(now_ns);
  if (quiesce_requested_.load(std::memory_order_relaxed) && !master_->quiescing()) master_->quiesce(now_ns);
  sink_->clear();
  master_->poll(now_ns, *sink_);
  for (const canopen::CanFrame& f : *sink_)
    if (bus_.send(f) == io::SendResult::Ok) ++rep.sent;
  sink_dropped_ = sink_->dropped();
  publish(now_ns);
  rep.control_cycle = run;
  rep.state = controller_->state();
  return rep;
}

}  // namespace delta::node
