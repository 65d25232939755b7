#pragma once
// The boot sequence of one drive as data: every SDO read and write the master makes between
// the drive's boot-up and its NMT start, in order, built once from its DriveConfig. The
// master runs it (master.hpp); the EDS check (eds_check.hpp) and delta-eds look at the same
// list, so what is checked is what is written.
//
// Order:
//   0x1018:1..4 identity (1 required; 2 required when a product code is expected; 3, 4
//               optional)
//   0x1000      device type (required; the CiA 402 profile: 402 in the low 16 bits)
//   0x1008, 0x1009, 0x100A  device name, hardware and software version (optional, usually
//               strings longer than 4 bytes: segmented uploads)
//   0x6502      supported drive modes (the configured mode must be one of them)
//   0x6076      rated torque, when not configured (the torque scaling and 0x6072 need it)
//   0x6060      modes of operation
//   0x6007      abort connection option code, 0x605A quick stop option code, 0x6072 max
//               torque, 0x1006 communication cycle period [us]: each as configured
//               (DriveConfig; by default a drive quick-stops when it loses the node)
//   DriveConfig::extra_writes (vendor objects, interpolation, drives[].sdo)
//   PDO communication and mapping objects, RPDO1..4 then TPDO1..4 (pdo_config_writes)
//   0x1017      producer heartbeat time, 0x1016:1 consumer heartbeat time of the master
#include <array>
#include <cstddef>
#include <cstdint>

#include "delta/canopen/drive_config.hpp"
#include "delta/canopen/sdo_client.hpp"

namespace delta::canopen {

/// What the master does with the result of a boot transfer beyond checking its status.
enum class BootAction : std::uint8_t {
  None,
  IdVendor, IdProduct, IdRevision, IdSerial,  ///< store (vendor, product: check) the identity
  DeviceType,                                 ///< check the CiA 402 profile
  DeviceName, HardwareVersion, SoftwareVersion,  ///< store the string
  Modes,                                      ///< check the configured mode is supported
  RatedTorque,                                ///< take it for the scaling
  MaxTorque,                                  ///< the value is computed when it is sent
  ArmHeartbeat,                               ///< start watching the drive's heartbeat
};
const char* boot_action_name(BootAction a);

inline constexpr std::size_t kMaxBootOps = 4 + 1 + 3 + 1 + 1 + 1 + 4 + kMaxExtraSdoWrites + 8 * kMaxPdoConfigWrites + 2;

struct BootOp {
  SdoRequest req{};
  BootAction action = BootAction::None;
  bool optional = false;  ///< an abort is tolerated (an optional object)
};

struct BootPlan {
  std::array<BootOp, kMaxBootOps> ops{};
  std::size_t count = 0;
};

/// The boot sequence of `c` with the master at node `master_node` and the SYNC period
/// `cycle_period_ns`. Each request's tag is its position. False if it exceeds kMaxBootOps
/// or a PDO slot cannot be configured (pdo_config_writes).
bool build_boot_plan(const DriveConfig& c, std::uint8_t master_node, std::int64_t cycle_period_ns, BootPlan& out);

/// 0x6072 for a joint torque [N m]: tau / gear / rated [N m] * 1000 per mille, rounded
/// down, at most 65535; 0 when the rated torque is not known (yet).
std::uint16_t max_torque_permille(double tau_Nm, const DriveScaling& s);

/// The CiA 402 device profile in a 0x1000 value: its low 16 bits.
constexpr std::uint16_t device_profile(std::uint32_t device_type) { return static_cast<std::uint16_t>(device_type & 0xFFFF); }
inline constexpr std::uint16_t kProfileCia402 = 402;

}  // namespace delta::canopen
