#pragma once
// The controller node: the CANopen master, the controller and one Transport, wired into
// THE cycle. Node::cycle(now_ns) per SYNC period:
//
//   1. drain received frames: pose frames -> PoseFrameAssembler, everything else ->
//      Master::on_frame (TPDOs of the last SYNC, heartbeats, EMCY, SDO, a SYNC in
//      consumer mode; there the drain stops right after the SYNC, so the cycle sees
//      exactly the frames that preceded it on the bus, and the rest waits for the next)
//   2. at SYNC (producer: every call is one period; consumer: a SYNC was received)
//      CycleInput from the master's feedback -> Controller::step -> drive commands and
//      setpoints into the master; the setpoints are for t(k+1), since synchronous RPDOs
//      act at the next SYNC
//   3. Master::poll -> SYNC (producer), RPDOs, then NMT / SDO / heartbeat housekeeping
//      -> Transport::send
//   4. telemetry record, events to the log queue, the status board for readers
//
// Real-time rules: after configure() nothing allocates, locks, logs or throws; the only
// system calls are the transport's CAN I/O. Time is passed in (CLOCK_MONOTONIC ns in the
// daemon, a simulated clock in tests) and must not go backwards. In producer mode pass
// the grid time of the cycle (the deadline), so the SYNC stays on its grid.
//
// Threads: cycle() and everything that changes the node run on one thread; request(),
// set_payload() and read_status() may be called from any thread.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "delta/canopen/master.hpp"
#include "delta/control/controller.hpp"
#include "delta/control/pose_frames.hpp"
#include "delta/control/pose_source.hpp"
#include "delta/io/transport.hpp"
#include "delta/node/config.hpp"
#include "delta/node/telemetry.hpp"
#include "delta/rt/log.hpp"

namespace delta::node {

/// Operator requests (bits), taken by the next cycle.
enum Request : std::uint32_t {
  kRequestStart = 1u << 0,     ///< boot (if needed), enable, follow the poses
  kRequestStop = 1u << 1,      ///< controlled stop, stay enabled
  kRequestShutdown = 1u << 2,  ///< controlled stop, then disable (Idle)
  kRequestReset = 1u << 3,     ///< fault reset -> Idle
};

/// An operator's command (deltactl start | stop | reset), taken by the next control cycle
/// with a ticket so that the caller learns what it did (post_command, command_result).
enum class OperatorCommand : std::uint8_t { None, Start, Stop, Reset };
const char* operator_command_name(OperatorCommand c);

/// What a control cycle did with a posted command.
struct CommandResult {
  std::uint32_t ticket = 0;
  OperatorCommand command = OperatorCommand::None;
  control::CommandOutcome outcome = control::CommandOutcome::None;
  control::SupervisorState state = control::SupervisorState::Idle;  ///< after the cycle
};

/// One drive as readers see it.
struct DriveSnapshot {
  std::uint8_t node = 0;
  canopen::BootStep boot = canopen::BootStep::Idle;
  bool nmt_known = false;
  canopen::NmtState nmt = canopen::NmtState::BootUp;
  canopen::cia402::State state = canopen::cia402::State::Unknown;
  std::uint16_t statusword = 0;
  std::uint16_t controlword = 0;
  bool heartbeat_lost = false;
  bool has_emcy = false;
  canopen::EmcyMsg last_emcy{};
  std::uint32_t emcy_count = 0;
  canopen::DriveError error{};
  std::uint32_t error_count = 0;
  std::uint32_t saturations = 0;
  canopen::QuietReport quiet{};  ///< how far the drive was left quiet (quiesce)
  double rated_torque_mNm = 0.0;
  double q = 0.0, qd = 0.0, tau = 0.0;  ///< last feedback [rad, rad/s, N m]
  // what the boot read: 0x1018, 0x1000, 0x1008 / 0x1009 / 0x100A ("" if absent)
  canopen::Identity identity{};
  std::uint32_t device_type = 0;
  std::array<char, canopen::kSdoMaxData + 1> device_name{}, hardware_version{}, software_version{};
};

/// Everything the status socket reports, copied by the cycle (plain data).
struct NodeStatus {
  std::uint64_t cycles = 0;         ///< control cycles run
  std::uint64_t polls = 0;          ///< cycle() calls
  std::int64_t time_ns = 0;         ///< time of the last cycle
  control::SupervisorState state = control::SupervisorState::Idle;
  control::ControlMode mode = control::ControlMode::CspTorque;
  double payload = 0.0;              ///< the model's belief this cycle [kg]
  double payload_target = 0.0;       ///< where it ramps to [kg]
  double payload_est = 0.0;          ///< the online estimate [kg] (control.payload_estimation); NaN when off
  bool all_operational = false;
  bool all_enabled = false;
  std::array<DriveSnapshot, kDriveCount> drives{};
  canopen::BusLoad bus_load{};
  std::uint64_t sync_count = 0;
  std::uint64_t sync_overruns = 0;
  std::uint64_t syncs_missed = 0;   ///< consumer: SYNCs that arrived while one was pending
  std::uint64_t tx_frames = 0, rx_frames = 0, tx_dropped = 0, sink_dropped = 0;
  std::uint64_t error_frames = 0, bus_off = 0;
  control::PoseMonitorCounters pose{};
  std::uint64_t guard_interventions = 0;
  std::uint64_t events_dropped = 0;
  std::uint64_t telemetry_dropped = 0;
  std::uint64_t faults = 0;         ///< entries into Fault
  bool boot_failed = false;         ///< the boot failed (a drive's, or not all booted in time): none was started
  int boot_failed_drive = -1;       ///< the drive whose boot failed; -1 = the boot time-out
  bool quiescing = false;           ///< quiesce() under way or done
  bool quiet = false;               ///< every drive left quiet (see canopen/master.hpp)
};

/// What one cycle() did.
struct CycleReport {
  bool control_cycle = false;  ///< the controller stepped (a SYNC period)
  control::SupervisorState state = control::SupervisorState::Idle;
  std::size_t received = 0;
  std::size_t sent = 0;
};

class Node {
 public:
  /// `cfg` is copied. `log` (optional) receives the cycle's events; `telemetry`
  /// (optional) one record per `cfg.telemetry.decimation` control cycles.
  Node(const NodeConfig& cfg, io::Transport& bus, rt::LogQueue* log = nullptr,
       TelemetryRing* telemetry = nullptr);
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  /// Load time: configures the master and loads the pose source (trajectory file).
  /// Returns false with a one-line reason.
  bool configure(std::string& error);

  /// THE cycle (see the top of this file). No allocation, lock, logging or exception.
  CycleReport cycle(std::uint64_t now_ns, std::int64_t latency_ns = 0) noexcept;

  /// Any thread. Requests of the daemon itself (start at launch, shutdown on a signal);
  /// what they did is not reported.
  void request(std::uint32_t bits) noexcept { requests_.fetch_or(bits, std::memory_order_relaxed); }
  /// Any thread: post an operator command for the next control cycle. Returns its ticket
  /// (> 0), or 0 while another posted command has not been taken yet (one at a time).
  std::uint32_t post_command(OperatorCommand c) noexcept;
  /// Any thread: withdraw a posted command that no cycle has taken yet. True: withdrawn,
  /// nothing was or will be done with it; false: a cycle has taken it (see command_result).
  bool withdraw_command(std::uint32_t ticket) noexcept;
  /// Any thread: the result of `ticket` once a cycle took it (false while pending).
  bool command_result(std::uint32_t ticket, CommandResult& out) const noexcept;
  /// Any thread: from now on a start (request or command) is refused; set by the daemon
  /// when it begins its shutdown, never cleared.
  void begin_shutdown() noexcept { shutting_down_.store(true, std::memory_order_relaxed); }
  /// Any thread: leave the drives quiet for the daemon's exit (canopen::Master::quiesce:
  /// disabled, consumer heartbeat off, pre-operational), from the next cycle() on. Ask
  /// once the supervisor is idle or in fault; NodeStatus::quiet tells when it is done.
  void quiesce() noexcept { quiesce_requested_.store(true, std::memory_order_relaxed); }
  bool set_payload(double kg) noexcept { return controller_->set_payload(kg); }
  /// Consistent copy of the status board (any thread; retries while the cycle writes).
  void read_status(NodeStatus& out) const noexcept;

  // Cycle thread only.
  [[nodiscard]] const canopen::Master& master() const { return *master_; }
  [[nodiscard]] canopen::Master& master() { return *master_; }
  [[nodiscard]] const control::Controller& controller() const { return *controller_; }
  [[nodiscard]] const control::CycleOutput& last_output() const { return out_; }
  [[nodiscard]] const NodeConfig& config() const { return cfg_; }
  /// The state, readable from any thread.
  [[nodiscard]] control::SupervisorState state() const noexcept {
    return static_cast<control::SupervisorState>(state_.load(std::memory_order_relaxed));
  }

  /// Do not compare pose receive times with the SYNC time (tests on a simulated clock).
  void set_check_pose_delay(bool on) { check_pose_delay_ = on; }
  /// Load time, after configure(): follow `src` instead of the configured pose input
  /// (`src` must outlive the node; nullptr = the bus). The soak's looping source.
  void set_pose_source(const control::PoseSource* src) { controller_->set_pose_source(src); }

 private:
  void drain(std::uint64_t now) noexcept;
  void control_step(std::uint64_t now, std::int64_t latency_ns) noexcept;
  void apply_commands(std::uint64_t now) noexcept;
  void log_events(std::uint64_t now) noexcept;
  void watch_drives(std::uint64_t now) noexcept;
  void record_telemetry(std::uint64_t now, std::int64_t latency_ns) noexcept;
  void publish(std::uint64_t now) noexcept;

  NodeConfig cfg_;
  io::Transport& bus_;
  rt::LogQueue* log_;
  TelemetryRing* telemetry_;
  std::unique_ptr<canopen::Master> master_;
  std::unique_ptr<control::PoseSource> source_;
  std::unique_ptr<control::Controller> controller_;
  control::PoseFrameAssembler assembler_;
  std::unique_ptr<canopen::FrameSink> sink_;
  std::array<canopen::CanFrame, 64> rx_{};
  std::size_t rx_pos_ = 0, rx_n_ = 0;  ///< received frames not yet handled: rx_[rx_pos_, rx_n_)
  control::CycleInput in_{};
  control::CycleOutput out_{};
  std::array<control::DriveCommand, kDriveCount> last_cmd_{};
  std::array<std::uint32_t, kDriveCount> seen_errors_{};
  std::array<std::uint32_t, kDriveCount> seen_emcy_{};
  std::atomic<std::uint32_t> requests_{0};
  std::atomic<std::uint64_t> command_slot_{0};    ///< ticket << 8 | OperatorCommand; 0 = empty
  std::atomic<std::uint64_t> command_result_{0};  ///< ticket << 32 | outcome << 16 | command << 8 | state
  std::atomic<std::uint32_t> next_ticket_{0};
  std::atomic<bool> shutting_down_{false};
  std::atomic<bool> quiesce_requested_{false};
  std::atomic<std::uint8_t> state_{0};
  bool check_pose_delay_ = true;
  bool sync_seen_ = false;
  std::uint64_t sync_rx_ns_ = 0;
  std::uint64_t syncs_missed_ = 0;
  std::uint64_t control_cycles_ = 0;
  std::uint64_t polls_ = 0;
  std::uint64_t faults_ = 0;
  bool boot_failed_ = false;
  int boot_failed_drive_ = -1;
  std::uint64_t events_dropped_ = 0;
  std::uint64_t sink_dropped_ = 0;
  model::KinData kd_{};

  // Status board: a seqlock around a plain copy.
  alignas(64) std::atomic<std::uint64_t> seq_{0};
  NodeStatus board_{};
};

}  // namespace delta::node
