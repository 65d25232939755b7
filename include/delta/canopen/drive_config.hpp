#pragma once
// The configuration of one drive as the master takes it: node id, mode, scaling, PDO
// layout, heartbeats, the identity to check and what is written at boot (boot.hpp turns
// it into the boot sequence). Plain data.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "delta/canopen/cia402.hpp"
#include "delta/canopen/pdo.hpp"
#include "delta/canopen/scaling.hpp"

namespace delta::canopen {

inline constexpr std::size_t kMaxExtraSdoWrites = 16;

struct Identity {
  std::uint32_t vendor = 0;    ///< 0x1018:1
  std::uint32_t product = 0;   ///< 0x1018:2
  std::uint32_t revision = 0;  ///< 0x1018:3
  std::uint32_t serial = 0;    ///< 0x1018:4
};

struct DriveConfig {
  std::uint8_t node_id = 0;
  std::int8_t mode = cia402::kModeCsp;  ///< 8 CSP, 9 CSV, 10 CST
  DriveScaling scaling;
  std::array<PdoSlot, 4> rpdo{};  ///< RPDO1..4 (master -> drive)
  std::array<PdoSlot, 4> tpdo{};  ///< TPDO1..4 (drive -> master)
  std::uint16_t producer_heartbeat_ms = 100;  ///< written to the drive's 0x1017
  std::uint16_t consumer_heartbeat_ms = 300;  ///< drive's 0x1016:1 watch of the master; 0 = off
  /// Master's time-out on the drive's heartbeat; 0 = 2 x producer_heartbeat_ms.
  std::int64_t heartbeat_timeout_ns = 0;
  bool reset_communication = true;  ///< send NMT reset communication at boot
  Identity expected{};              ///< vendor / product to check; 0 = accept any
  /// Where `expected` comes from, for the error message (e.g. "crank1.eds:14 [DeviceInfo]"); "" = the
  /// configuration's vendor_id / product_code.
  std::array<char, 160> expected_source{};

  // ---- written at boot after 0x6060, in this order (see boot.hpp) ----
  /// 0x6007 abort connection option code: what the drive does when it loses the node
  /// (its heartbeat consumer times out): 0 nothing, 1 fault, 2 disable voltage, 3 quick
  /// stop (the default), negative: vendor-specific. nullopt = not written.
  std::optional<std::int16_t> abort_connection_option = 3;
  /// 0x605A quick stop option code: 2 (the default) = ramp down on the quick stop
  /// deceleration, then switch on disabled; 6 = the same, then stay in quick stop active
  /// holding the position; nullopt = not written.
  std::optional<std::int16_t> quick_stop_option = 2;
  /// 0x6072 max torque from this joint torque [N m]: per mille of the rated motor torque
  /// through the gear (the rated torque read from 0x6076 first when not configured),
  /// rounded down; <= 0 = not written.
  double max_torque_Nm = 0.0;
  /// 0x1006 communication cycle period [us] written with the cycle period, in SYNC
  /// producer and consumer mode alike.
  bool write_cycle_period = true;
  /// Further writes (vendor objects, interpolation 0x60C0 / 0x60C2, values longer than 4
  /// bytes from drives[].sdo), after the ones above and before the PDOs.
  std::array<SdoWrite, kMaxExtraSdoWrites> extra_writes{};
  std::size_t extra_write_count = 0;

  /// Appends an SDO write to the boot sequence (after 0x6060); false if the list is full.
  bool add_write(const SdoWrite& w) {
    if (extra_write_count >= extra_writes.size()) return false;
    extra_writes[extra_write_count++] = w;
    return true;
  }
  [[nodiscard]] PdoLayout pdo_layout() const { return PdoLayout{rpdo, tpdo}; }
  void set_pdo_layout(const PdoLayout& l) {
    rpdo = l.rpdo;
    tpdo = l.tpdo;
  }
};

/// A drive with the default PDO layout of pdo.hpp for `mode` (CST: no RPDO2).
DriveConfig default_drive_config(std::uint8_t node, std::int8_t mode, bool fd = false);

}  // namespace delta::canopen
