#include "delta/canopen/boot.hpp"

#include <cmath>
#include <cstring>

namespace delta::canopen {

namespace {
constexpr std::uint16_t kDeviceType = 0x1000;
constexpr std::uint16_t kDeviceName = 0x1008;
constexpr std::uint16_t kHardwareVersion = 0x1009;
constexpr std::uint16_t kSoftwareVersion = 0x100A;
constexpr std::uint16_t kCyclePeriod = 0x1006;
constexpr std::uint16_t kProducerHeartbeat = 0x1017;
constexpr std::uint16_t kConsumerHeartbeat = 0x1016;
constexpr std::uint16_t kIdentity = 0x1018;
constexpr std::uint16_t kAbortConnection = 0x6007;
constexpr std::uint16_t kQuickStopOption = 0x605A;
}  // namespace

const char* boot_action_name(BootAction a) {
  switch (a) {
    case BootAction::None: return "write";
    case BootAction::IdVendor: return "vendor id";
    case BootAction::IdProduct: return "product code";
    case BootAction::IdRevision: return "revision number";
    case BootAction::IdSerial: return "serial number";
    case BootAction::DeviceType: return "device type";
    case BootAction::DeviceName: return "device name";
    case BootAction::HardwareVersion: return "hardware version";
    case BootAction::SoftwareVersion: return "software version";
    case BootAction::Modes: return "supported drive modes";
    case BootAction::RatedTorque: return "rated torque";
    case BootAction::MaxTorque: return "max torque";
    case BootAction::ArmHeartbeat: return "producer heartbeat";
  }
  return "?";
}

std::uint16_t max_torque_permille(double tau_Nm, const DriveScaling& s) {
  if (!(s.rated_torque_mNm > 0.0) || !(s.gear_ratio > 0.0) || !(tau_Nm > 0.0)) return 0;
  const double pm = std::floor(tau_Nm / s.gear_ratio * 1e6 / s.rated_torque_mNm);
  if (!(pm < 65535.0)) return 65535;
  return static_cast<std::uint16_t>(pm);
}

bool build_boot_plan(const DriveConfig& c, std::uint8_t master_node, std::int64_t cycle_period_ns, BootPlan& out) {
  out.count = 0;
  auto add = [&](const SdoRequest& r, BootAction a, bool optional) {
    if (out.count >= kMaxBootOps) return false;
    out.ops[out.count] = BootOp{r, a, optional};
    out.ops[out.count].req.tag = static_cast<std::uint32_t>(out.count);
    ++out.count;
    return true;
  };
  auto rd = [](std::uint16_t idx, std::uint8_t sub) {
    SdoRequest r;
    r.index = idx;
    r.sub = sub;
    return r;
  };
  auto wr = [](const SdoWrite& w) {
    SdoRequest r;
    r.index = w.index;
    r.sub = w.sub;
    r.write = true;
    r.value = w.value;
    r.size = w.size;
    r.data = w.data;
    return r;
  };
  auto i16 = [](std::int16_t v) { return static_cast<std::uint32_t>(static_cast<std::uint16_t>(v)); };
  bool ok = add(rd(kIdentity, 1), BootAction::IdVendor, false) &&
            add(rd(kIdentity, 2), BootAction::IdProduct, c.expected.product == 0) &&
            add(rd(kIdentity, 3), BootAction::IdRevision, true) &&
            add(rd(kIdentity, 4), BootAction::IdSerial, true) &&
            add(rd(kDeviceType, 0), BootAction::DeviceType, false) &&
            add(rd(kDeviceName, 0), BootAction::DeviceName, true) &&
            add(rd(kHardwareVersion, 0), BootAction::HardwareVersion, true) &&
            add(rd(kSoftwareVersion, 0), BootAction::SoftwareVersion, true) &&
            add(rd(cia402::kSupportedModes, 0), BootAction::Modes, false);
  if (ok && c.scaling.rated_torque_mNm <= 0.0) ok = add(rd(cia402::kRatedTorque, 0), BootAction::RatedTorque, false);
  ok = ok && add(wr(SdoWrite{cia402::kModesOfOperation, 0, static_cast<std::uint8_t>(c.mode), 1}), BootAction::None,
                 false);
  if (ok && c.abort_connection_option)
    ok = add(wr(SdoWrite{kAbortConnection, 0, i16(*c.abort_connection_option), 2}), BootAction::None, false);
  if (ok && c.quick_stop_option)
    ok = add(wr(SdoWrite{kQuickStopOption, 0, i16(*c.quick_stop_option), 2}), BootAction::None, false);
  if (ok && c.max_torque_Nm > 0.0)  // the value is computed when it is sent (the rated torque may be read above)
    ok = add(wr(SdoWrite{cia402::kMaxTorque, 0, max_torque_permille(c.max_torque_Nm, c.scaling), 2}),
             BootAction::MaxTorque, false);
  if (ok && c.write_cycle_period && cycle_period_ns > 0)
    ok = add(wr(SdoWrite{kCyclePeriod, 0, static_cast<std::uint32_t>(cycle_period_ns / 1000), 4}), BootAction::None,
             false);
  for (std::size_t i = 0; ok && i < c.extra_write_count && i < c.extra_writes.size(); ++i)
    ok = add(wr(c.extra_writes[i]), BootAction::None, false);
  SdoWrite w[kMaxPdoConfigWrites];
  for (int dir = 0; ok && dir < 2; ++dir) {
    const PdoDir pd = dir == 0 ? PdoDir::Rx : PdoDir::Tx;
    const auto& slots = dir == 0 ? c.rpdo : c.tpdo;
    for (unsigned k = 0; ok && k < 4; ++k) {
      const std::size_t n = pdo_config_writes(pd, k + 1, c.node_id, slots[k], w, kMaxPdoConfigWrites);
      if (n == 0) return false;
      for (std::size_t j = 0; ok && j < n; ++j) ok = add(wr(w[j]), BootAction::None, false);
    }
  }
  ok = ok && add(wr(SdoWrite{kProducerHeartbeat, 0, c.producer_heartbeat_ms, 2}), BootAction::ArmHeartbeat, false);
  if (ok && c.consumer_heartbeat_ms)
    ok = add(wr(SdoWrite{kConsumerHeartbeat, 1, (static_cast<std::uint32_t>(master_node) << 16) | c.consumer_heartbeat_ms,
                         4}),
             BootAction::None, false);
  return ok;
}

}  // namespace delta::canopen
