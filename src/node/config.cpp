#include "delta/node/config.hpp"

#include <cmath>
#include <cstdlib>
#include <set>

#include "delta/canopen/eds.hpp"
#include "delta/canopen/eds_check.hpp"
#include "delta/config/sections.hpp"

namespace delta::node {
namespace {

using config::Node;
using config::Range;

constexpr std::int64_t kNsPerMs = 1'000'000;
using canopen::cia402::kInterpolationPeriod;
using canopen::cia402::kInterpolationSubMode;

/// Throws a ConfigError for child `key` of `n`: at the child's line if it is written,
/// else at the mapping's line.
[[noreturn]] void fail_at(const Node& n, std::string_view key, const std::string& reason) {
  if (auto c = n.find(key)) c->fail(reason);
  throw config::ConfigError(n.file(), n.line(), n.child_path(key), reason);
}

/// An identifier or code written as a decimal integer or as a "0x..." string.
std::uint32_t get_id(const Node& n, std::string_view key, std::uint32_t fallback, std::uint32_t max) {
  auto v = n.find(key);
  if (!v) return fallback;
  const std::string s = v->as<std::string>();
  char* end = nullptr;
  const bool hex = s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X');
  const unsigned long long x = std::strtoull(s.c_str(), &end, hex ? 16 : 10);
  if (s.empty() || s[0] == '-' || end == nullptr || *end != '\0')
    v->fail("'" + s + "' is not an integer (expected decimal or 0x hexadecimal)");
  if (x > max) v->fail(s + " out of range (expected at most " + std::to_string(max) + ")");
  return static_cast<std::uint32_t>(x);
}

model::Vec4 get_vec4(const Node& n, std::string_view key, const model::Vec4& fallback,
                     const Range& r = Range{}) {
  auto v = n.find(key);
  if (!v) return fallback;
  const auto a = v->as_array<double, 4>(r);
  return model::Vec4(a[0], a[1], a[2], a[3]);
}

model::Vec3 get_vec3(const Node& n, std::string_view key, const model::Vec3& fallback) {
  auto v = n.find(key);
  if (!v) return fallback;
  const auto a = v->as_array<double, 3>();
  return model::Vec3(a[0], a[1], a[2]);
}

std::uint32_t ms_to_cycles(double ms, double period_s) {
  return static_cast<std::uint32_t>(std::ceil(ms * 1e-3 / period_s));
}

void read_bus(const Node& b, NodeConfig& out) {
  b.only_keys({"interface", "fd", "bitrate", "data_bitrate", "sync", "period_us", "master_node_id",
               "heartbeat_ms", "boot_timeout_ms", "sdo_timeout_ms", "enable_timeout_ms",
               "bus_load_ceiling"});
  canopen::MasterConfig& m = out.master;
  out.interface = b.get_or<std::string>("interface", "can0");
  if (out.interface.empty() || out.interface.size() > 15)
    fail_at(b, "interface", "'" + out.interface + "' (expected a network interface name of 1 to 15 characters)");
  m.fd = b.get_or<bool>("fd", false);
  m.bus.nominal_bps = static_cast<std::uint32_t>(
      b.get_or<long>("bitrate", 1'000'000, Range::between(10'000, 1'000'000)));
  m.bus.data_bps = static_cast<std::uint32_t>(b.get_or<long>("data_bitrate", 0, Range::between(0, 16'000'000)));
  if (m.fd && m.bus.data_bps != 0 && m.bus.data_bps < m.bus.nominal_bps)
    fail_at(b, "data_bitrate", "below the nominal bitrate (expected 0 or >= bitrate)");
  m.sync_producer = b.get_enum_or<bool>("sync", true, {{"producer", true}, {"consumer", false}});
  const long period_us = b.get_or<long>("period_us", 4000, Range::between(100, 100'000));
  m.cycle_period_ns = period_us * 1000;
  m.node_id = static_cast<std::uint8_t>(b.get_or<int>("master_node_id", 127, Range::between(1, 127)));
  m.heartbeat_period_ms = static_cast<std::uint16_t>(b.get_or<int>("heartbeat_ms", 100, Range::between(0, 65535)));
  m.boot_timeout_ns = b.get_or<long>("boot_timeout_ms", 3000, Range::between(1, 600'000)) * kNsPerMs;
  m.sdo_timeout_ns = b.get_or<long>("sdo_timeout_ms", 100, Range::between(1, 60'000)) * kNsPerMs;
  m.enable_timeout_ns = b.get_or<long>("enable_timeout_ms", 1000, Range::between(1, 60'000)) * kNsPerMs;
  m.bus_load_ceiling = b.get_or<double>("bus_load_ceiling", 0.8, {0.0, 1.0, true, false});
}

// ---- PDO mappings: drives[].pdo (a preset) or drives[].rpdo / drives[].tpdo (lists)

/// "0x607A:0/32" -> entry; fails at `v` naming what is wrong.
canopen::PdoEntry parse_map_entry(const Node& v, const std::string& s) {
  auto bad = [&](const std::string& why) {
    v.fail("'" + s + "': " + why + " (expected \"0xINDEX:SUB/BITS\", e.g. \"0x607A:0/32\")");
  };
  const std::size_t colon = s.find(':');
  const std::size_t slash = s.find('/');
  if (colon == std::string::npos || slash == std::string::npos || slash < colon) bad("not INDEX:SUB/BITS");
  const std::string idx = s.substr(0, colon), sub = s.substr(colon + 1, slash - colon - 1), bits = s.substr(slash + 1);
  auto number = [&](const std::string& t, unsigned long max, const char* what) {
    const bool hex = t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X');
    if (t.empty() || (!hex && t.find_first_not_of("0123456789") != std::string::npos) ||
        (hex && t.find_first_not_of("0123456789abcdefABCDEF", 2) != std::string::npos))
      bad(std::string(what) + " '" + t + "' is not a number");
    const unsigned long x = std::strtoul(t.c_str(), nullptr, hex ? 16 : 10);
    if (x > max) bad(std::string(what) + " " + t + " out of range (at most " + std::to_string(max) + ")");
    return x;
  };
  if (idx.size() < 3 || idx[0] != '0' || (idx[1] != 'x' && idx[1] != 'X')) bad("the index is not hexadecimal with 0x");
  const auto index = static_cast<std::uint16_t>(number(idx, 0xFFFF, "index"));
  const auto subindex = static_cast<std::uint8_t>(number(sub, 0xFF, "sub-index"));
  const auto nbits = static_cast<std::uint8_t>(number(bits, 32, "length"));
  if (nbits == 0) bad("length 0 bits");
  const canopen::PdoField f = canopen::pdo_field(index, subindex);
  if (f != canopen::PdoField::None && canopen::pdo_field_bits(f) != nbits)
    bad("the object is " + std::to_string(canopen::pdo_field_bits(f)) + " bits long");
  return canopen::PdoEntry{index, subindex, nbits};
}

/// One list, rpdo or tpdo: [{number, transmission, map, inhibit_us, event_ms}, ...].
std::array<canopen::PdoSlot, 4> read_pdo_list(const Node& list, bool rx, bool fd) {
  if (!list.is_sequence() || list.size() == 0 || list.size() > 4)
    list.fail("expected a list of 1 to 4 PDOs ({number, transmission, map: [\"0xINDEX:SUB/BITS\", ...]})");
  std::array<canopen::PdoSlot, 4> slots{};
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Node p = list[k];
    if (!p.is_map()) p.fail("expected a mapping {number, transmission, map}");
    p.only_keys({"number", "transmission", "map", "inhibit_us", "event_ms"});
    const int num = p.get<int>("number", Range::between(1, 4));
    canopen::PdoSlot& s = slots[static_cast<std::size_t>(num - 1)];
    if (s.enabled) fail_at(p, "number", std::to_string(num) + " given twice (expected each PDO number once)");
    s.enabled = true;
    const int type = p.get_or<int>("transmission", 1, Range::between(0, 255));
    if (!canopen::is_synchronous(static_cast<std::uint8_t>(type)) && !canopen::is_event_driven(static_cast<std::uint8_t>(type)))
      fail_at(p, "transmission", std::to_string(type) + " (expected 0..240 synchronous, 254 or 255 event-driven)");
    s.transmission_type = static_cast<std::uint8_t>(type);
    const long inhibit_us = p.get_or<long>("inhibit_us", 0, Range::between(0, 6'553'500));
    s.inhibit_100us = static_cast<std::uint16_t>((inhibit_us + 99) / 100);
    s.event_ms = static_cast<std::uint16_t>(p.get_or<int>("event_ms", 0, Range::between(0, 65535)));
    if ((inhibit_us != 0 || s.event_ms != 0) && !canopen::is_event_driven(s.transmission_type))
      fail_at(p, p.has("inhibit_us") ? "inhibit_us" : "event_ms", "given for a synchronous PDO (expected transmission 254 or 255)");
    if (!rx && canopen::is_event_driven(s.transmission_type) && s.inhibit_100us == 0)
      fail_at(p, "transmission", std::to_string(type) +
                                     " without inhibit_us: an event-driven TPDO needs an inhibit time to bound its bus load");
    const Node m = p.at("map");
    if (!m.is_sequence() || m.size() == 0 || m.size() > canopen::kMaxPdoEntries)
      m.fail("expected a list of 1 to 8 entries \"0xINDEX:SUB/BITS\"");
    s.map.fd = fd;
    for (std::size_t e = 0; e < m.size(); ++e) {
      const canopen::PdoEntry en = parse_map_entry(m[e], m[e].as<std::string>());
      s.map.add(en.index, en.sub, en.bits);
    }
    if (s.map.total_bits() > 8 * s.map.capacity_bytes())
      m.fail(std::to_string(s.map.total_bits()) + " bits (expected at most " + std::to_string(8 * s.map.capacity_bytes()) +
             (fd ? ", one CAN FD frame)" : ", one classic CAN frame: 8 bytes)"));
  }
  return slots;
}

/// control.mode as the file spells it.
const char* mode_key(control::ControlMode m) {
  switch (m) {
    case control::ControlMode::CspPosition: return "csp_none";
    case control::ControlMode::CspVelocity: return "csp_velocity";
    case control::ControlMode::CspTorque: return "csp_torque";
    case control::ControlMode::CstPd: return "cst_pd";
    case control::ControlMode::CstComputedTorque: return "cst_computed_torque";
  }
  return "?";
}

/// The objects a control mode needs in the mapping, with what it uses them for.
struct Needed {
  bool rx;
  std::uint16_t index;
  const char* what;
};

/// Refuses a layout that lacks an object `mode` needs, at `rx_key` (RPDO objects) or
/// `tx_key` (TPDO objects) of drive `d`.
void check_mapping_for_mode(const Node& d, const char* rx_key, const char* tx_key, const std::string& source,
                            const canopen::DriveConfig& c, control::ControlMode mode) {
  std::vector<Needed> need = {{true, canopen::cia402::kControlword, "0x6040 controlword"},
                              {false, canopen::cia402::kStatusword, "0x6041 statusword"},
                              {false, canopen::cia402::kPositionActual, "0x6064 position actual"}};
  switch (mode) {
    case control::ControlMode::CspPosition: need.push_back({true, canopen::cia402::kTargetPosition, "0x607A target position"}); break;
    case control::ControlMode::CspVelocity:
      need.push_back({true, canopen::cia402::kTargetPosition, "0x607A target position"});
      need.push_back({true, canopen::cia402::kVelocityOffset, "0x60B1 velocity offset (the velocity feedforward)"});
      break;
    case control::ControlMode::CspTorque:
      need.push_back({true, canopen::cia402::kTargetPosition, "0x607A target position"});
      need.push_back({true, canopen::cia402::kTorqueOffset, "0x60B2 torque offset (the computed-torque feedforward)"});
      break;
    case control::ControlMode::CstPd:
    case control::ControlMode::CstComputedTorque:
      need.push_back({true, canopen::cia402::kTargetTorque, "0x6071 target torque"});
      break;
  }
  for (const Needed& n : need)
    if (!canopen::pdo_maps(n.rx ? c.rpdo : c.tpdo, n.index))
      fail_at(d, n.rx ? rx_key : tx_key, source + " lacks " + n.what + (n.rx ? " in an RPDO" : " in a TPDO") +
                                            ", which control.mode " + mode_key(mode) + " needs (expected a mapping with it)");
}

/// The drive's PDO layout from pdo:, rpdo: / tpdo:, or the mode's default.
void read_pdo_mapping(const Node& d, canopen::DriveConfig& c, const NodeConfig& out, std::int8_t mode) {
  const bool lists = d.has("rpdo") || d.has("tpdo");
  if (lists && d.has("pdo")) fail_at(d, d.has("rpdo") ? "rpdo" : "tpdo", "given with pdo: (expected a preset or rpdo/tpdo lists, not both)");
  if (lists) {
    if (!d.has("rpdo")) fail_at(d, "rpdo", "missing (explicit mappings need both rpdo and tpdo lists)");
    if (!d.has("tpdo")) fail_at(d, "tpdo", "missing (explicit mappings need both rpdo and tpdo lists)");
    canopen::PdoLayout l;
    l.rpdo = read_pdo_list(d.at("rpdo"), true, out.master.fd);
    l.tpdo = read_pdo_list(d.at("tpdo"), false, out.master.fd);
    c.set_pdo_layout(l);
    check_mapping_for_mode(d, "rpdo", "tpdo", "the rpdo/tpdo mapping", c, out.control.mode);
    return;
  }
  canopen::PdoPreset p = mode == canopen::cia402::kModeCst ? canopen::PdoPreset::Cst : canopen::PdoPreset::CspOffsets;
  if (auto v = d.find("pdo")) {
    const std::string name = v->as<std::string>();
    if (!canopen::pdo_preset_from_name(name.c_str(), p))
      v->fail("'" + name + "' (expected csp_offsets, cst, csp_torque8 or csp_velocity8, or rpdo/tpdo lists)");
  }
  c.set_pdo_layout(canopen::pdo_preset_layout(p, out.master.fd, out.master.cycle_period_ns));
  const char* key = d.has("pdo") ? "pdo" : "node_id";  // the default: named at the drive
  check_mapping_for_mode(d, key, key, std::string("pdo ") + canopen::pdo_preset_name(p), c, out.control.mode);
}

// ---- what is written at boot besides the PDOs

/// An option code (0x6007, 0x605A): an integer in [lo, hi], or "keep" (not written).
std::optional<std::int16_t> option_code(const Node& d, std::string_view key, std::int16_t fallback, int lo, int hi) {
  auto v = d.find(key);
  if (!v) return fallback;
  if (v->is_scalar() && v->yaml().Scalar() == "keep") return std::nullopt;
  return static_cast<std::int16_t>(v->as<int>(Range::between(lo, hi)));
}

/// drives[].sdo: [{object: "0xINDEX:SUB/BITS", value: N} | {object: "0xINDEX:SUB", string: "..."}].
void read_sdo_writes(const Node& list, canopen::DriveConfig& c) {
  if (!list.is_sequence()) list.fail("expected a list of {object, value} or {object, string}");
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Node w = list[k];
    if (!w.is_map()) w.fail("expected a mapping {object: \"0xINDEX:SUB/BITS\", value: N} or {object, string}");
    w.only_keys({"object", "value", "string"});
    if (w.has("value") == w.has("string")) w.fail("expected exactly one of value and string");
    const Node o = w.at("object");
    canopen::SdoWrite sw;
    if (w.has("string")) {
      std::string obj = o.as<std::string>();
      if (obj.find('/') == std::string::npos) obj += "/8";  // the length comes from the string
      const canopen::PdoEntry e = parse_map_entry(o, obj);
      const std::string text = w.get<std::string>("string");
      if (text.empty() || text.size() > canopen::kSdoMaxData)
        fail_at(w, "string", std::to_string(text.size()) + " bytes (expected 1 to " + std::to_string(canopen::kSdoMaxData) + ")");
      sw = canopen::SdoWrite::bytes(e.index, e.sub, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    } else {
      const canopen::PdoEntry e = parse_map_entry(o, o.as<std::string>());
      if (e.bits != 8 && e.bits != 16 && e.bits != 32) o.fail("length " + std::to_string(e.bits) + " bits (expected 8, 16 or 32)");
      const Node v = w.at("value");
      std::int64_t x = 0;
      const std::string t = v.as<std::string>();
      char* end = nullptr;
      const bool hex = t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X');
      x = hex ? static_cast<std::int64_t>(std::strtoull(t.c_str(), &end, 16)) : std::strtoll(t.c_str(), &end, 10);
      if (t.empty() || end == nullptr || *end != '\0') v.fail("'" + t + "' is not an integer (expected decimal or 0x hexadecimal)");
      const std::int64_t lo = -(std::int64_t{1} << (e.bits - 1)), hi = (std::int64_t{1} << e.bits) - 1;
      if (x < lo || x > hi)
        v.fail(t + " does not fit " + std::to_string(e.bits) + " bits (expected " + std::to_string(lo) + " .. " + std::to_string(hi) + ")");
      const std::uint64_t mask = (std::uint64_t{1} << e.bits) - 1;  // two's complement in the object's length
      sw = canopen::SdoWrite{e.index, e.sub, static_cast<std::uint32_t>(static_cast<std::uint64_t>(x) & mask),
                             static_cast<std::uint8_t>(e.bits / 8)};
    }
    if (!c.add_write(sw)) w.fail("more than " + std::to_string(canopen::kMaxExtraSdoWrites) + " SDO writes for this drive");
  }
}

void read_boot_writes(const Node& d, canopen::DriveConfig& c, bool& max_torque_given) {
  c.abort_connection_option = option_code(d, "abort_connection_option", 3, -32768, 3);
  c.quick_stop_option = option_code(d, "quick_stop_option", 2, -32768, 8);
  max_torque_given = d.has("max_torque");
  c.max_torque_Nm = d.get_or<double>("max_torque", 0.0, Range::non_negative());
  if (auto l = d.find("sdo")) read_sdo_writes(*l, c);
}

// ---- drives[].eds

/// The EDS named by drives[i].eds, read (a path relative to the configuration's folder).
void read_eds_key(const Node& d, std::size_t i, NodeConfig& out) {
  auto v = d.find("eds");
  if (!v) return;
  std::string path = v->as<std::string>();
  if (path.empty()) v->fail("empty path (expected an EDS file)");
  if (path.front() != '/') {
    const std::string& cfg = d.file();
    const std::size_t slash = cfg.rfind('/');
    if (slash != std::string::npos) path = cfg.substr(0, slash + 1) + path;
  }
  out.eds_path[i] = path;
  out.eds_line[i] = v->line();
  try {
    out.eds[i] = std::make_shared<const canopen::Dictionary>(canopen::load_eds(path));
  } catch (const canopen::EdsError& e) {
    v->fail(e.what());
  }
}

/// The EDS's identity where the configuration gives none; then the check of what the boot
/// does against the EDS, the first finding refused.
void apply_and_check_eds(const config::Node& root, NodeConfig& out, bool check) {
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    if (!check || !out.eds[i]) continue;
    const canopen::Dictionary& eds = *out.eds[i];
    canopen::DriveConfig& d = out.master.drives[i];
    const std::string key = "drives[" + std::to_string(i) + "].eds";
    const canopen::EdsCheck r = canopen::check_against_eds(eds, d, boot_plan(out, i));
    if (!r.ok()) throw config::ConfigError(root.file(), out.eds_line[i], key, r.findings.front().message(eds));
    // Expected identity from the EDS (after the check: a configured one was compared); the
    // boot's mismatch message then names the EDS's [DeviceInfo].
    auto take = [&](const canopen::DictValue& v, std::uint32_t& field) {
      if (field == 0 && v.present && v.numeric && !v.node_id) {
        field = static_cast<std::uint32_t>(v.constant.magnitude);
        std::snprintf(d.expected_source.data(), d.expected_source.size(), "%s:%d [DeviceInfo]", eds.file.c_str(),
                      eds.device.line);
      }
    };
    take(eds.device.vendor_number, d.expected.vendor);
    take(eds.device.product_number, d.expected.product);
  }
}

void read_drive(const Node& d, std::size_t i, NodeConfig& out, std::int8_t mode_default) {
  d.only_keys({"name", "node_id", "mode", "gear_ratio", "counts_per_rev", "direction", "zero_offset",
               "rated_torque", "torque_offset_reference", "torque_limit", "velocity_units_per_count_s",
               "heartbeat_ms", "consumer_heartbeat_ms", "heartbeat_timeout_ms", "reset_communication",
               "vendor_id", "product_code", "interpolation", "interpolation_submode", "pdo", "rpdo", "tpdo",
               "abort_connection_option", "quick_stop_option", "max_torque", "sdo", "eds"});
  static const char* const kNames[] = {"crank1", "crank2", "crank3", "phi"};
  out.drive_names[i] = d.get_or<std::string>("name", kNames[i]);
  const auto node = static_cast<std::uint8_t>(d.get<int>("node_id", Range::between(1, 127)));
  const std::int8_t mode = d.get_enum_or<std::int8_t>(
      "mode", mode_default, {{"csp", canopen::cia402::kModeCsp}, {"cst", canopen::cia402::kModeCst}});
  if (mode != mode_default)
    fail_at(d, "mode", std::string("'") + (mode == canopen::cia402::kModeCst ? "cst" : "csp") +
                           "' does not fit control.mode " +
                           control::mode_name(out.control.mode) + " (expected " +
                           (mode_default == canopen::cia402::kModeCst ? "cst" : "csp") + ")");
  canopen::DriveConfig c = canopen::default_drive_config(node, mode, out.master.fd);
  read_pdo_mapping(d, c, out, mode);
  canopen::DriveScaling& s = c.scaling;
  s.gear_ratio = d.get_or<double>("gear_ratio", 1.0, Range::positive());
  s.counts_per_rev = d.get_or<double>("counts_per_rev", 131072.0, Range::positive());
  s.direction = d.get_or<int>("direction", 1, Range::between(-1, 1));
  if (s.direction == 0) fail_at(d, "direction", "0 (expected 1 or -1)");
  s.zero_offset_rad = d.get_or<double>("zero_offset", 0.0);
  s.rated_torque_mNm = d.get_or<double>("rated_torque", 0.0, Range::non_negative());
  s.torque_offset_reference_mNm = d.get_or<double>("torque_offset_reference", 0.0, Range::non_negative());
  s.torque_limit_Nm = d.get_or<double>("torque_limit", 0.0, Range::non_negative());
  s.velocity_units_per_count_s = d.get_or<double>("velocity_units_per_count_s", 1.0, Range::positive());
  c.producer_heartbeat_ms = static_cast<std::uint16_t>(d.get_or<int>("heartbeat_ms", 100, Range::between(0, 65535)));
  c.consumer_heartbeat_ms =
      static_cast<std::uint16_t>(d.get_or<int>("consumer_heartbeat_ms", 300, Range::between(0, 65535)));
  c.heartbeat_timeout_ns = d.get_or<long>("heartbeat_timeout_ms", 0, Range::between(0, 60'000)) * kNsPerMs;
  c.reset_communication = d.get_or<bool>("reset_communication", true);
  c.expected.vendor = get_id(d, "vendor_id", 0, 0xFFFFFFFFu);
  c.expected.product = get_id(d, "product_code", 0, 0xFFFFFFFFu);
  // CSP interpolation (control/controller.hpp, CSP timing), 0x60C0 interpolation sub-mode
  // select at boot: linear 0 (CiA 402's own); cubic the vendor's value, interpolation_submode
  // (default -1, the simulated drives' cubic with the velocity offsets as slopes); hold
  // (no interpolation) written only when interpolation_submode gives the vendor's value.
  // csp_none sends no velocity offsets, which a cubic drive with 0x60B1 mapped takes as its
  // slopes: such a drive interpolates linearly there (without 0x60B1 it takes the slopes
  // from the targets). 0x60C2 (the interpolation period) is added for every CSP drive once
  // the period is known (read_node_config).
  auto interp = d.get_enum_or<control::CspInterpolation>("interpolation", control::CspInterpolation::Linear,
                                                        {{"linear", control::CspInterpolation::Linear},
                                                         {"cubic", control::CspInterpolation::Cubic},
                                                         {"hold", control::CspInterpolation::Hold}});
  if (interp == control::CspInterpolation::Linear && d.has("interpolation_submode"))
    fail_at(d, "interpolation_submode",
            "given with interpolation: linear (0x60C0 = 0, the standard's; the key is the vendor's value of cubic or hold)");
  const bool velocity_offset = canopen::pdo_maps(c.rpdo, canopen::cia402::kVelocityOffset);
  out.control.velocity_offset_mapped[i] = velocity_offset;
  if (mode == canopen::cia402::kModeCsp) {
    if (interp == control::CspInterpolation::Cubic && velocity_offset &&
        out.control.mode == control::ControlMode::CspPosition)
      interp = control::CspInterpolation::Linear;
    int sub = 0;  // linear
    if (interp == control::CspInterpolation::Cubic)
      sub = d.get_or<int>("interpolation_submode", -1, Range::between(-32768, -1));
    else if (interp == control::CspInterpolation::Hold)
      sub = d.get_or<int>("interpolation_submode", 0, Range::between(-32768, -1));
    if (interp != control::CspInterpolation::Hold || d.has("interpolation_submode"))
      (void)c.add_write(  // the first of the drive's further writes: there is room
          canopen::SdoWrite{kInterpolationSubMode, 0, static_cast<std::uint16_t>(static_cast<std::int16_t>(sub)), 2});
  }
  out.control.interpolation[i] = interp;
  read_boot_writes(d, c, out.max_torque_given[i]);
  read_eds_key(d, i, out);
  out.master.drives[i] = c;
}

void read_drives(const Node& root, NodeConfig& out) {
  if (!root.has("drives"))
    fail_at(root, "drives", "missing (expected a list of 4 drives: crank1, crank2, crank3, phi)");
  const Node list = root.at("drives");
  if (!list.is_sequence() || list.size() != kDriveCount)
    list.fail("got " + std::string(list.is_sequence() ? std::to_string(list.size()) + " entries" : "no list") +
              " (expected a list of 4 drives: crank1, crank2, crank3, phi)");
  const std::int8_t mode = control::is_cst(out.control.mode) ? canopen::cia402::kModeCst
                                                             : canopen::cia402::kModeCsp;
  std::set<int> ids;
  std::set<std::string> names;
  for (std::size_t i = 0; i < kDriveCount; ++i) {
    const Node d = list[i];
    if (!d.is_map()) d.fail("expected a mapping (name, node_id, ...)");
    read_drive(d, i, out, mode);
    const int id = out.master.drives[i].node_id;
    if (!ids.insert(id).second) fail_at(d, "node_id", std::to_string(id) + " used by another drive (expected unique node ids)");
    if (id == out.master.node_id)
      fail_at(d, "node_id", std::to_string(id) + " is the master's own node id (bus.master_node_id)");
    if (!names.insert(out.drive_names[i]).second)
      fail_at(d, "name", "'" + out.drive_names[i] + "' used twice (expected unique names)");
  }
  out.master.drive_count = kDriveCount;
}

void read_control(const Node& c, NodeConfig& out) {
  if (c.has("csp_interpolation"))
    fail_at(c, "csp_interpolation",
            "moved to the drives: drives[].interpolation (linear | cubic | hold) and interpolation_submode");
  c.only_keys({"mode", "payload", "payload_rate", "start_on_launch", "max_payload", "pd", "computed_torque", "stop", "start", "monitor",
               "feedback_timeout_cycles", "delay_compensation", "feedback_age_cycles", "setpoint_lead_cycles", "pose_lookahead", "boot_timeout_ms", "enable_timeout_ms",
               "payload_estimation", "payload_estimator"});
  control::ControllerConfig& k = out.control;
  k.mode = c.get_enum_or<control::ControlMode>("mode", control::ControlMode::CspTorque,
                                               {{"csp_none", control::ControlMode::CspPosition},
                                                {"csp_velocity", control::ControlMode::CspVelocity},
                                                {"csp_torque", control::ControlMode::CspTorque},
                                                {"cst_pd", control::ControlMode::CstPd},
                                                {"cst_computed_torque", control::ControlMode::CstComputedTorque}});
  k.max_payload = c.get_or<double>("max_payload", 20.0, Range::non_negative());
  k.payload = c.get_or<double>("payload", out.robot.params.raw.inertia.payload, Range::between(0.0, k.max_payload));
  k.payload_rate = c.get_or<double>("payload_rate", k.payload_rate, Range::non_negative());
  out.start_on_launch = c.get_enum_or<StartPolicy>("start_on_launch", StartPolicy::AfterCleanExit,
                                                   {{"always", StartPolicy::Always},
                                                    {"after_clean_exit", StartPolicy::AfterCleanExit},
                                                    {"never", StartPolicy::Never}});
  control::PayloadEstimatorConfig& pe = k.payload_estimation;
  pe.mode = c.get_enum_or<control::PayloadEstimation>("payload_estimation", control::PayloadEstimation::Off,
                                                      {{"off", control::PayloadEstimation::Off},
                                                       {"report", control::PayloadEstimation::Report},
                                                       {"adapt", control::PayloadEstimation::Adapt}});
  if (auto e = c.find_map("payload_estimator")) {
    e->only_keys({"time_constant", "min_information", "min_speed"});
    pe.time_constant = e->get_or<double>("time_constant", pe.time_constant, Range::positive());
    pe.min_information = e->get_or<double>("min_information", pe.min_information, Range::non_negative());
    pe.min_speed = e->get_or<double>("min_speed", pe.min_speed, Range::non_negative());
  }
  if (auto pd = c.find_map("pd")) {
    pd->only_keys({"kp", "kd"});
    k.pd.kp = get_vec4(*pd, "kp", k.pd.kp, Range::non_negative());
    k.pd.kd = get_vec4(*pd, "kd", k.pd.kd, Range::non_negative());
  }
  if (auto ct = c.find_map("computed_torque")) {
    ct->only_keys({"kp", "kd"});
    k.ct.kp = get_vec4(*ct, "kp", k.ct.kp, Range::non_negative());
    k.ct.kd = get_vec4(*ct, "kd", k.ct.kd, Range::non_negative());
  }
  if (auto st = c.find_map("stop")) {
    st->only_keys({"decel", "phi_decel", "stale_cycles"});
    k.stop.decel = st->get_or<double>("decel", k.stop.decel, Range::positive());
    k.stop.phi_decel = st->get_or<double>("phi_decel", k.stop.phi_decel, Range::positive());
    k.stop.stale_cycles = st->get_or<unsigned>("stale_cycles", k.stop.stale_cycles, Range::between(1, 1000));
  }
  if (auto s = c.find_map("start")) {
    s->only_keys({"position_tolerance", "phi_tolerance", "speed_max"});
    k.start_position_tolerance = s->get_or<double>("position_tolerance", k.start_position_tolerance, Range::positive());
    k.start_phi_tolerance = s->get_or<double>("phi_tolerance", k.start_phi_tolerance, Range::positive());
    k.start_speed_max = s->get_or<double>("speed_max", k.start_speed_max, Range::positive());
  }
  if (auto m = c.find_map("monitor")) {
    m->only_keys({"v_max", "a_max", "phid_max", "phidd_max", "position_tolerance", "velocity_tolerance", "late_us"});
    auto& M = k.monitor;
    M.v_max = m->get_or<double>("v_max", M.v_max, Range::positive());
    M.a_max = m->get_or<double>("a_max", M.a_max, Range::positive());
    M.phid_max = m->get_or<double>("phid_max", M.phid_max, Range::positive());
    M.phidd_max = m->get_or<double>("phidd_max", M.phidd_max, Range::positive());
    M.position_tolerance = m->get_or<double>("position_tolerance", M.position_tolerance, Range::non_negative());
    M.velocity_tolerance = m->get_or<double>("velocity_tolerance", M.velocity_tolerance, Range::non_negative());
    M.late_ns = static_cast<std::uint64_t>(m->get_or<long>("late_us", 500, Range::between(0, 1'000'000))) * 1000u;
  }
  k.feedback_timeout_cycles = c.get_or<unsigned>("feedback_timeout_cycles", 3, Range::between(1, 1000));
  k.delay_compensation = c.get_or<bool>("delay_compensation", k.delay_compensation);
  k.feedback_age_cycles = c.get_or<unsigned>("feedback_age_cycles", k.feedback_age_cycles, Range::between(0, 4));
  k.setpoint_lead_cycles = c.get_or<unsigned>("setpoint_lead_cycles", k.setpoint_lead_cycles, Range::between(1, 4));
  k.pose_lookahead = c.get_or<bool>("pose_lookahead", k.pose_lookahead);
  // Cycle counts are derived once the period is known (bus.period_us): see read_node_config().
  out.control.boot_timeout_cycles = static_cast<std::uint32_t>(c.get_or<long>("boot_timeout_ms", 0, Range::non_negative()));
  out.control.enable_timeout_cycles = static_cast<std::uint32_t>(c.get_or<long>("enable_timeout_ms", 0, Range::non_negative()));
}

void read_limits(const Node& l, NodeConfig& out) {
  l.only_keys({"workspace", "joint", "velocity", "torque", "reaction", "velocity_reaction", "torque_reaction"});
  control::Limits& L = out.control.limits;
  if (auto w = l.find_map("workspace")) {
    w->only_keys({"box_min", "box_max", "radius", "phi_min", "phi_max"});
    L.workspace.box_min = get_vec3(*w, "box_min", L.workspace.box_min);
    L.workspace.box_max = get_vec3(*w, "box_max", L.workspace.box_max);
    for (int i = 0; i < 3; ++i)
      if (!(L.workspace.box_min[i] < L.workspace.box_max[i])) fail_at(*w, "box_max", "not above box_min in every axis");
    L.workspace.radius = w->get_or<double>("radius", L.workspace.radius, Range::positive());
    L.workspace.phi_min = w->get_or<double>("phi_min", L.workspace.phi_min);
    L.workspace.phi_max = w->get_or<double>("phi_max", L.workspace.phi_max);
    if (!(L.workspace.phi_min < L.workspace.phi_max)) fail_at(*w, "phi_max", "not above phi_min");
  }
  if (auto j = l.find_map("joint")) {
    j->only_keys({"q_min", "q_max"});
    L.joint.q_min = get_vec4(*j, "q_min", L.joint.q_min);
    L.joint.q_max = get_vec4(*j, "q_max", L.joint.q_max);
    for (int i = 0; i < 4; ++i)
      if (!(L.joint.q_min[i] < L.joint.q_max[i])) fail_at(*j, "q_max", "not above q_min for every joint");
  }
  L.joint.qd_max = get_vec4(l, "velocity", L.joint.qd_max, Range::positive());
  L.joint.tau_max = get_vec4(l, "torque", L.joint.tau_max, Range::positive());
  const std::initializer_list<config::EnumEntry<control::LimitAction>> actions = {
      {"saturate", control::LimitAction::Saturate}, {"stop", control::LimitAction::Stop}};
  const control::LimitAction both = l.get_enum_or("reaction", control::LimitAction::Saturate, actions);
  L.joint.velocity_action = l.get_enum_or("velocity_reaction", both, actions);
  L.joint.torque_action = l.get_enum_or("torque_reaction", both, actions);
}

void read_pose_input(const Node& p, NodeConfig& out) {
  p.only_keys({"source", "base_id", "fd", "file", "t0", "duration", "pick_place"});
  PoseInputConfig& c = out.pose;
  c.source = p.get_enum_or<PoseInputKind>("source", PoseInputKind::TestTrajectory,
                                          {{"bus", PoseInputKind::Bus},
                                           {"file", PoseInputKind::File},
                                           {"test_trajectory", PoseInputKind::TestTrajectory},
                                           {"pick_place", PoseInputKind::PickPlace}});
  if (auto pp = p.find_map("pick_place")) {
    pp->only_keys({"center", "direction_deg", "width", "height", "lift_time", "across_time", "dwell"});
    model::PickPlaceShape& s = c.pick_place;
    s.center = get_vec3(*pp, "center", s.center);
    s.direction_deg = pp->get_or<double>("direction_deg", s.direction_deg, Range::between(-360.0, 360.0));
    s.width = pp->get_or<double>("width", s.width, Range::non_negative());
    s.height = pp->get_or<double>("height", s.height, Range::non_negative());
    s.lift_time = pp->get_or<double>("lift_time", s.lift_time, Range::positive());
    s.across_time = pp->get_or<double>("across_time", s.across_time, Range::positive());
    s.dwell = pp->get_or<double>("dwell", s.dwell, Range::non_negative());
    if (const char* why = model::validate(s)) fail_at(*pp, "across_time", why);
  }
  c.layout.base_id = get_id(p, "base_id", 0x1F0, 0x7FF);
  c.layout.format = p.get_or<bool>("fd", false) ? control::PoseFrameFormat::Fd : control::PoseFrameFormat::Classic;
  c.file = p.get_or<std::string>("file", "");
  if (c.source == PoseInputKind::File && c.file.empty()) fail_at(p, "file", "missing (source: file needs a trajectory CSV path)");
  c.t0 = p.get_or<double>("t0", 0.0, Range::non_negative());
  c.duration = p.get_or<double>("duration", model::kTestTrajectoryDuration, Range::positive());
  if (c.source == PoseInputKind::Bus) {
    if (c.layout.format == control::PoseFrameFormat::Fd && !out.master.fd)
      fail_at(p, "fd", "true on a classic bus (bus.fd: false)");
    std::array<std::uint8_t, kDriveCount> ids{};
    for (std::size_t i = 0; i < kDriveCount; ++i) ids[i] = out.master.drives[i].node_id;
    std::uint32_t bad = 0;
    if (!control::pose_ids_valid(c.layout, ids.data(), ids.size(), bad)) {
      char b[96];
      std::snprintf(b, sizeof b, "pose frame identifier 0x%03X collides with CiA 301 identifiers", bad);
      fail_at(p, "base_id", b);
    }
    // The interpolator's frames share the bus: count them in the budget (worst case
    // with the acceleration frame).
    const bool fd = c.layout.format == control::PoseFrameFormat::Fd;
    out.master.interpolator_frames = fd ? 1 : 5;
    out.master.interpolator_len = fd ? 64 : 8;
  }
  out.control.monitor.counter_modulus = control::counter_modulus(c.layout.format);
}

void read_logging(const Node& l, NodeConfig& out) {
  l.only_keys({"level"});
  out.log_level = l.get_enum_or<LogLevelName>("level", LogLevelName::Info,
                                              {{"trace", LogLevelName::Trace}, {"debug", LogLevelName::Debug},
                                               {"info", LogLevelName::Info}, {"warn", LogLevelName::Warn},
                                               {"error", LogLevelName::Error}, {"critical", LogLevelName::Critical}});
}

void read_telemetry(const Node& t, NodeConfig& out) {
  t.only_keys({"path", "decimation", "capacity"});
  out.telemetry.path = t.get_or<std::string>("path", "");
  out.telemetry.decimation = t.get_or<unsigned>("decimation", 1, Range::between(1, 100000));
  out.telemetry.capacity = t.get_or<unsigned>("capacity", 8192, Range::between(16, 1u << 22));
}

void read_status(const Node& s, NodeConfig& out) {
  s.only_keys({"socket", "state_file"});
  out.status.socket = s.get_or<std::string>("socket", "");
  out.status.state_file = s.get_or<std::string>("state_file", "");
  if (out.status.socket.size() >= 108) fail_at(s, "socket", "path longer than 107 characters");
}

void read_rt(const Node& r, NodeConfig& out) {
  r.only_keys({"priority", "require_fifo", "cpus", "lock_memory", "require_lock", "stack_prefault_kib",
               "heap_prefault_kib"});
  rt::RtConfig& c = out.rt;
  c.priority = r.get_or<int>("priority", 80, Range::between(0, 99));
  c.require_fifo = r.get_or<bool>("require_fifo", false);
  if (auto cpus = r.find("cpus")) {
    std::string err;
    if (!rt::parse_cpu_list(cpus->as<std::string>(), c.cpus, err)) cpus->fail(err);
  }
  c.lock_memory = r.get_or<bool>("lock_memory", true);
  c.require_lock = r.get_or<bool>("require_lock", false);
  c.stack_prefault_kib = r.get_or<unsigned>("stack_prefault_kib", 256, Range::between(0, 65536));
  c.heap_prefault_kib = r.get_or<unsigned>("heap_prefault_kib", 4096, Range::between(0, 1u << 20));
}

/// 0x60C2 interpolation time period (sub 1: UNSIGNED8 mantissa, sub 2: INTEGER8 power of
/// ten, seconds) for every CSP drive, every interpolation: the SYNC period, written at boot
/// after 0x60C0. A period that is no whole number 1..255 times a power of ten seconds is
/// refused at bus.period_us.
void add_interpolation_period(const Node& root, NodeConfig& out) {
  bool csp = false;
  for (std::size_t i = 0; i < out.master.drive_count; ++i) csp = csp || out.master.drives[i].mode == canopen::cia402::kModeCsp;
  if (!csp) return;
  std::uint8_t mantissa = 0;
  std::int8_t exponent = 0;
  if (!canopen::cia402::interpolation_period(out.master.cycle_period_ns, mantissa, exponent)) {
    const std::string why = std::to_string(out.master.cycle_period_ns / 1000) +
                            " us is no whole number 1..255 times a power of ten seconds, as 0x60C2 interpolation "
                            "time period needs it (expected e.g. 4000, 2500, 2000, 1250, 1000)";
    if (auto b = root.find_map("bus")) fail_at(*b, "period_us", why);
    throw config::ConfigError(root.file(), 0, "bus.period_us", why);
  }
  for (std::size_t i = 0; i < out.master.drive_count; ++i) {
    canopen::DriveConfig& d = out.master.drives[i];
    if (d.mode != canopen::cia402::kModeCsp) continue;
    if (!d.add_write(canopen::SdoWrite{kInterpolationPeriod, 1, mantissa, 1}) ||
        !d.add_write(canopen::SdoWrite{kInterpolationPeriod, 2, static_cast<std::uint8_t>(exponent), 1}))
      throw config::ConfigError(root.file(), 0, "drives[" + std::to_string(i) + "].sdo",
                                "more than " + std::to_string(canopen::kMaxExtraSdoWrites) +
                                    " SDO writes for this drive with 0x60C0 and 0x60C2 (interpolation)");
  }
}

/// True (and the message) if the bus load of `m` exceeds its ceiling.
bool bus_load_error(const canopen::MasterConfig& m, std::string& msg) {
  const canopen::BusLoad load = canopen::bus_load(m);
  char b[200];
  if (canopen::check_bus_load(load, m.bus_load_ceiling, b, sizeof b)) return false;
  msg = b;
  msg += " with " + std::to_string(m.drive_count) + " drives every " + std::to_string(m.cycle_period_ns / 1000) +
         " us on " + (m.fd ? "CAN FD" : "classic CAN") +
         " (expected a longer period_us, CAN FD or a higher bitrate)";
  return true;
}

}  // namespace

const char* pose_input_name(PoseInputKind k) {
  switch (k) {
    case PoseInputKind::Bus: return "bus";
    case PoseInputKind::File: return "file";
    case PoseInputKind::TestTrajectory: return "test_trajectory";
    case PoseInputKind::PickPlace: return "pick_place";
  }
  return "?";
}

const char* start_policy_name(StartPolicy p) {
  switch (p) {
    case StartPolicy::Always: return "always";
    case StartPolicy::AfterCleanExit: return "after_clean_exit";
    case StartPolicy::Never: return "never";
  }
  return "?";
}

void check_bus_load(const NodeConfig& c) {
  std::string m;
  if (bus_load_error(c.master, m)) throw config::ConfigError(c.file, 0, "bus", m);
}

canopen::BootPlan boot_plan(const NodeConfig& c, std::size_t i) {
  canopen::BootPlan p;
  canopen::build_boot_plan(c.master.drives[i], c.master.node_id, c.master.cycle_period_ns, p);
  return p;
}

NodeConfig read_node_config(const config::Node& root, bool check_eds) {
  NodeConfig out;
  out.robot = config::read_robot_config(root);  // also refuses unknown top-level sections
  out.file = root.file();
  out.master.cycle_period_ns = 4'000'000;  // bus.period_us default, also without a bus section
  if (auto b = root.find_map("bus")) read_bus(*b, out);
  out.control.period = static_cast<double>(out.master.cycle_period_ns) * 1e-9;
  out.control.reduction = out.robot.reduction;
  // Read as ms (0 = derived from the bus time-outs) and converted to cycles below.
  out.control.boot_timeout_cycles = 0;
  out.control.enable_timeout_cycles = 0;
  if (auto c = root.find_map("control")) read_control(*c, out);
  read_drives(root, out);
  add_interpolation_period(root, out);
  if (auto l = root.find_map("limits")) read_limits(*l, out);
  // 0x6072 max torque: by default the joint's torque limit (limits.torque).
  for (std::size_t i = 0; i < kDriveCount; ++i)
    if (!out.max_torque_given[i])
      out.master.drives[i].max_torque_Nm = out.control.limits.joint.tau_max[static_cast<Eigen::Index>(i)];
  if (auto p = root.find_map("pose_input")) read_pose_input(*p, out);
  if (auto l = root.find_map("logging")) read_logging(*l, out);
  if (auto t = root.find_map("telemetry")) read_telemetry(*t, out);
  if (auto s = root.find_map("status")) read_status(*s, out);
  if (auto r = root.find_map("rt")) read_rt(*r, out);

  // Time-outs in ms -> cycles of the control period (0 = the master's own time-outs).
  const double T = out.control.period;
  const double boot_ms = out.control.boot_timeout_cycles > 0
                             ? out.control.boot_timeout_cycles
                             : 1e-6 * static_cast<double>(out.master.boot_timeout_ns) + 2000.0;
  const double enable_ms = out.control.enable_timeout_cycles > 0
                               ? out.control.enable_timeout_cycles
                               : 1e-6 * static_cast<double>(out.master.enable_timeout_ns) + 500.0;
  out.control.boot_timeout_cycles = ms_to_cycles(boot_ms, T);
  out.control.enable_timeout_cycles = ms_to_cycles(enable_ms, T);

  if (const char* why = control::validate(out.control)) {
    const int line = root.find("control") ? root.at("control").line() : 0;
    throw config::ConfigError(root.file(), line, "control", why);
  }
  apply_and_check_eds(root, out, check_eds);
  // The bus budget, with the figure, refused at start.
  std::string m;
  if (bus_load_error(out.master, m)) {
    const int line = root.find("bus") ? root.at("bus").line_of("period_us") : root.line_of("drives");
    throw config::ConfigError(root.file(), line, "bus", m);
  }
  return out;
}

NodeConfig load_node_config(const std::string& path, bool check_eds) {
  return read_node_config(config::load_file(path), check_eds);
}

}  // namespace delta::node
