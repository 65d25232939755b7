#pragma once
// Parameters of one simulated CiA 402 servo drive: identity, bus units, loop gains,
// rates and limits. A plain struct: fill it, hand it to SimDrive, never changed after.
//
// Units and sign conventions on the bus (they must match the master's scaling):
//   joint angle q [rad] (the crank, after the gear) and motor angle theta [rad]:
//       theta = direction * gear_ratio * q
//   position 0x6064 / 0x607A [counts, motor side, INT32, wraps modulo 2^32]:
//       counts = zero_offset_counts + theta * counts_per_rev / (2 pi)
//       (the master's zero offset q0 [rad], the joint angle at 0 counts, corresponds to
//       zero_offset_counts = -direction * q0 * gear_ratio * counts_per_rev / (2 pi))
//   velocity 0x606C / 0x60B1 [counts/s, motor side]: d(counts)/dt
//   torque 0x6071 / 0x6072 / 0x6077 [per mille of the rated motor torque 0x6076 in mN m]:
//       T_motor [N m] = permille / 1000 * rated_torque_mNm / 1000
//   torque offset 0x60B2 [per mille of torque_offset_ref_mNm] (vendors differ in the
//       reference; by default it is the rated torque, like 0x6071)
//   joint torque [N m] applied to the plant: tau = direction * gear_ratio * T_motor
//       (ideal gear, no losses). Hence N m at the crank <-> per mille of the rated motor
//       torque divided by the gear ratio, as the master scales it.
#include <cstdint>

#include "delta/canopen/cia402.hpp"

namespace delta::sim::drives {

/// How the CSP position demand evolves between two SYNCs (the drive's interpolator),
/// selected with 0x60C0 interpolation sub-mode select (value in brackets; CiA 402: 0 =
/// linear, negative = manufacturer-specific).
enum class CspInterpolation : std::uint8_t {
  Hold,         ///< [-3] the target position received for this cycle, constant
  Linear,       ///< [0] from the previous target to this one over one period (one period
                ///< late); velocity feed-forward 0x60B1 as received, held
  Extrapolate,  ///< [-2] target + velocity offset 0x60B1 * (time since SYNC), at most 2
                ///< periods; velocity feed-forward 0x60B1 held
  Cubic,        ///< [-1] Hermite cubic from the previous (0x607A, 0x60B1) pair to this one
                ///< over one period (one period late, like Linear): position and velocity
                ///< continuous across SYNCs; velocity feed-forward = the cubic's slope; the
                ///< torque offset 0x60B2 runs linearly from the previous value to this one.
                ///< Without 0x60B1 in an RPDO the slope of knot k is (q_{k+1} - q_{k-1}) / 2T
                ///< and the interval runs from knot k-2 to k-1 (two periods late), the
                ///< torque offset likewise
};

/// 0x60C0 value of an interpolation (see CspInterpolation).
constexpr std::int16_t interpolation_submode(CspInterpolation m) noexcept {
  switch (m) {
    case CspInterpolation::Linear: return 0;
    case CspInterpolation::Cubic: return -1;
    case CspInterpolation::Extrapolate: return -2;
    case CspInterpolation::Hold: return -3;
  }
  return -2;
}

/// The interpolation of a 0x60C0 value; false if the drive does not offer it.
constexpr bool interpolation_of_submode(std::int16_t v, CspInterpolation& out) noexcept {
  switch (v) {
    case 0: out = CspInterpolation::Linear; return true;
    case -1: out = CspInterpolation::Cubic; return true;
    case -2: out = CspInterpolation::Extrapolate; return true;
    case -3: out = CspInterpolation::Hold; return true;
    default: return false;
  }
}

/// Fault injection for tests. Times are seconds of the communication clock after start().
struct FaultInjection {
  double stop_heartbeat_at_s = -1.0;  ///< < 0: never stop producing heartbeats
  double fault_at_s = -1.0;           ///< < 0: never; else enter Fault with fault_code
  std::uint16_t fault_code = 0x2310;  ///< EMCY code of the injected fault (over-current)
  std::uint16_t sdo_abort_index = 0;  ///< != 0: every SDO access to this object aborts
  std::uint8_t sdo_abort_sub = 0xFF;  ///< sub-index to abort, 0xFF = all sub-indices
  std::uint32_t sdo_abort_code = 0x08000000;  ///< abort code sent
};

struct DriveParams {
  // ---- identity and network ----
  std::uint8_t node_id = 1;
  std::uint32_t vendor_id = 0x00000DE1;  ///< 0x1018:01 (a made-up simulator vendor)
  std::uint32_t product_code = 0x00005D01;
  std::uint32_t revision = 0x00010000;
  std::uint32_t serial = 0;              ///< 0x1018:04; 0 = use the node id
  std::uint32_t supported_modes = canopen::cia402::supported_bit(canopen::cia402::kModeCsp) |
                                  canopen::cia402::supported_bit(canopen::cia402::kModeCst);  ///< 0x6502
  std::uint16_t heartbeat_producer_ms = 0;  ///< initial 0x1017 (0 = off until written)
  double cycle_period_s = 0.002;            ///< initial 0x1006, the SYNC period
  bool fd_pdos = false;                     ///< send TPDOs as CAN FD frames (with bit-rate switch),
                                            ///< as a master with FD PDO mappings expects; NMT,
                                            ///< SDO, EMCY and heartbeat stay classic
  double sync_timeout_periods = 0.0;        ///< > 0: fault 0x8700 when SYNC is missing this long in
                                            ///< operation enabled; 0 = SYNC loss not detected
  /// 0x1008 device name, 0x1009 hardware version, 0x100A software version (VISIBLE_STRING,
  /// const; longer than 4 bytes: segmented uploads); false = the drive lacks the objects
  bool device_strings = true;

  // ---- units ----
  double counts_per_rev = 131072.0;     ///< encoder counts per motor revolution
  double gear_ratio = 10.0;             ///< motor revolutions per joint revolution
  int direction = 1;                    ///< +1 or -1, see the header comment
  std::int32_t zero_offset_counts = 0;  ///< counts at q = 0
  std::uint32_t rated_torque_mNm = 3200;       ///< 0x6076
  std::uint32_t torque_offset_ref_mNm = 0;     ///< reference of 0x60B2; 0 = rated torque
  std::uint16_t max_torque_permille = 3500;    ///< initial 0x6072

  // ---- loops (motor side, SI) ----
  double internal_rate_hz = 8000.0;  ///< loop and plant substep rate
  double kp_position = 250.0;        ///< position loop gain [1/s]: v_cmd = kp * e_pos + v_ff
  double kv_velocity = 0.5;          ///< velocity loop gain [N m s/rad, motor]
  double ti_velocity = 0.004;        ///< velocity loop integral time [s] (<= 0: no integral)
  CspInterpolation interpolation = CspInterpolation::Extrapolate;  ///< initial 0x60C0
  std::uint32_t following_error_window = 65536;  ///< initial 0x6065 [counts]; 0xFFFFFFFF = off
  std::uint32_t quick_stop_decel = 4000000;      ///< initial 0x6085 [counts/s^2]
  std::int16_t quick_stop_option = 2;            ///< initial 0x605A: 0, 1, 2, 5 or 6
  /// initial 0x6007 abort connection option code: what the drive does in operation enabled
  /// when its heartbeat consumer loses the node: 0 nothing (stays enabled), 1 fault, 2
  /// disable voltage, 3 quick stop
  std::int16_t abort_connection_option = 3;
  double standstill_velocity = 2000.0;           ///< quick stop completes below this [counts/s]

  // ---- enabling and the holding brake (motion time: in lock-step, periods per SYNC) ----
  /// From the enable-operation command to operation enabled (commutation, brake release)
  /// [s]: the statusword shows switched on meanwhile, the motor is off; 0 = at once.
  double enable_delay_s = 0.0;
  /// A holding brake on the axis (Plant::set_brake): engaged whenever the drive is neither
  /// in operation enabled nor in quick stop active, and for brake_release_s after it
  /// entered operation enabled (a late brake: the loop runs against it until then).
  bool brake = false;
  double brake_release_s = 0.0;  ///< [s], >= 0

  FaultInjection faults;
};

}  // namespace delta::sim::drives
