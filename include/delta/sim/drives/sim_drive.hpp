#pragma once
// One simulated CiA 402 servo drive on a CANopen bus (CiA 301 slave).
//
// What it does, frames in and frames out (no transport, no clock of its own):
//  - NMT slave: boot-up frame at start(), pre-operational / operational / stopped,
//    reset node (all objects to their defaults) and reset communication (0x1000-0x1FFF).
//    Stopped: only NMT and heartbeat. Pre-operational: SDO, SYNC, EMCY, no PDO.
//  - SDO server (expedited and segmented, canopen/sdo_segmented.hpp) over the object
//    dictionary listed in sim_drive.cpp, with CiA 301 abort codes: no object 0x06020000, no
//    sub-index 0x06090011, read-only 0x06010002, length mismatch 0x06070010, value range
//    0x06090030, unknown command 0x05040001, toggle bit 0x05030000. Strings: 0x1008 device
//    name, 0x1009 hardware and 0x100A software version (const, DriveParams::device_strings),
//    0x2010 axis name (rw, VISIBLE_STRING of up to 32 bytes, a vendor object).
//  - PDOs as mapped by the master: 4 RPDOs (0x1400/0x1600) and 4 TPDOs (0x1800/0x1A00).
//    Write rules: COB-ID changes only while the PDO is invalid (bit 31) else 0x06090030;
//    mapping sub-indices only while the PDO is invalid and sub 0 is 0, else 0x06010000;
//    an object that does not exist, is not mappable that way, or has another bit length:
//    0x06040041; more than 8 entries or more than 64 bits: 0x06040042.
//    RPDO transmission types 0..240 take effect at the next SYNC, 254/255 at once.
//    TPDO types 1..240 are sent every n-th SYNC, 0 on SYNC when the data changed,
//    254/255 when the mapped data change and by the event timer (sub 5, ms), never sooner
//    than the inhibit time (sub 3, 100 us) after the last one. A short RPDO -> EMCY 0x8210,
//    ignored.
//  - SYNC: first the TPDOs (actual values at the SYNC instant), then pending RPDOs are
//    applied and the motion set-points latched for the coming cycle.
//  - CiA 402 state machine, transitions 1-12, 13+14 (fault reaction = disable at once),
//    15 (fault reset on the rising edge of controlword bit 7) and 16 (quick stop option 5/6).
//    Quick stop 0x605A: 0 disable at once; 1, 2 ramp with 0x6085 then switch on disabled;
//    5, 6 ramp then stay in quick stop active holding the position.
//  - CSP (8): cascade P (position) - PI (velocity) at the internal rate, velocity
//    feed-forward 0x60B1 and torque feed-forward 0x60B2; following error beyond 0x6065
//    -> fault, EMCY 0x8611. CST (10): 0x6071 + 0x60B2. Both limited by 0x6072.
//    The position demand between SYNCs: 0x60C0 interpolation sub-mode (drive_params.hpp,
//    csp_interpolator.hpp): 0 linear, -1 cubic with the velocity offsets as slopes (with
//    0x60B1 not mapped: the slopes from the neighbouring targets, a period later),
//    -2 extrapolation with the velocity offset (default), -3 hold; over the interpolation
//    time period 0x60C2 (:1 value, :2 power of ten; the SYNC period until written).
//  - Heartbeat producer (0x1017) and consumer (0x1016, up to 2 nodes): a monitored node
//    that goes silent (after its first heartbeat) -> EMCY 0x8130, in operation enabled the
//    reaction of 0x6007 (0 none, 1 fault, 2 disable voltage, 3 quick stop), NMT reaction
//    per 0x1029:01 (0 pre-operational, 1 none, 2 stopped). Optional SYNC loss fault 0x8700.
//
// Bus units and sign conventions: see drive_params.hpp.
//
// Motion interface (driven by DriveSet, see drive_set.hpp): per substep of length dt,
// substep() returns the joint torque, the plant integrates, sense() feeds back the joint
// state. Nothing here allocates, locks, logs or throws.
#include <array>
#include <cstddef>
#include <cstdint>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/canopen/frame.hpp"
#include "delta/canopen/sdo_segmented.hpp"
#include "delta/sim/drives/drive_params.hpp"
#include "delta/sim/drives/plant.hpp"

namespace delta::sim::drives {

using canopen::CanFrame;

/// Where a drive's outgoing frames go (the drive set forwards them to the transport).
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual void emit(const CanFrame& f) noexcept = 0;
};

/// The object dictionary's storage (values as on the bus).
struct ObjectStore {
  static constexpr std::size_t kPdos = 4;
  static constexpr std::size_t kMapEntries = 8;
  static constexpr std::size_t kHbConsumers = 2;

  std::uint32_t device_type = 0x00020192;  ///< 0x1000: CiA 402, servo drive
  std::uint8_t error_register = 0;         ///< 0x1001
  std::uint32_t cycle_period_us = 0;       ///< 0x1006
  std::uint8_t hb_consumer_count = kHbConsumers;                  ///< 0x1016:00
  std::array<std::uint32_t, kHbConsumers> hb_consumer{};         ///< 0x1016:01.. node<<16 | ms
  std::uint16_t heartbeat_ms = 0;          ///< 0x1017
  std::uint8_t identity_count = 4;         ///< 0x1018:00
  std::uint32_t vendor_id = 0, product_code = 0, revision = 0, serial = 0;  ///< 0x1018:01..04
  std::uint8_t error_behaviour_count = 1;  ///< 0x1029:00
  std::uint8_t error_behaviour = 0;        ///< 0x1029:01

  std::uint8_t rpdo_comm_count = 2;                 ///< 0x1400..:00
  std::array<std::uint32_t, kPdos> rpdo_cob{};      ///< 0x1400..:01
  std::array<std::uint8_t, kPdos> rpdo_type{};      ///< 0x1400..:02
  std::array<std::uint8_t, kPdos> rpdo_map_count{}; ///< 0x1600..:00
  std::array<std::array<std::uint32_t, kMapEntries>, kPdos> rpdo_map{};  ///< 0x1600..:01..08
  std::uint8_t tpdo_comm_count = 5;                 ///< 0x1800..:00
  std::array<std::uint32_t, kPdos> tpdo_cob{};      ///< 0x1800..:01
  std::array<std::uint8_t, kPdos> tpdo_type{};      ///< 0x1800..:02
  std::array<std::uint16_t, kPdos> tpdo_inhibit{};  ///< 0x1800..:03 [100 us]
  std::array<std::uint16_t, kPdos> tpdo_event{};    ///< 0x1800..:05 [ms]
  std::array<std::uint8_t, kPdos> tpdo_map_count{}; ///< 0x1A00..:00
  std::array<std::array<std::uint32_t, kMapEntries>, kPdos> tpdo_map{};  ///< 0x1A00..:01..08

  std::uint16_t error_code = 0;             ///< 0x603F
  std::uint16_t controlword = 0;            ///< 0x6040
  std::uint16_t statusword = 0;             ///< 0x6041
  std::int16_t quick_stop_option = 2;       ///< 0x605A
  std::int16_t abort_connection = 3;        ///< 0x6007
  std::int8_t mode = 0;                     ///< 0x6060
  std::int8_t mode_display = 0;             ///< 0x6061
  std::int32_t position_demand = 0;         ///< 0x6062 [counts]
  std::int32_t position_actual = 0;         ///< 0x6064 [counts]
  std::uint32_t following_error_window = 0; ///< 0x6065 [counts]
  std::int32_t velocity_actual = 0;         ///< 0x606C [counts/s]
  std::int16_t target_torque = 0;           ///< 0x6071 [per mille]
  std::uint16_t max_torque = 0;             ///< 0x6072 [per mille]
  std::uint32_t rated_torque = 0;           ///< 0x6076 [mN m]
  std::int16_t torque_actual = 0;           ///< 0x6077 [per mille]
  std::int32_t target_position = 0;         ///< 0x607A [counts]
  std::uint32_t quick_stop_decel = 0;       ///< 0x6085 [counts/s^2]
  std::int32_t velocity_offset = 0;         ///< 0x60B1 [counts/s]
  std::int16_t torque_offset = 0;           ///< 0x60B2 [per mille of the offset reference]
  std::int16_t interpolation_submode = -2;  ///< 0x60C0 (drive_params.hpp: 0, -1, -2, -3)
  std::uint8_t ip_period_count = 2;         ///< 0x60C2:00
  std::uint8_t ip_period_value = 0;         ///< 0x60C2:01 interpolation time period value
  std::int8_t ip_period_index = 0;          ///< 0x60C2:02 its power of ten [s], -9..0
  std::int32_t following_error_actual = 0;  ///< 0x60F4 [counts]
  std::uint32_t supported_modes = 0;        ///< 0x6502
  std::array<char, 32> axis_name{};         ///< 0x2010 (vendor), length in axis_name_len
  std::uint8_t axis_name_len = 0;
};

class SimDrive final : private canopen::SdoObjectAccess {
 public:
  explicit SimDrive(const DriveParams& p) noexcept;

  [[nodiscard]] const DriveParams& params() const noexcept { return p_; }
  [[nodiscard]] std::uint8_t node_id() const noexcept { return p_.node_id; }

  /// Power on at communication time now_ns: boot-up frame, then pre-operational.
  void start(std::int64_t now_ns, FrameSink& out) noexcept;
  /// One received frame; frames not for this node are ignored. Returns true if used.
  bool handle(const CanFrame& f, std::int64_t now_ns, FrameSink& out) noexcept;
  /// Time-driven services: heartbeat producer/consumer, event timers, SYNC loss,
  /// injected faults. Call often (at least every millisecond of now_ns).
  void tick(std::int64_t now_ns, FrameSink& out) noexcept;

  /// One loop substep of dt [s]: returns the joint torque [N m] to apply to the plant.
  double substep(double dt, FrameSink& out) noexcept;
  /// Joint state after the plant step (or the initial state).
  void sense(JointState s) noexcept;

  // ---- introspection (tests, the tool's log) ----
  [[nodiscard]] canopen::NmtState nmt_state() const noexcept { return nmt_; }
  [[nodiscard]] canopen::cia402::State state() const noexcept { return state_; }
  [[nodiscard]] std::uint16_t statusword() const noexcept;
  [[nodiscard]] std::int8_t mode_display() const noexcept { return od_.mode_display; }
  [[nodiscard]] double cycle_period_s() const noexcept;
  /// The period the CSP interpolation runs over: 0x60C2 when it holds a period, else the
  /// communication cycle period (0x1006, or the parameter).
  [[nodiscard]] double interpolation_period_s() const noexcept;
  [[nodiscard]] double position_counts() const noexcept { return pos_counts_; }     ///< unwrapped
  [[nodiscard]] double velocity_counts_s() const noexcept { return vel_counts_s_; }
  [[nodiscard]] double position_demand_counts() const noexcept { return demand_counts_; }
  [[nodiscard]] double following_error_counts() const noexcept { return follow_err_; }
  [[nodiscard]] double motor_torque_Nm() const noexcept { return t_motor_; }
  [[nodiscard]] bool torque_limited() const noexcept { return limited_; }
  [[nodiscard]] std::uint64_t syncs() const noexcept { return syncs_; }
  /// The axis' holding brake is engaged now (DriveParams::brake; false without one).
  [[nodiscard]] bool brake_engaged() const noexcept;
  [[nodiscard]] std::uint16_t last_emcy() const noexcept { return od_.error_code; }
  [[nodiscard]] const ObjectStore& objects() const noexcept { return od_; }

  /// Local object access (as the SDO server does it, without fault injection).
  /// Return 0 or the SDO abort code.
  std::uint32_t read_object(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                            std::uint8_t& size) noexcept;
  std::uint32_t write_object(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                             std::uint8_t size, std::int64_t now_ns, FrameSink& out) noexcept;

  /// Enter the fault state now (transition 13+14) and send EMCY `code`.
  void raise_fault(std::uint16_t code, std::uint8_t reg_bits, FrameSink& out) noexcept;

  /// Reasons for dropped frames (counters).
  struct Counters {
    std::uint64_t rpdo_length_errors = 0;
    std::uint64_t sdo_aborts_sent = 0;
    std::uint64_t malformed = 0;
  };
  [[nodiscard]] const Counters& counters() const noexcept { return cnt_; }

 private:
  // SdoObjectAccess: the SDO server's view of the dictionary (strings included)
  std::uint32_t sdo_read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t capacity,
                         std::size_t& len) noexcept override;
  std::uint32_t sdo_write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data, std::size_t len,
                          bool len_known) noexcept override;
  void reset_communication() noexcept;
  void reset_application() noexcept;
  void boot(FrameSink& out) noexcept;
  void refresh() noexcept;
  void handle_nmt(const CanFrame& f, std::int64_t now_ns, FrameSink& out) noexcept;
  void handle_sync(std::int64_t now_ns, FrameSink& out) noexcept;
  void handle_sdo(const CanFrame& f, std::int64_t now_ns, FrameSink& out) noexcept;
  void handle_rpdo(std::size_t n, const CanFrame& f, std::int64_t now_ns, FrameSink& out) noexcept;
  void apply_rpdo(std::size_t n, std::int64_t now_ns, FrameSink& out) noexcept;
  /// True if the frame went out (not suppressed as unchanged, mapping valid).
  bool send_tpdo(std::size_t n, FrameSink& out, bool only_if_changed) noexcept;
  void emcy(std::uint16_t code, FrameSink& out) noexcept;
  void on_controlword(FrameSink& out) noexcept;
  void on_mode() noexcept;
  void enter_operation() noexcept;
  void enter_quick_stop() noexcept;
  void latch_setpoints() noexcept;
  void heartbeat_lost(FrameSink& out) noexcept;
  std::uint32_t check_write(std::uint16_t index, std::uint8_t sub, std::uint32_t value) const noexcept;
  void after_write(std::uint16_t index, std::uint8_t sub, std::int64_t now_ns, FrameSink& out) noexcept;
  void resolve_maps() noexcept;
  double csp_torque(double dt, FrameSink& out) noexcept;
  double quick_stop_torque(double dt) noexcept;
  double velocity_loop(double v_cmd, double ff_Nm, double dt) noexcept;
  [[nodiscard]] double max_torque_Nm() const noexcept;
  [[nodiscard]] double offset_torque_Nm() const noexcept;

  DriveParams p_;
  ObjectStore od_;
  canopen::SdoServer sdo_;
  std::int64_t sdo_now_ns_ = 0;      ///< the time of the request the server is handling
  FrameSink* sdo_out_ = nullptr;     ///< where a write's side effects send frames (EMCY)
  canopen::NmtState nmt_ = canopen::NmtState::BootUp;
  canopen::cia402::State state_ = canopen::cia402::State::NotReadyToSwitchOn;
  std::uint16_t last_cw_ = 0;

  // PDO runtime
  std::array<std::array<std::int16_t, ObjectStore::kMapEntries>, ObjectStore::kPdos> rmap_{};
  std::array<std::array<std::int16_t, ObjectStore::kMapEntries>, ObjectStore::kPdos> tmap_{};
  std::array<std::array<std::uint8_t, 8>, ObjectStore::kPdos> rpdo_buf_{};
  std::array<std::uint8_t, ObjectStore::kPdos> rpdo_len_{};
  std::array<bool, ObjectStore::kPdos> rpdo_pending_{};
  std::array<std::uint32_t, ObjectStore::kPdos> tpdo_sync_count_{};
  std::array<std::array<std::uint8_t, 8>, ObjectStore::kPdos> tpdo_last_{};
  std::array<bool, ObjectStore::kPdos> tpdo_sent_once_{};
  std::array<std::int64_t, ObjectStore::kPdos> tpdo_next_event_ns_{};
  std::array<std::int64_t, ObjectStore::kPdos> tpdo_last_tx_ns_{};

  // timers (communication clock)
  std::int64_t start_ns_ = 0;
  std::int64_t next_hb_ns_ = 0;
  std::int64_t last_sync_ns_ = 0;
  std::array<std::int64_t, ObjectStore::kHbConsumers> hb_last_ns_{};
  std::array<bool, ObjectStore::kHbConsumers> hb_armed_{};
  bool hb_stopped_ = false;
  bool fault_injected_ = false;
  std::uint64_t syncs_ = 0;

  // motion
  double pos_counts_ = 0.0;     ///< actual, unwrapped [counts]
  double vel_counts_s_ = 0.0;   ///< actual [counts/s]
  double target_prev_ = 0.0;    ///< unwrapped target of the previous cycle [counts]
  double target_cur_ = 0.0;     ///< unwrapped target of this cycle [counts]
  double target_prev2_ = 0.0;   ///< ... two cycles back (cubic without 0x60B1)
  double target_prev3_ = 0.0;   ///< ... three cycles back
  std::int32_t target_raw_ = 0; ///< last latched 0x607A
  double v_ff_ = 0.0;           ///< latched 0x60B1 [counts/s]
  double v_ff_prev_ = 0.0;      ///< 0x60B1 of the previous cycle [counts/s]
  double tau_off_ = 0.0;        ///< latched 0x60B2 [N m, motor]
  double tau_off_prev_ = 0.0;   ///< 0x60B2 of the previous cycle [N m, motor]
  double tau_off_prev2_ = 0.0;  ///< ... two cycles back
  bool vel_offset_mapped_ = false;  ///< a valid RPDO maps 0x60B1 (cubic: the slopes' source)
  CspInterpolation interp_ = CspInterpolation::Extrapolate;  ///< from 0x60C0
  std::uint32_t substeps_since_sync_ = 0;
  double demand_counts_ = 0.0;
  double follow_err_ = 0.0;
  double integ_ = 0.0;          ///< velocity loop integral [rad]
  double t_motor_ = 0.0;        ///< motor torque of the last substep [N m]
  bool limited_ = false;
  double qs_vel_ = 0.0;         ///< quick stop ramp velocity [counts/s]
  double qs_pos_ = 0.0;         ///< quick stop ramp position [counts]
  bool qs_done_ = false;
  bool enable_pending_ = false;  ///< enable operation commanded, DriveParams::enable_delay_s running
  double enable_wait_s_ = 0.0;   ///< motion time since the enable command [s]
  double powered_s_ = 0.0;       ///< motion time in operation enabled / quick stop active [s]

  Counters cnt_;
};

}  // namespace delta::sim::drives
