#pragma once
// The CANopen master for the drives of one robot: pure protocol. Frames come in through
// on_frame(), frames go out through poll() into a fixed-capacity FrameSink; time is passed
// in (nanoseconds, any monotonic clock). No sockets, no threads, no allocation after
// configure().
//
// Cycle order (one control period):
//   1. SYNC                     master (producer mode) or an external node (consumer mode:
//                               on_frame(SYNC) marks the cycle, the next poll() serves it)
//   2. RPDOs  master -> drives  controlword + setpoints last given with set_setpoint();
//                               synchronous RPDOs take effect at the NEXT SYNC, so the
//                               controller computes them for t(k+1)
//   3. TPDOs  drives -> master  statusword and actual values sampled at this SYNC, read with
//                               feedback() before the next cycle's set_setpoint()
// poll() emits 1 and 2 first in the sink, then housekeeping (NMT, SDO, heartbeat).
//
// Per drive, the boot runs as a state machine inside on_frame()/poll():
//   NMT reset communication (optional) -> wait for boot-up (or any heartbeat)
//   -> the SDO sequence of boot.hpp: identity 0x1018, device type 0x1000 (refused unless
//      CiA 402), 0x1008/0x1009/0x100A (read if present), 0x6502 (refuse an unsupported
//      mode), 0x6076 when not configured, 0x6060, the safety reactions 0x6007 / 0x605A /
//      0x6072 and 0x1006, configured extra writes, PDO communication and mapping objects
//      (RPDO1..4, TPDO1..4; unused ones disabled), 0x1017 and 0x1016:1
//   -> configured: wait for the others
//   -> NMT start (all together, once every drive is configured) -> wait for operational.
// A failed step leaves the drive pre-operational and never enabled; the error names the
// node, the object and the abort code. No drive is NMT-started while another has failed
// or not finished its configuration: a robot runs with all its drives or none (the
// healthy ones stay pre-operational, PDOs off). A drive that reboots later is started
// again as soon as it is configured (the others are operational then).
// With MasterConfig::boot_on_request the boot begins at begin_boot() (the node: when
// its supervisor leaves idle), abandon_boot() undoes what has not reached operational.
//
// quiesce() leaves the drives quiet for the master's going away (the daemon's exit):
// every drive this master enabled is disabled (controlword shutdown, confirmed by its
// statusword or 0.5 s), then every drive heard on the bus gets 0x1016:1 = 0 (its
// consumer heartbeat of the master off, confirmed by SDO) and NMT enter pre-operational
// (PDOs off). Drives never heard are left alone. quiesce_done() once all are through.
#include <array>
#include <cstddef>
#include <cstdint>

#include "delta/canopen/boot.hpp"
#include "delta/canopen/busload.hpp"
#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/canopen/cia402_driver.hpp"
#include "delta/canopen/drive_config.hpp"
#include "delta/canopen/frame.hpp"
#include "delta/canopen/pdo.hpp"
#include "delta/canopen/pdo_plan.hpp"
#include "delta/canopen/scaling.hpp"
#include "delta/canopen/sdo_client.hpp"

namespace delta::canopen {

inline constexpr std::size_t kMaxDrives = 8;

/// Fixed-capacity output buffer for frames; the caller sends and clears it.
class FrameSink {
 public:
  static constexpr std::size_t kCapacity = 64;
  bool push(const CanFrame& f) {
    if (n_ >= kCapacity) {
      ++dropped_;
      return false;
    }
    frames_[n_++] = f;
    return true;
  }
  void clear() { n_ = 0; }
  [[nodiscard]] std::size_t size() const { return n_; }
  [[nodiscard]] bool empty() const { return n_ == 0; }
  [[nodiscard]] const CanFrame& operator[](std::size_t i) const { return frames_[i]; }
  [[nodiscard]] const CanFrame* begin() const { return frames_.data(); }
  [[nodiscard]] const CanFrame* end() const { return frames_.data() + n_; }
  [[nodiscard]] std::uint64_t dropped() const { return dropped_; }

 private:
  std::array<CanFrame, kCapacity> frames_{};
  std::size_t n_ = 0;
  std::uint64_t dropped_ = 0;
};

struct MasterConfig {
  std::uint8_t node_id = 127;               ///< the master's own heartbeat id
  std::int64_t cycle_period_ns = 2'000'000;  ///< SYNC period
  bool sync_producer = true;                ///< false: an external SYNC drives the cycle
  std::uint16_t heartbeat_period_ms = 100;  ///< master heartbeat producer; 0 = off
  std::int64_t sdo_timeout_ns = 100'000'000;
  std::int64_t boot_timeout_ns = 3'000'000'000;   ///< boot-up and operational wait, per drive
  std::int64_t enable_timeout_ns = 1'000'000'000;  ///< to reach operation enabled
  std::int64_t fault_reset_timeout_ns = 1'000'000'000;
  bool fd = false;       ///< CAN FD bus
  BusTiming bus{};       ///< bit rates (FD data rate used when fd)
  double bus_load_ceiling = 0.8;  ///< refused above this load fraction
  /// Frames of the pose interpolator sharing the bus, per cycle.
  unsigned interpolator_frames = 0;
  std::uint8_t interpolator_len = 8;
  std::array<DriveConfig, kMaxDrives> drives{};
  std::size_t drive_count = 0;
  /// false: each drive boots from the first poll(); true: nothing but SYNC and the
  /// master's heartbeat goes out until begin_boot().
  bool boot_on_request = false;
  /// Heartbeat consumer times from the frames' receive timestamps (CanFrame::timestamp_ns,
  /// on the clock of now_ns, as CiA 301 counts them from the reception) instead of from the
  /// call that handed the frame in. Set only when the transport's stamps are on that clock
  /// (io::Transport::monotonic_rx_timestamps); a stamp later than now_ns counts as now_ns.
  bool rx_timestamps = false;
};

/// Which traffic a budget counts.
///   WorstCase  every PDO at its highest rate: synchronous PDOs every n-th SYNC (type n;
///              type 0: every SYNC), event-driven RPDOs once per max(cycle, inhibit time),
///              event-driven TPDOs once per inhibit time (the drive's 0x18xx:3)
///   Streaming  what a steady stream of setpoints carries: synchronous PDOs as above,
///              event-driven RPDOs that map a setpoint (target, offset) every cycle, those
///              that map commands only (controlword, mode) at their event timer (0 = never),
///              event-driven TPDOs as in the worst case
/// Both add SYNC, heartbeats of master and drives (amortised over the cycle) and the
/// interpolator's frames.
enum class LoadCase : std::uint8_t { WorstCase, Streaming };

/// The frames of one cycle of this configuration, for the bus-load budget.
CycleTraffic cycle_traffic(const MasterConfig& c, LoadCase which = LoadCase::WorstCase);
/// The budget the master refuses a configuration on (LoadCase::WorstCase).
BusLoad bus_load(const MasterConfig& c);
/// The same for a steady stream (LoadCase::Streaming): what a capture of the streaming
/// cycles shows.
BusLoad bus_load_streaming(const MasterConfig& c);

enum class BootStep : std::uint8_t {
  Idle,
  WaitBootUp,
  Sdo,             ///< identity, modes, mode, PDOs, heartbeats, rated torque
  Configured,      ///< SDO configuration done; NMT start once every drive is here
  WaitOperational,
  Operational,
  Failed,
};
const char* boot_step_name(BootStep s);

enum class DriveErrorKind : std::uint8_t {
  None,
  NoBootUp,          ///< no boot-up / heartbeat within the boot time-out
  NotOperational,    ///< NMT start sent, no operational heartbeat within the boot time-out
  SdoAbort,          ///< index:sub, code = abort code, expected = 1 for a write
  SdoTimeout,        ///< index:sub
  SdoProtocol,       ///< index:sub, code = abort code sent
  IdentityMismatch,  ///< index:sub of the field, code = read, expected = configured
  DeviceTypeMismatch,  ///< 0x1000: code = read (its low 16 bits are not 402)
  ModeUnsupported,   ///< code = 0x6502 value, expected = configured mode
  RatedTorqueZero,   ///< 0x6076 read as 0
  HeartbeatLost,     ///< code = time since the last heartbeat in ms
  UnexpectedBootUp,  ///< boot-up message after boot: the drive restarted
  EnableTimeout,     ///< last_state = the state it stuck in
  FaultResetFailed,
};

struct DriveError {
  DriveErrorKind kind = DriveErrorKind::None;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t code = 0;
  std::uint32_t expected = 0;
  cia402::State last_state = cia402::State::Unknown;
  std::uint64_t time_ns = 0;
  /// IdentityMismatch: where the expected value comes from (DriveConfig::expected_source,
  /// e.g. the EDS file and line; owned by the master, nullptr or "" = the configuration).
  const char* source = nullptr;
};
/// E.g. "node 2: SDO write 0x1600:01 aborted: 0x06040041 object cannot be mapped to the
/// PDO", "node 4: heartbeat lost (no heartbeat for 251 ms)". snprintf semantics.
int format_drive_error(std::uint8_t node, const DriveError& e, char* buf, std::size_t size);

/// How far quiesce() got with a drive.
enum class QuietStep : std::uint8_t {
  None,       ///< not quiescing
  Disabling,  ///< disable controlword sent, waiting for the statusword
  Disarm,     ///< SDO 0x1016:1 = 0 under way
  Done,       ///< NMT pre-operational sent (or nothing to do: never heard)
};

struct QuietReport {
  QuietStep step = QuietStep::None;
  bool heard = false;           ///< the drive was heard on the bus (heartbeat or boot-up)
  bool enabled_here = false;    ///< this master had enabled it (and so disabled it)
  bool disabled = false;        ///< its statusword showed it disabled after that
  bool consumer_off = false;    ///< 0x1016:1 = 0 confirmed (or no consumer configured)
  bool preoperational = false;  ///< NMT enter pre-operational sent
};

struct DriveStatus {
  std::uint8_t node = 0;
  BootStep boot = BootStep::Idle;
  QuietReport quiet{};
  DriveError error{};             ///< most recent error (kind None if none)
  std::uint32_t error_count = 0;
  bool nmt_known = false;
  NmtState nmt = NmtState::BootUp;  ///< from the last heartbeat
  bool heartbeat_seen = false;
  std::uint64_t last_heartbeat_ns = 0;
  bool heartbeat_monitored = false;
  bool heartbeat_lost = false;
  Identity identity{};
  std::uint32_t device_type = 0;      ///< 0x1000
  /// 0x1008 device name, 0x1009 hardware version, 0x100A software version as read at boot
  /// (NUL-terminated; empty when the drive does not have the object).
  std::array<char, kSdoMaxData + 1> device_name{}, hardware_version{}, software_version{};
  std::uint32_t supported_modes = 0;  ///< 0x6502
  double rated_torque_mNm = 0.0;
  cia402::State state = cia402::State::Unknown;  ///< from the last statusword
  std::uint16_t statusword = 0;
  std::uint16_t controlword = 0;
  bool has_emcy = false;
  EmcyMsg last_emcy{};
  std::uint64_t emcy_time_ns = 0;
  std::uint32_t emcy_count = 0;
  std::uint32_t tpdo_received = 0;
  std::uint32_t tpdo_errors = 0;     ///< malformed TPDOs (length, flags)
  std::uint32_t saturations = 0;     ///< setpoints clipped by scaling limits
  bool enable_timed_out = false;
  bool dropped_out = false;          ///< left operation enabled without being asked
};

/// Setpoint of one joint in SI: crank angle [rad], speed [rad/s], torque at the crank [N m].
/// CSP: q -> 0x607A, qd -> 0x60B1 offset, tau -> 0x60B2 offset. CST: tau -> 0x6071.
/// CSV: qd -> 0x60FF, tau -> 0x60B2.
struct JointSetpoint {
  double q_rad = 0.0;
  double qd_rad_s = 0.0;
  double tau_Nm = 0.0;
};

/// Feedback in SI. What the TPDOs do not carry is derived or marked:
///   qd  0x606C velocity actual when mapped; else estimated from the positions 0x6064 of
///       the last TPDOs and the SYNCs they answer: (3 q(k) - 4 q(k-1) + q(k-2)) / (2 T)
///       over three consecutive cycles (exact at constant acceleration, the velocity at
///       the sample instant), (q(k) - q(j)) / ((k - j) T) across a gap, 0 before two samples
///   tau 0x6077 torque actual when mapped; else NaN (the drive does not report it)
struct JointFeedback {
  double q_rad = 0.0;
  double qd_rad_s = 0.0;
  double tau_Nm = 0.0;
  bool velocity_estimated = false;  ///< qd from positions (0x606C not mapped)
  std::uint16_t statusword = 0;
  cia402::State state = cia402::State::Unknown;
  bool fresh = false;  ///< a TPDO arrived since the last SYNC
  std::uint64_t sync_count = 0;  ///< cycle in which the last TPDO arrived
};

struct PollResult {
  bool cycle = false;  ///< SYNC emitted (producer) or served (consumer) in this poll
  std::uint64_t sync_count = 0;
};

/// The master holds all its state inline (about 150 kB for kMaxDrives drives, most of it
/// the boot sequences): create it once at start, statically or on the heap, not on a small
/// thread stack.
class Master {
 public:
  /// Validate and take the configuration; resets all drives to Idle. On error returns
  /// false with the reason in error_text() (which also holds the bus load figure).
  bool configure(const MasterConfig& c);
  [[nodiscard]] const char* error_text() const { return error_.data(); }
  [[nodiscard]] const MasterConfig& config() const { return cfg_; }
  [[nodiscard]] const BusLoad& load() const { return load_; }  ///< worst case (LoadCase::WorstCase)
  [[nodiscard]] const BusLoad& streaming_load() const { return streaming_load_; }

  void on_frame(const CanFrame& f, std::uint64_t now_ns);
  PollResult poll(std::uint64_t now_ns, FrameSink& out);
  /// Consumer mode: a SYNC was received and not yet served by poll().
  [[nodiscard]] bool cycle_pending() const { return sync_pending_; }

  // NMT master (node 0 = all).
  void nmt(NmtCommand cmd, std::uint8_t node);

  // CiA 402 per drive (index into the configured drives). enable() refuses a drive that
  // has not finished booting.
  bool enable(std::size_t i, std::uint64_t now_ns);
  void disable(std::size_t i);
  void quick_stop(std::size_t i);
  void fault_reset(std::size_t i, std::uint64_t now_ns);
  bool enable_all(std::uint64_t now_ns);
  void quick_stop_all();

  /// Boot the drives (boot_on_request): those not booted yet and those whose boot failed.
  void begin_boot(std::uint64_t now_ns);
  /// Stop booting: drives not operational yet go back to idle (pre-operational; NMT
  /// enter pre-operational for those already started). Operational ones stay.
  void abandon_boot();
  /// A drive's boot failed (the others are held pre-operational).
  [[nodiscard]] bool boot_failed() const;
  /// Leave the drives quiet (see the top of this file); enable() is refused from now on.
  void quiesce(std::uint64_t now_ns);
  [[nodiscard]] bool quiescing() const { return quiesce_; }
  [[nodiscard]] bool quiesce_done() const;

  /// Setpoint in SI, encoded into the next cycle's RPDOs. While the drive is not in
  /// operation enabled, CSP sends the actual position and zero offsets instead, so
  /// enabling never jumps. Returns false if a value was clipped.
  bool set_setpoint(std::size_t i, const JointSetpoint& sp);
  [[nodiscard]] JointFeedback feedback(std::size_t i) const;
  [[nodiscard]] const ProcessValues& process_values(std::size_t i) const { return d_[i].pv; }
  [[nodiscard]] const PdoPlan& pdo_plan(std::size_t i) const { return d_[i].plan; }

  [[nodiscard]] std::size_t drive_count() const { return cfg_.drive_count; }
  [[nodiscard]] const DriveStatus& status(std::size_t i) const { return d_[i].st; }
  [[nodiscard]] std::int64_t heartbeat_age_ns(std::size_t i, std::uint64_t now_ns) const;
  [[nodiscard]] bool all_operational() const;
  [[nodiscard]] bool all_enabled() const;
  [[nodiscard]] SdoClient& sdo(std::size_t i) { return d_[i].sdo; }

  [[nodiscard]] std::uint64_t sync_count() const { return sync_count_; }
  [[nodiscard]] std::uint64_t sync_overruns() const { return sync_overruns_; }
  [[nodiscard]] std::uint64_t foreign_sync() const { return foreign_sync_; }
  [[nodiscard]] std::uint64_t frames_ignored() const { return frames_ignored_; }

 private:
  struct Drive {
    DriveConfig cfg{};
    Scaler scaler{};
    SdoClient sdo{};
    cia402::Driver driver{};
    DriveStatus st{};
    ProcessValues pv{};
    BootPlan boot{};
    std::size_t op_next = 0;
    bool op_in_flight = false;
    bool booted = false;  ///< boot-up / heartbeat seen in WaitBootUp
    bool enabled_here = false;  ///< this master asked it to enable (quiesce disables it)
    std::uint64_t deadline_ns = 0;
    std::uint64_t quiet_deadline_ns = 0;
    std::uint64_t tpdo_sync = 0;
    PdoPlan plan{};
    /// Event-driven RPDOs: the payload last sent and when (per plan.rx entry).
    struct EventState {
      bool sent = false;
      std::uint64_t last_ns = 0;
      std::uint64_t last_sync = 0;
      std::uint8_t len = 0;
      std::array<std::uint8_t, kFdPdoBytes> data{};
    };
    std::array<EventState, 4> events{};
    std::array<std::uint64_t, 4> inhibit_cycles{};  ///< per plan.rx entry
    /// The last three positions 0x6064 and the SYNC each answers (velocity estimate).
    std::array<std::int32_t, 3> pos{};
    std::array<std::uint64_t, 3> pos_sync{};
    std::uint8_t pos_count = 0;
  };

  void fail(Drive& d, const DriveError& e);
  void boot_poll(Drive& d, std::uint64_t now, FrameSink& out);
  void handle_result(Drive& d, const SdoResult& r, std::uint64_t now);
  void emit_cycle(std::uint64_t now, FrameSink& out);
  void emit_event_pdo(Drive& d, std::size_t k, const ProcessValues& pv, std::uint64_t now, FrameSink& out);
  [[nodiscard]] double estimated_velocity(const Drive& d) const;
  void restart_boot(Drive& d, bool send_reset);
  void start_configured(std::uint64_t now, FrameSink& out);
  void quiet_poll(Drive& d, std::uint64_t now, FrameSink& out);
  [[gnu::format(printf, 2, 3)]] bool set_error(const char* fmt, ...);

  MasterConfig cfg_{};
  BusLoad load_{};
  BusLoad streaming_load_{};
  std::array<Drive, kMaxDrives> d_{};
  std::array<char, 320> error_{};
  std::array<CanFrame, 16> nmt_q_{};
  std::size_t nmt_n_ = 0;
  bool configured_ = false;
  bool started_ = false;
  bool boot_requested_ = false;
  bool quiesce_ = false;
  bool sync_pending_ = false;
  std::uint64_t next_sync_ns_ = 0;
  std::uint64_t next_hb_ns_ = 0;
  std::uint64_t sync_count_ = 0;
  std::uint64_t sync_overruns_ = 0;
  std::uint64_t foreign_sync_ = 0;
  std::uint64_t frames_ignored_ = 0;
};

}  // namespace delta::canopen
