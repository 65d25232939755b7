// Simulated CiA 402 drive: object dictionary, SDO server, PDOs, NMT, heartbeat,
// CiA 402 state machine and the CSP/CST loops. See sim_drive.hpp for the behaviour.
#include "delta/sim/drives/sim_drive.hpp"

#include "delta/sim/drives/csp_interpolator.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <numbers>

namespace delta::sim::drives {

namespace co = delta::canopen;
namespace c4 = delta::canopen::cia402;
using c4::State;

namespace {

// ---- the object dictionary table ------------------------------------------------
enum class Access : std::uint8_t { ReadOnly, ReadWrite, Const };
enum PdoDir : std::uint8_t { kNoPdo = 0, kRxPdo = 1, kTxPdo = 2 };

struct Entry {
  std::uint16_t index;
  std::uint8_t sub;
  std::uint8_t size;  ///< bytes: 1, 2 or 4
  bool is_signed;
  Access access;
  std::uint8_t pdo;  ///< PdoDir bits: may be mapped into an RPDO / a TPDO
  std::size_t offset;  ///< into ObjectStore
  std::int64_t min;
  std::int64_t max;
};

constexpr std::size_t kMaxEntries = 192;

struct Table {
  std::array<Entry, kMaxEntries> e{};
  std::size_t n = 0;
};

template <typename T>
std::size_t offset_of(const ObjectStore& proto, const T& field) {
  return static_cast<std::size_t>(reinterpret_cast<const char*>(&field) -
                                  reinterpret_cast<const char*>(&proto));
}

template <typename T>
void add(Table& t, const ObjectStore& proto, std::uint16_t index, std::uint8_t sub, const T& field,
         Access a, std::uint8_t pdo, std::int64_t lo, std::int64_t hi) {
  static_assert(sizeof(T) == 1 || sizeof(T) == 2 || sizeof(T) == 4);
  t.e[t.n++] = Entry{index, sub, static_cast<std::uint8_t>(sizeof(T)), std::is_signed_v<T>, a, pdo,
                     offset_of(proto, field), lo, hi};
}

template <typename T>
void add(Table& t, const ObjectStore& proto, std::uint16_t index, std::uint8_t sub, const T& field,
         Access a, std::uint8_t pdo = kNoPdo) {
  add(t, proto, index, sub, field, a, pdo, static_cast<std::int64_t>(std::numeric_limits<T>::min()),
      static_cast<std::int64_t>(std::numeric_limits<T>::max()));
}

Table build_table() {
  Table t;
  static const ObjectStore p{};
  using A = Access;
  add(t, p, 0x1000, 0, p.device_type, A::Const);
  add(t, p, 0x1001, 0, p.error_register, A::ReadOnly, kTxPdo);
  add(t, p, 0x1006, 0, p.cycle_period_us, A::ReadWrite);
  add(t, p, 0x1016, 0, p.hb_consumer_count, A::Const);
  for (std::size_t k = 0; k < ObjectStore::kHbConsumers; ++k)
    add(t, p, 0x1016, static_cast<std::uint8_t>(k + 1), p.hb_consumer[k], A::ReadWrite, kNoPdo, 0,
        0x007FFFFF);
  add(t, p, 0x1017, 0, p.heartbeat_ms, A::ReadWrite);
  add(t, p, 0x1018, 0, p.identity_count, A::Const);
  add(t, p, 0x1018, 1, p.vendor_id, A::ReadOnly);
  add(t, p, 0x1018, 2, p.product_code, A::ReadOnly);
  add(t, p, 0x1018, 3, p.revision, A::ReadOnly);
  add(t, p, 0x1018, 4, p.serial, A::ReadOnly);
  add(t, p, 0x1029, 0, p.error_behaviour_count, A::Const);
  add(t, p, 0x1029, 1, p.error_behaviour, A::ReadWrite, kNoPdo, 0, 2);
  for (std::size_t n = 0; n < ObjectStore::kPdos; ++n) {
    const auto i = static_cast<std::uint16_t>(n);
    add(t, p, 0x1400 + i, 0, p.rpdo_comm_count, A::Const);
    add(t, p, 0x1400 + i, 1, p.rpdo_cob[n], A::ReadWrite);
    add(t, p, 0x1400 + i, 2, p.rpdo_type[n], A::ReadWrite);
    add(t, p, 0x1600 + i, 0, p.rpdo_map_count[n], A::ReadWrite);
    for (std::size_t k = 0; k < ObjectStore::kMapEntries; ++k)
      add(t, p, 0x1600 + i, static_cast<std::uint8_t>(k + 1), p.rpdo_map[n][k], A::ReadWrite);
    add(t, p, 0x1800 + i, 0, p.tpdo_comm_count, A::Const);
    add(t, p, 0x1800 + i, 1, p.tpdo_cob[n], A::ReadWrite);
    add(t, p, 0x1800 + i, 2, p.tpdo_type[n], A::ReadWrite);
    add(t, p, 0x1800 + i, 3, p.tpdo_inhibit[n], A::ReadWrite);
    add(t, p, 0x1800 + i, 5, p.tpdo_event[n], A::ReadWrite);
    add(t, p, 0x1A00 + i, 0, p.tpdo_map_count[n], A::ReadWrite);
    for (std::size_t k = 0; k < ObjectStore::kMapEntries; ++k)
      add(t, p, 0x1A00 + i, static_cast<std::uint8_t>(k + 1), p.tpdo_map[n][k], A::ReadWrite);
  }
  add(t, p, c4::kErrorCode, 0, p.error_code, A::ReadOnly, kTxPdo);
  add(t, p, c4::kControlword, 0, p.controlword, A::ReadWrite, kRxPdo);
  add(t, p, c4::kStatusword, 0, p.statusword, A::ReadOnly, kTxPdo);
  add(t, p, 0x605A, 0, p.quick_stop_option, A::ReadWrite, kNoPdo, 0, 6);
  add(t, p, 0x6007, 0, p.abort_connection, A::ReadWrite, kNoPdo, 0, 3);
  add(t, p, c4::kModesOfOperation, 0, p.mode, A::ReadWrite, kRxPdo);
  add(t, p, c4::kModesDisplay, 0, p.mode_display, A::ReadOnly, kTxPdo);
  add(t, p, 0x6062, 0, p.position_demand, A::ReadOnly, kTxPdo);
  add(t, p, c4::kPositionActual, 0, p.position_actual, A::ReadOnly, kTxPdo);
  add(t, p, c4::kFollowingErrorWindow, 0, p.following_error_window, A::ReadWrite);
  add(t, p, c4::kVelocityActual, 0, p.velocity_actual, A::ReadOnly, kTxPdo);
  add(t, p, c4::kTargetTorque, 0, p.target_torque, A::ReadWrite, kRxPdo);
  add(t, p, c4::kMaxTorque, 0, p.max_torque, A::ReadWrite, kRxPdo, 0, 32767);
  add(t, p, c4::kRatedTorque, 0, p.rated_torque, A::ReadWrite, kNoPdo, 1, 0xFFFFFFFF);
  add(t, p, c4::kTorqueActual, 0, p.torque_actual, A::ReadOnly, kTxPdo);
  add(t, p, c4::kTargetPosition, 0, p.target_position, A::ReadWrite, kRxPdo);
  add(t, p, 0x6085, 0, p.quick_stop_decel, A::ReadWrite, kNoPdo, 1, 0xFFFFFFFF);
  add(t, p, c4::kVelocityOffset, 0, p.velocity_offset, A::ReadWrite, kRxPdo);
  add(t, p, c4::kTorqueOffset, 0, p.torque_offset, A::ReadWrite, kRxPdo);
  add(t, p, 0x60C0, 0, p.interpolation_submode, A::ReadWrite, kNoPdo, -3, 0);
  add(t, p, 0x60C2, 0, p.ip_period_count, A::Const);
  add(t, p, 0x60C2, 1, p.ip_period_value, A::ReadWrite);
  add(t, p, 0x60C2, 2, p.ip_period_index, A::ReadWrite, kNoPdo, -9, 0);
  add(t, p, 0x60F4, 0, p.following_error_actual, A::ReadOnly, kTxPdo);
  add(t, p, c4::kSupportedModes, 0, p.supported_modes, A::ReadOnly);
  return t;
}

const Table& table() {
  static const Table t = build_table();
  return t;
}

int find_entry(std::uint16_t index, std::uint8_t sub) noexcept {
  const Table& t = table();
  for (std::size_t i = 0; i < t.n; ++i)
    if (t.e[i].index == index && t.e[i].sub == sub) return static_cast<int>(i);
  return -1;
}

bool index_exists(std::uint16_t index) noexcept {
  const Table& t = table();
  for (std::size_t i = 0; i < t.n; ++i)
    if (t.e[i].index == index) return true;
  return false;
}

std::uint32_t load(const ObjectStore& od, const Entry& e) noexcept {
  const auto* p = reinterpret_cast<const unsigned char*>(&od) + e.offset;
  switch (e.size) {
    case 1: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
    case 2: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    default: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
  }
}

void store(ObjectStore& od, const Entry& e, std::uint32_t value) noexcept {
  auto* p = reinterpret_cast<unsigned char*>(&od) + e.offset;
  switch (e.size) {
    case 1: { const auto v = static_cast<std::uint8_t>(value); std::memcpy(p, &v, 1); break; }
    case 2: { const auto v = static_cast<std::uint16_t>(value); std::memcpy(p, &v, 2); break; }
    default: std::memcpy(p, &value, 4); break;
  }
}

/// The value as the signed or unsigned number it stands for.
std::int64_t as_number(const Entry& e, std::uint32_t raw) noexcept {
  if (!e.is_signed) return static_cast<std::int64_t>(raw);
  switch (e.size) {
    case 1: return static_cast<std::int8_t>(static_cast<std::uint8_t>(raw));
    case 2: return static_cast<std::int16_t>(static_cast<std::uint16_t>(raw));
    default: return static_cast<std::int32_t>(raw);
  }
}

std::uint32_t mask(std::uint32_t v, std::uint8_t size) noexcept {
  return size >= 4 ? v : (v & ((1u << (8 * size)) - 1u));
}

/// Resolve a mapping entry (index << 16 | sub << 8 | bits) for a direction; -1 if it
/// cannot be mapped.
int resolve_mapping(std::uint32_t m, std::uint8_t dir) noexcept {
  const int i = find_entry(static_cast<std::uint16_t>(m >> 16), static_cast<std::uint8_t>(m >> 8));
  if (i < 0) return -1;
  const Entry& e = table().e[static_cast<std::size_t>(i)];
  if ((e.pdo & dir) == 0) return -1;
  if ((m & 0xFF) != 8u * e.size) return -1;
  return i;
}

bool pdo_valid(std::uint32_t cob) noexcept { return (cob & 0x80000000u) == 0; }

std::int32_t wrap32(std::int64_t v) noexcept {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::uint64_t>(v)));
}

template <typename T>
T clamp_round(double v) noexcept {
  const double lo = static_cast<double>(std::numeric_limits<T>::min());
  const double hi = static_cast<double>(std::numeric_limits<T>::max());
  if (!(v == v)) return 0;
  return static_cast<T>(std::llround(std::clamp(v, lo, hi)));
}

/// Error register bits (0x1001) for an EMCY code: generic always, plus the class.
std::uint8_t register_bits(std::uint16_t code) noexcept {
  std::uint8_t r = 0x01;
  switch (code >> 12) {
    case 0x2: r |= 0x02; break;  // current
    case 0x3: r |= 0x04; break;  // voltage
    case 0x4: r |= 0x08; break;  // temperature
    case 0x8: r |= ((code & 0xFF00) == 0x8100 ? 0x10 : 0x20); break;  // communication / profile
    default: break;
  }
  return r;
}

constexpr std::int64_t kMs = 1'000'000;

}  // namespace

// ---- construction and resets ----------------------------------------------------

SimDrive::SimDrive(const DriveParams& p) noexcept : p_(p) {
  if (!(p_.counts_per_rev > 0.0)) p_.counts_per_rev = 1.0;
  if (!(p_.gear_ratio != 0.0)) p_.gear_ratio = 1.0;
  p_.direction = p_.direction < 0 ? -1 : 1;
  if (!(p_.internal_rate_hz > 0.0)) p_.internal_rate_hz = 8000.0;
  if (!(p_.cycle_period_s > 0.0)) p_.cycle_period_s = 0.002;
  // Only CSP and CST are implemented; anything else is reported as not supported.
  p_.supported_modes &= c4::supported_bit(c4::kModeCsp) | c4::supported_bit(c4::kModeCst);
  reset_communication();
  reset_application();
}

void SimDrive::reset_communication() noexcept {
  const std::uint32_t id = p_.node_id;
  sdo_.reset(p_.node_id);
  od_.device_type = 0x00020192;
  od_.error_register = 0;
  od_.cycle_period_us = static_cast<std::uint32_t>(std::llround(p_.cycle_period_s * 1e6));
  od_.hb_consumer.fill(0);
  od_.heartbeat_ms = p_.heartbeat_producer_ms;
  od_.vendor_id = p_.vendor_id;
  od_.product_code = p_.product_code;
  od_.revision = p_.revision;
  od_.serial = p_.serial != 0 ? p_.serial : id;
  od_.error_behaviour = 0;
  for (std::size_t n = 0; n < ObjectStore::kPdos; ++n) {
    const std::uint32_t invalid = n == 0 ? 0u : 0x80000000u;
    od_.rpdo_cob[n] = (co::kRpdoBase[n] + id) | invalid;
    od_.rpdo_type[n] = 1;
    od_.rpdo_map_count[n] = 0;
    od_.rpdo_map[n].fill(0);
    od_.tpdo_cob[n] = (co::kTpdoBase[n] + id) | 0x40000000u | invalid;
    od_.tpdo_type[n] = 1;
    od_.tpdo_inhibit[n] = 0;
    od_.tpdo_event[n] = 0;
    od_.tpdo_map_count[n] = 0;
    od_.tpdo_map[n].fill(0);
  }
  // CiA 402 default: RPDO1 = controlword, TPDO1 = statusword.
  od_.rpdo_map_count[0] = 1;
  od_.rpdo_map[0][0] = 0x60400010;
  od_.tpdo_map_count[0] = 1;
  od_.tpdo_map[0][0] = 0x60410010;
  rpdo_pending_.fill(false);
  rpdo_len_.fill(0);
  tpdo_sync_count_.fill(0);
  tpdo_sent_once_.fill(false);
  hb_armed_.fill(false);
  resolve_maps();
}

void SimDrive::reset_application() noexcept {
  enable_pending_ = false;
  enable_wait_s_ = 0.0;
  powered_s_ = 0.0;
  od_.error_code = 0;
  od_.controlword = 0;
  last_cw_ = 0;
  od_.quick_stop_option = p_.quick_stop_option;
  od_.abort_connection = p_.abort_connection_option;
  od_.axis_name_len = 0;
  od_.mode = 0;
  od_.mode_display = 0;
  od_.following_error_window = p_.following_error_window;
  od_.target_torque = 0;
  od_.max_torque = p_.max_torque_permille;
  od_.rated_torque = p_.rated_torque_mNm > 0 ? p_.rated_torque_mNm : 1;
  od_.target_position = 0;
  od_.quick_stop_decel = p_.quick_stop_decel > 0 ? p_.quick_stop_decel : 1;
  od_.velocity_offset = 0;
  od_.torque_offset = 0;
  od_.interpolation_submode = interpolation_submode(p_.interpolation);
  interp_ = p_.interpolation;
  // 0x60C2: the SYNC period where it has such a form, else 0 (then 0x1006 serves)
  if (!c4::interpolation_period(std::llround(p_.cycle_period_s * 1e9), od_.ip_period_value, od_.ip_period_index)) {
    od_.ip_period_value = 0;
    od_.ip_period_index = 0;
  }
  od_.supported_modes = p_.supported_modes;
  state_ = State::SwitchOnDisabled;  // transition 1 follows initialisation at once
  integ_ = 0.0;
  t_motor_ = 0.0;
  limited_ = false;
  qs_done_ = false;
  demand_counts_ = pos_counts_;
  follow_err_ = 0.0;
  target_raw_ = wrap32(std::llround(pos_counts_));
  target_cur_ = target_prev_ = target_prev2_ = target_prev3_ = static_cast<double>(std::llround(pos_counts_));
  v_ff_ = v_ff_prev_ = 0.0;
  tau_off_ = tau_off_prev_ = tau_off_prev2_ = 0.0;
}

void SimDrive::boot(FrameSink& out) noexcept {
  nmt_ = co::NmtState::PreOperational;
  out.emit(co::make_heartbeat(p_.node_id, co::NmtState::BootUp));
}

void SimDrive::start(std::int64_t now_ns, FrameSink& out) noexcept {
  start_ns_ = now_ns;
  last_sync_ns_ = now_ns;
  hb_stopped_ = false;
  fault_injected_ = false;
  boot(out);
  next_hb_ns_ = now_ns + static_cast<std::int64_t>(od_.heartbeat_ms) * kMs;
}

double SimDrive::cycle_period_s() const noexcept {
  return od_.cycle_period_us > 0 ? static_cast<double>(od_.cycle_period_us) * 1e-6 : p_.cycle_period_s;
}

double SimDrive::interpolation_period_s() const noexcept {
  const std::int64_t ns = c4::interpolation_period_ns(od_.ip_period_value, od_.ip_period_index);
  return ns > 0 ? static_cast<double>(ns) * 1e-9 : cycle_period_s();
}

double SimDrive::max_torque_Nm() const noexcept {
  return static_cast<double>(od_.max_torque) * 1e-3 * static_cast<double>(od_.rated_torque) * 1e-3;
}

double SimDrive::offset_torque_Nm() const noexcept {
  const double ref = p_.torque_offset_ref_mNm > 0 ? static_cast<double>(p_.torque_offset_ref_mNm)
                                                  : static_cast<double>(od_.rated_torque);
  return static_cast<double>(od_.torque_offset) * 1e-3 * ref * 1e-3;
}

std::uint16_t SimDrive::statusword() const noexcept {
  std::uint16_t sw = c4::state_bits(state_) | c4::kSwRemote;
  switch (state_) {
    case State::ReadyToSwitchOn: case State::SwitchedOn: case State::OperationEnabled:
    case State::QuickStopActive: case State::FaultReactionActive:
      sw |= c4::kSwVoltageEnabled;
      break;
    default: break;
  }
  if (limited_) sw |= c4::kSwInternalLimit;
  if (state_ == State::QuickStopActive && qs_done_) sw |= c4::kSwTargetReached;
  if (state_ == State::OperationEnabled &&
      (od_.mode_display == c4::kModeCsp || od_.mode_display == c4::kModeCst))
    sw |= 1u << 12;  // CSP/CST: drive follows the command value
  if (od_.error_code == 0x8611) sw |= c4::kSwFollowingError;
  return sw;
}

void SimDrive::refresh() noexcept {
  od_.statusword = statusword();
  od_.position_actual = wrap32(std::llround(pos_counts_));
  od_.velocity_actual = clamp_round<std::int32_t>(vel_counts_s_);
  od_.position_demand = wrap32(std::llround(demand_counts_));
  od_.following_error_actual = clamp_round<std::int32_t>(follow_err_);
  od_.torque_actual =
      clamp_round<std::int16_t>(t_motor_ / (static_cast<double>(od_.rated_torque) * 1e-6));
}

void SimDrive::resolve_maps() noexcept {
  vel_offset_mapped_ = false;
  for (std::size_t n = 0; n < ObjectStore::kPdos; ++n) {
    if (pdo_valid(od_.rpdo_cob[n]))
      for (std::size_t k = 0; k < od_.rpdo_map_count[n] && k < ObjectStore::kMapEntries; ++k)
        vel_offset_mapped_ = vel_offset_mapped_ || (od_.rpdo_map[n][k] >> 16) == c4::kVelocityOffset;
    for (std::size_t k = 0; k < ObjectStore::kMapEntries; ++k) {
      rmap_[n][k] = static_cast<std::int16_t>(
          k < od_.rpdo_map_count[n] ? resolve_mapping(od_.rpdo_map[n][k], kRxPdo) : -1);
      tmap_[n][k] = static_cast<std::int16_t>(
          k < od_.tpdo_map_count[n] ? resolve_mapping(od_.tpdo_map[n][k], kTxPdo) : -1);
    }
  }
}

// ---- frames in --------------------------------------------------------------------

bool SimDrive::handle(const CanFrame& f, std::int64_t now_ns, FrameSink& out) noexcept {
  if (nmt_ == co::NmtState::BootUp) return false;  // not powered on
  if (f.flags & (CanFrame::kErr | CanFrame::kExt | CanFrame::kRtr)) return false;
  const std::uint32_t id = f.id;
  if (id == co::kNmtId) {
    handle_nmt(f, now_ns, out);
    return true;
  }
  if (nmt_ == co::NmtState::Stopped) return false;
  if (id == co::kSyncId) {
    if (f.len > 1) {
      ++cnt_.malformed;
      return false;
    }
    handle_sync(now_ns, out);
    return true;
  }
  if (id == co::kSdoRxBase + p_.node_id) {
    handle_sdo(f, now_ns, out);
    return true;
  }
  if (id > co::kHeartbeatBase && id <= co::kHeartbeatBase + 127) {
    if (auto hb = co::parse_heartbeat(f)) {
      for (std::size_t k = 0; k < ObjectStore::kHbConsumers; ++k) {
        const std::uint32_t e = od_.hb_consumer[k];
        if ((e & 0xFFFF) != 0 && ((e >> 16) & 0xFF) == hb->node) {
          hb_last_ns_[k] = now_ns;
          hb_armed_[k] = true;
        }
      }
      return true;
    }
    return false;
  }
  if (nmt_ != co::NmtState::Operational) return false;
  for (std::size_t n = 0; n < ObjectStore::kPdos; ++n) {
    if (pdo_valid(od_.rpdo_cob[n]) && (od_.rpdo_cob[n] & 0x7FF) == id) {
      handle_rpdo(n, f, now_ns, out);
      return true;
    }
  }
  return false;
}

void SimDrive::handle_nmt(const CanFrame& f, std::int64_t now_ns, FrameSink& out) noexcept {
  const auto m = co::parse_nmt(f);
  if (!m) {
    ++cnt_.malformed;
    return;
  }
  if (m->node != 0 && m->node != p_.node_id) return;
  switch (m->cmd) {
    case co::NmtCommand::Start: nmt_ = co::NmtState::Operational; break;
    case co::NmtCommand::Stop: nmt_ = co::NmtState::Stopped; break;
    case co::NmtCommand::PreOperational: nmt_ = co::NmtState::PreOperational; break;
    case co::NmtCommand::ResetNode:
      reset_communication();
      reset_application();
      boot(out);
      next_hb_ns_ = now_ns + static_cast<std::int64_t>(od_.heartbeat_ms) * kMs;
      break;
    case co::NmtCommand::ResetCommunication:
      reset_communication();
      boot(out);
      next_hb_ns_ = now_ns + static_cast<std::int64_t>(od_.heartbeat_ms) * kMs;
      break;
  }
}

void SimDrive::handle_sync(std::int64_t now_ns, FrameSink& out) noexcept {
  ++syncs_;
  last_sync_ns_ = now_ns;
  if (nmt_ == co::NmtState::Operational) {
    // 1. actual values at the SYNC instant
    refresh();
    for (std::size_t n = 0; n < ObjectStore::kPdos; ++n) {
      const std::uint8_t type = od_.tpdo_type[n];
      if (!pdo_valid(od_.tpdo_cob[n]) || type > 240) continue;
      if (type == 0) {
        send_tpdo(n, out, true);
      } else if (++tpdo_sync_count_[n] >= type) {
        tpdo_sync_count_[n] = 0;
        send_tpdo(n, out, false);
      }
    }
    // 2. RPDO data received since the last SYNC takes effect now
    for (std::size_t n = 0; n < ObjectStore::kPdos; ++n) {
      if (rpdo_pending_[n]) {
        rpdo_pending_[n] = false;
        apply_rpdo(n, now_ns, out);
      }
    }
  }
  // 3. the set-points of the coming cycle
  latch_setpoints();
  substeps_since_sync_ = 0;
}

void SimDrive::handle_rpdo(std::size_t n, const CanFrame& f, std::int64_t now_ns,
                           FrameSink& out) noexcept {
  std::size_t len = 0;
  for (std::size_t k = 0; k < od_.rpdo_map_count[n]; ++k) {
    if (rmap_[n][k] < 0) return;  // a broken mapping: not processed
    len += table().e[static_cast<std::size_t>(rmap_[n][k])].size;
  }
  if (f.len < len) {
    ++cnt_.rpdo_length_errors;
    emcy(0x8210, out);
    return;
  }
  std::memcpy(rpdo_buf_[n].data(), f.data.data(), std::min<std::size_t>(len, 8));
  rpdo_len_[n] = static_cast<std::uint8_t>(len);
  if (od_.rpdo_type[n] <= 240) {
    rpdo_pending_[n] = true;  // synchronous: at the next SYNC
  } else {
    apply_rpdo(n, now_ns, out);
  }
}

void SimDrive::apply_rpdo(std::size_t n, std::int64_t now_ns, FrameSink& out) noexcept {
  (void)now_ns;
  bool cw = false;
  bool mode = false;
  const std::int8_t old_mode = od_.mode;
  std::size_t pos = 0;
  for (std::size_t k = 0; k < od_.rpdo_map_count[n]; ++k) {
    const Entry& e = table().e[static_cast<std::size_t>(rmap_[n][k])];
    std::uint32_t v = 0;
    for (std::size_t b = 0; b < e.size; ++b)
      v |= static_cast<std::uint32_t>(rpdo_buf_[n][pos + b]) << (8 * b);
    pos += e.size;
    store(od_, e, v);
    cw = cw || e.index == c4::kControlword;
    mode = mode || e.index == c4::kModesOfOperation;
  }
  if (mode && od_.mode != old_mode) {
    if (check_write(c4::kModesOfOperation, 0, static_cast<std::uint8_t>(od_.mode)) != 0)
      od_.mode = old_mode;  // an unsupported mode through a PDO is ignored
    else
      on_mode();
  }
  if (cw) on_controlword(out);
}

bool SimDrive::send_tpdo(std::size_t n, FrameSink& out, bool only_if_changed) noexcept {
  CanFrame f;
  f.id = od_.tpdo_cob[n] & 0x7FF;
  std::size_t pos = 0;
  for (std::size_t k = 0; k < od_.tpdo_map_count[n]; ++k) {
    if (tmap_[n][k] < 0) return false;
    const Entry& e = table().e[static_cast<std::size_t>(tmap_[n][k])];
    const std::uint32_t v = load(od_, e);
    for (std::size_t b = 0; b < e.size && pos < 8; ++b) f.data[pos++] = static_cast<std::uint8_t>(v >> (8 * b));
  }
  f.len = static_cast<std::uint8_t>(pos);  // 0..8: valid for classic and FD frames
  if (p_.fd_pdos) f.flags = CanFrame::kFd | CanFrame::kBrs;
  if (only_if_changed && tpdo_sent_once_[n] &&
      std::memcmp(tpdo_last_[n].data(), f.data.data(), pos) == 0)
    return false;
  std::memcpy(tpdo_last_[n].data(), f.data.data(), pos);
  tpdo_sent_once_[n] = true;
  out.emit(f);
  return true;
}

void SimDrive::emcy(std::uint16_t code, FrameSink& out) noexcept {
  if (nmt_ != co::NmtState::PreOperational && nmt_ != co::NmtState::Operational) return;
  out.emit(co::make_emcy(p_.node_id, code, od_.error_register));
}

// ---- SDO server -------------------------------------------------------------------

void SimDrive::handle_sdo(const CanFrame& f, std::int64_t now_ns, FrameSink& out) noexcept {
  if (f.len != 8) {
    ++cnt_.malformed;
    return;
  }
  // Fault injection on initiate requests (they carry the object; segments do not).
  const unsigned cs = f.data[0] >> 5;
  const FaultInjection& fi = p_.faults;
  if ((cs == co::kSdoCcsDownloadInit || cs == co::kSdoCcsUploadInit) && fi.sdo_abort_index != 0) {
    const auto index = co::get_u16(&f.data[1]);
    const auto sub = f.data[3];
    if (fi.sdo_abort_index == index && (fi.sdo_abort_sub == 0xFF || fi.sdo_abort_sub == sub)) {
      ++cnt_.sdo_aborts_sent;
      out.emit(co::make_sdo_abort(p_.node_id, index, sub, fi.sdo_abort_code, true));
      return;
    }
  }
  sdo_now_ns_ = now_ns;
  sdo_out_ = &out;
  const auto r = sdo_.on_request(f, *this);
  sdo_out_ = nullptr;
  if (!r) return;
  if ((r->data[0] >> 5) == co::kSdoAbort) ++cnt_.sdo_aborts_sent;
  out.emit(*r);
}

namespace {
constexpr char kDeviceName[] = "delta-ct simulated CiA 402 servo drive";
constexpr char kHardwareVersion[] = "sim hardware 1";
constexpr char kSoftwareVersion[] = "delta-ct sim drive 1.0";

std::uint32_t read_chars(const char* s, std::size_t n, std::uint8_t* out, std::size_t cap, std::size_t& len) noexcept {
  len = n;
  if (n > cap) return co::kAbortOutOfMemory;
  std::memcpy(out, s, n);
  return 0;
}
}  // namespace

std::uint32_t SimDrive::sdo_read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t capacity,
                                 std::size_t& len) noexcept {
  const char* str = nullptr;
  if (p_.device_strings) {
    if (index == 0x1008) str = kDeviceName;
    if (index == 0x1009) str = kHardwareVersion;
    if (index == 0x100A) str = kSoftwareVersion;
  }
  if (str != nullptr) {
    if (sub != 0) return co::kAbortNoSubindex;
    return read_chars(str, std::strlen(str), out, capacity, len);
  }
  if (index == 0x2010) {
    if (sub != 0) return co::kAbortNoSubindex;
    return read_chars(od_.axis_name.data(), od_.axis_name_len, out, capacity, len);
  }
  std::uint32_t v = 0;
  std::uint8_t size = 0;
  if (const std::uint32_t ac = read_object(index, sub, v, size)) return ac;
  len = size;
  if (size > capacity) return co::kAbortOutOfMemory;
  for (std::size_t i = 0; i < size; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
  return 0;
}

std::uint32_t SimDrive::sdo_write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data, std::size_t len,
                                  bool len_known) noexcept {
  if (p_.device_strings && (index == 0x1008 || index == 0x1009 || index == 0x100A))
    return sub != 0 ? co::kAbortNoSubindex : co::kAbortReadOnly;
  if (index == 0x2010) {
    if (sub != 0) return co::kAbortNoSubindex;
    if (len > od_.axis_name.size()) return co::kAbortLengthHigh;
    std::memcpy(od_.axis_name.data(), data, len);
    od_.axis_name_len = static_cast<std::uint8_t>(len);
    return 0;
  }
  if (len > 4) return co::kAbortLengthHigh;
  std::uint32_t raw = 0;
  for (std::size_t i = 0; i < len; ++i) raw |= static_cast<std::uint32_t>(data[i]) << (8 * i);
  FrameSink& out = *sdo_out_;
  return write_object(index, sub, raw, len_known ? static_cast<std::uint8_t>(len) : 0, sdo_now_ns_, out);
}

std::uint32_t SimDrive::read_object(std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                                    std::uint8_t& size) noexcept {
  const int i = find_entry(index, sub);
  if (i < 0) return index_exists(index) ? co::kAbortNoSubindex : co::kAbortNoObject;
  refresh();
  const Entry& e = table().e[static_cast<std::size_t>(i)];
  value = load(od_, e);
  size = e.size;
  return 0;
}

std::uint32_t SimDrive::write_object(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                     std::uint8_t size, std::int64_t now_ns,
                                     FrameSink& out) noexcept {
  const int i = find_entry(index, sub);
  if (i < 0) return index_exists(index) ? co::kAbortNoSubindex : co::kAbortNoObject;
  const Entry& e = table().e[static_cast<std::size_t>(i)];
  if (e.access != Access::ReadWrite) return co::kAbortReadOnly;
  if (size != 0 && size != e.size) return co::kAbortLengthMismatch;
  value = mask(value, e.size);
  const std::int64_t num = as_number(e, value);
  if (num < e.min || num > e.max) return co::kAbortValueRange;
  if (const std::uint32_t ac = check_write(index, sub, value)) return ac;
  store(od_, e, value);
  after_write(index, sub, now_ns, out);
  return 0;
}

std::uint32_t SimDrive::check_write(std::uint16_t index, std::uint8_t sub,
                                    std::uint32_t value) const noexcept {
  // PDO communication parameters
  const bool rpdo_comm = index >= 0x1400 && index <= 0x1403;
  const bool tpdo_comm = index >= 0x1800 && index <= 0x1803;
  if (rpdo_comm || tpdo_comm) {
    const std::size_t n = index & 0x3u;
    const std::uint32_t cur = rpdo_comm ? od_.rpdo_cob[n] : od_.tpdo_cob[n];
    if (sub == 1) {
      if (value & 0x20000000u) return co::kAbortValueRange;  // 29-bit identifiers: not supported
      const std::uint32_t id = value & 0x7FF;
      if (pdo_valid(value)) {
        if (id == 0 || id == co::kSyncId || (value & 0x1FFFF800u) != 0) return co::kAbortValueRange;
        if (pdo_valid(cur) && (cur & 0x7FF) != id) return co::kAbortValueRange;
      }
      return 0;
    }
    if (sub == 2) {
      if (value <= 240 || value == 254 || value == 255) return 0;
      return co::kAbortValueRange;
    }
    if (sub == 3 && pdo_valid(cur)) return co::kAbortValueRange;  // inhibit: only while invalid
    return 0;
  }
  // PDO mapping parameters
  const bool rpdo_map = index >= 0x1600 && index <= 0x1603;
  const bool tpdo_map = index >= 0x1A00 && index <= 0x1A03;
  if (rpdo_map || tpdo_map) {
    const std::size_t n = index & 0x3u;
    const std::uint32_t cob = rpdo_map ? od_.rpdo_cob[n] : od_.tpdo_cob[n];
    const std::uint8_t count = rpdo_map ? od_.rpdo_map_count[n] : od_.tpdo_map_count[n];
    const auto& entries = rpdo_map ? od_.rpdo_map[n] : od_.tpdo_map[n];
    const std::uint8_t dir = rpdo_map ? kRxPdo : kTxPdo;
    if (pdo_valid(cob)) return co::kAbortUnsupportedAccess;
    if (sub == 0) {
      if (value > ObjectStore::kMapEntries) return co::kAbortMapLength;
      std::uint32_t bits = 0;
      for (std::size_t k = 0; k < value; ++k) {
        const int e = resolve_mapping(entries[k], dir);
        if (e < 0) return co::kAbortNoMap;
        bits += entries[k] & 0xFF;
      }
      if (bits > 64) return co::kAbortMapLength;
      return 0;
    }
    if (count != 0) return co::kAbortUnsupportedAccess;
    if (value != 0 && resolve_mapping(value, dir) < 0) return co::kAbortNoMap;
    return 0;
  }
  if (index == 0x1016 && sub >= 1) {
    const std::uint32_t node = (value >> 16) & 0xFF;
    if ((value & 0xFFFF) == 0 || node == 0) return 0;
    if (node > 127) return co::kAbortValueRange;
    for (std::size_t k = 0; k < ObjectStore::kHbConsumers; ++k) {
      if (k + 1 == sub) continue;
      const std::uint32_t o = od_.hb_consumer[k];
      if ((o & 0xFFFF) != 0 && ((o >> 16) & 0xFF) == node) return 0x06040043;  // parameter incompatibility
    }
    return 0;
  }
  if (index == c4::kModesOfOperation) {
    const auto mode = static_cast<std::int8_t>(static_cast<std::uint8_t>(value));
    if (mode == 0) return 0;
    if (mode < 1 || mode > 32 || (od_.supported_modes & c4::supported_bit(mode)) == 0)
      return co::kAbortValueRange;
    return 0;
  }
  if (index == 0x605A) {
    const auto o = static_cast<std::int16_t>(static_cast<std::uint16_t>(value));
    if (o == 3 || o == 4) return co::kAbortValueRange;  // current-limit and voltage-limit stops
    return 0;
  }
  if (index == 0x60C0) {
    CspInterpolation m{};
    return interpolation_of_submode(static_cast<std::int16_t>(static_cast<std::uint16_t>(value)), m)
               ? 0u
               : co::kAbortValueRange;
  }
  return 0;
}

void SimDrive::after_write(std::uint16_t index, std::uint8_t sub, std::int64_t now_ns,
                           FrameSink& out) noexcept {
  if (index == c4::kControlword) {
    on_controlword(out);
  } else if (index == c4::kModesOfOperation) {
    on_mode();
  } else if (index == 0x60C0) {
    // takes effect from the next substep; the previous knot is kept, so a switch to
    // linear or cubic interpolates from the last target on
    (void)interpolation_of_submode(od_.interpolation_submode, interp_);
  } else if (index == 0x1017) {
    next_hb_ns_ = now_ns + static_cast<std::int64_t>(od_.heartbeat_ms) * kMs;
  } else if (index == 0x1016 && sub >= 1) {
    hb_armed_[sub - 1u] = false;  // monitoring starts with the next heartbeat
  } else if (index >= 0x1400 && index <= 0x1BFF) {
    resolve_maps();
    if (index >= 0x1800 && index <= 0x1803) {
      const std::size_t n = index & 0x3u;
      tpdo_sync_count_[n] = 0;
      tpdo_sent_once_[n] = false;
      tpdo_next_event_ns_[n] = now_ns + static_cast<std::int64_t>(od_.tpdo_event[n]) * kMs;
    }
    if (index >= 0x1400 && index <= 0x1403) rpdo_pending_[index & 0x3u] = false;
  }
}

// ---- CiA 402 state machine --------------------------------------------------------

void SimDrive::on_controlword(FrameSink& out) noexcept {
  const std::uint16_t cw = od_.controlword;
  const bool reset_edge = (cw & 0x80) != 0 && (last_cw_ & 0x80) == 0;
  last_cw_ = cw;
  const bool shutdown = (cw & 0x87) == 0x06;
  const bool switch_on = (cw & 0x8F) == 0x07;
  const bool enable = (cw & 0x8F) == 0x0F;
  const bool disable_voltage = (cw & 0x82) == 0x00;
  const bool quick_stop = (cw & 0x86) == 0x02;
  switch (state_) {
    case State::Fault:
      if (reset_edge) {  // 15
        state_ = State::SwitchOnDisabled;
        od_.error_register = 0;
        od_.error_code = 0;
        emcy(0x0000, out);
      }
      break;
    case State::SwitchOnDisabled:
      if (shutdown) state_ = State::ReadyToSwitchOn;  // 2
      break;
    case State::ReadyToSwitchOn:
      if (disable_voltage || quick_stop) state_ = State::SwitchOnDisabled;  // 7
      else if (switch_on) state_ = State::SwitchedOn;                      // 3
      else if (enable && p_.enable_delay_s > 0.0) state_ = State::SwitchedOn;  // 3, 4 after the delay
      else if (enable) enter_operation();                                   // 3 + 4
      break;
    case State::SwitchedOn:
      if (disable_voltage || quick_stop) state_ = State::SwitchOnDisabled;  // 10
      else if (shutdown) state_ = State::ReadyToSwitchOn;                  // 6
      else if (enable && p_.enable_delay_s <= 0.0) enter_operation();      // 4
      break;
    case State::OperationEnabled:
      if (disable_voltage) state_ = State::SwitchOnDisabled;   // 9
      else if (quick_stop) enter_quick_stop();                 // 11
      else if (shutdown) state_ = State::ReadyToSwitchOn;      // 8
      else if (switch_on) state_ = State::SwitchedOn;          // 5
      break;
    case State::QuickStopActive:
      if (disable_voltage) {
        state_ = State::SwitchOnDisabled;  // 12
      } else if (enable && od_.quick_stop_option >= 5) {
        enter_operation();  // 16
      }
      break;
    default: break;
  }
  if (state_ != State::OperationEnabled && state_ != State::QuickStopActive) {
    integ_ = 0.0;
    t_motor_ = 0.0;
  }
  // A slow enable: transition 4 once enable operation has been commanded for
  // enable_delay_s of motion time (substep()); anything else on the way cancels it.
  const bool waiting = state_ == State::SwitchedOn && enable && p_.enable_delay_s > 0.0;
  if (waiting && !enable_pending_) enable_wait_s_ = 0.0;
  enable_pending_ = waiting;
}

void SimDrive::on_mode() noexcept {
  od_.mode_display = od_.mode;
  if (state_ == State::OperationEnabled) enter_operation();  // bumpless: re-anchor the loops
}

void SimDrive::enter_operation() noexcept {
  state_ = State::OperationEnabled;
  integ_ = 0.0;
  qs_done_ = false;
  // Unwrapped target consistent with the raw 0x607A relative to the actual position.
  const std::int64_t a = std::llround(pos_counts_);
  const std::int32_t raw = od_.target_position;
  const std::int64_t d = static_cast<std::int32_t>(static_cast<std::uint32_t>(raw) -
                                                   static_cast<std::uint32_t>(wrap32(a)));
  target_cur_ = target_prev_ = target_prev2_ = target_prev3_ = static_cast<double>(a + d);
  target_raw_ = raw;
  v_ff_ = v_ff_prev_ = static_cast<double>(od_.velocity_offset);
  tau_off_ = tau_off_prev_ = tau_off_prev2_ = offset_torque_Nm();
}

void SimDrive::enter_quick_stop() noexcept {
  if (od_.quick_stop_option == 0) {  // disable drive function at once
    state_ = State::SwitchOnDisabled;
    integ_ = 0.0;
    return;
  }
  state_ = State::QuickStopActive;
  qs_vel_ = vel_counts_s_;
  qs_pos_ = pos_counts_;
  qs_done_ = false;
}

void SimDrive::latch_setpoints() noexcept {
  const std::int32_t raw = od_.target_position;
  const auto d = static_cast<std::int32_t>(static_cast<std::uint32_t>(raw) -
                                           static_cast<std::uint32_t>(target_raw_));
  target_prev3_ = target_prev2_;
  target_prev2_ = target_prev_;
  target_prev_ = target_cur_;
  target_cur_ += static_cast<double>(d);
  target_raw_ = raw;
  v_ff_prev_ = v_ff_;
  v_ff_ = static_cast<double>(od_.velocity_offset);
  tau_off_prev2_ = tau_off_prev_;
  tau_off_prev_ = tau_off_;
  tau_off_ = offset_torque_Nm();
}

void SimDrive::raise_fault(std::uint16_t code, std::uint8_t reg_bits, FrameSink& out) noexcept {
  if (state_ == State::Fault || state_ == State::FaultReactionActive) return;
  // 13: fault reaction = disable the power stage at once; 14 follows immediately.
  state_ = State::FaultReactionActive;
  integ_ = 0.0;
  t_motor_ = 0.0;
  od_.error_code = code;
  od_.error_register = static_cast<std::uint8_t>(od_.error_register | reg_bits | 0x01);
  emcy(code, out);
  state_ = State::Fault;
}

void SimDrive::heartbeat_lost(FrameSink& out) noexcept {
  od_.error_code = 0x8130;
  od_.error_register = static_cast<std::uint8_t>(od_.error_register | 0x11);
  emcy(0x8130, out);
  if (state_ == State::OperationEnabled) {  // 0x6007 abort connection option code
    switch (od_.abort_connection) {
      case 1: raise_fault(0x8130, 0x11, out); break;
      case 2:
        state_ = State::SwitchOnDisabled;
        integ_ = 0.0;
        t_motor_ = 0.0;
        break;
      case 3: enter_quick_stop(); break;
      default: break;  // 0: no reaction, the drive stays enabled
    }
  }
  if (od_.error_behaviour == 0 && nmt_ == co::NmtState::Operational)
    nmt_ = co::NmtState::PreOperational;
  else if (od_.error_behaviour == 2)
    nmt_ = co::NmtState::Stopped;
}

// ---- timers -----------------------------------------------------------------------

void SimDrive::tick(std::int64_t now_ns, FrameSink& out) noexcept {
  if (nmt_ == co::NmtState::BootUp) return;
  const double since_start = static_cast<double>(now_ns - start_ns_) * 1e-9;
  const FaultInjection& fi = p_.faults;
  if (fi.stop_heartbeat_at_s >= 0.0 && since_start >= fi.stop_heartbeat_at_s) hb_stopped_ = true;
  if (fi.fault_at_s >= 0.0 && !fault_injected_ && since_start >= fi.fault_at_s) {
    fault_injected_ = true;
    raise_fault(fi.fault_code, register_bits(fi.fault_code), out);
  }
  // heartbeat producer
  if (od_.heartbeat_ms != 0 && !hb_stopped_ && now_ns >= next_hb_ns_) {
    out.emit(co::make_heartbeat(p_.node_id, nmt_));
    const std::int64_t period = static_cast<std::int64_t>(od_.heartbeat_ms) * kMs;
    next_hb_ns_ += period;
    if (next_hb_ns_ <= now_ns) next_hb_ns_ = now_ns + period;
  }
  // heartbeat consumer
  for (std::size_t k = 0; k < ObjectStore::kHbConsumers; ++k) {
    const std::int64_t ms = od_.hb_consumer[k] & 0xFFFF;
    if (ms != 0 && hb_armed_[k] && now_ns - hb_last_ns_[k] > ms * kMs) {
      hb_armed_[k] = false;
      heartbeat_lost(out);
    }
  }
  // SYNC loss
  if (p_.sync_timeout_periods > 0.0 && state_ == State::OperationEnabled && syncs_ > 0 &&
      static_cast<double>(now_ns - last_sync_ns_) * 1e-9 >
          p_.sync_timeout_periods * cycle_period_s()) {
    raise_fault(0x8700, 0x10, out);
  }
  // event-driven TPDOs: on a change of the mapped data and when the event timer runs out,
  // never sooner than the inhibit time after the last transmission
  if (nmt_ == co::NmtState::Operational) {
    bool fresh = false;
    for (std::size_t n = 0; n < ObjectStore::kPdos; ++n) {
      if (!pdo_valid(od_.tpdo_cob[n]) || od_.tpdo_type[n] < 254) continue;
      const std::int64_t inhibit = static_cast<std::int64_t>(od_.tpdo_inhibit[n]) * 100'000;
      if (tpdo_sent_once_[n] && now_ns - tpdo_last_tx_ns_[n] < inhibit) continue;
      const bool timer = od_.tpdo_event[n] != 0 && now_ns >= tpdo_next_event_ns_[n];
      if (!fresh) {
        refresh();
        fresh = true;
      }
      if (send_tpdo(n, out, !timer)) {
        tpdo_last_tx_ns_[n] = now_ns;
        tpdo_next_event_ns_[n] = now_ns + static_cast<std::int64_t>(od_.tpdo_event[n]) * kMs;
      }
    }
  }
}

// ---- motion -----------------------------------------------------------------------

void SimDrive::sense(JointState s) noexcept {
  const double k = static_cast<double>(p_.direction) * p_.gear_ratio * p_.counts_per_rev /
                   (2.0 * std::numbers::pi);
  pos_counts_ = static_cast<double>(p_.zero_offset_counts) + k * s.q;
  vel_counts_s_ = k * s.qd;
}

double SimDrive::velocity_loop(double v_cmd, double ff_Nm, double dt) noexcept {
  const double to_rad = 2.0 * std::numbers::pi / p_.counts_per_rev;
  const double e = (v_cmd - vel_counts_s_) * to_rad;  // [rad/s, motor]
  const double tmax = max_torque_Nm();
  const bool has_i = p_.ti_velocity > 0.0;
  double i_new = has_i ? integ_ + e * dt : 0.0;
  double t = p_.kv_velocity * (e + (has_i ? i_new / p_.ti_velocity : 0.0)) + ff_Nm;
  if (t > tmax || t < -tmax) {
    // anti-windup: do not integrate further into the limit
    if ((t > tmax && e > 0.0) || (t < -tmax && e < 0.0)) i_new = integ_;
    t = p_.kv_velocity * (e + (has_i ? i_new / p_.ti_velocity : 0.0)) + ff_Nm;
  }
  if (t > tmax) {
    t = tmax;
    limited_ = true;
  } else if (t < -tmax) {
    t = -tmax;
    limited_ = true;
  }
  integ_ = i_new;
  return t;
}

double SimDrive::csp_torque(double dt, FrameSink& out) noexcept {
  const double T = interpolation_period_s();
  const double ts = static_cast<double>(substeps_since_sync_) * dt;
  double d = target_cur_;
  double v_ff = v_ff_;                // velocity feed-forward [counts/s]
  double t_ff = offset_torque_Nm();   // torque feed-forward [N m, motor]
  switch (interp_) {
    case CspInterpolation::Hold: break;
    case CspInterpolation::Linear:
      d = linear(target_prev_, target_cur_, T, ts).position;
      break;
    case CspInterpolation::Extrapolate:
      d = target_cur_ + v_ff_ * std::min(ts, 2.0 * T);
      break;
    case CspInterpolation::Cubic: {
      // With 0x60B1 mapped its values are the knots' slopes; without, each knot's slope
      // comes from its neighbours, so the cubic runs a period later, towards the knot
      // before the one just latched (and the torque offset with it).
      const bool from_offsets = vel_offset_mapped_;
      const CspDemand c =
          from_offsets ? hermite(target_prev_, v_ff_prev_, target_cur_, v_ff_, T, ts)
                       : hermite(target_prev2_, (target_prev_ - target_prev3_) / (2.0 * T), target_prev_,
                                 (target_cur_ - target_prev2_) / (2.0 * T), T, ts);
      d = c.position;
      v_ff = c.velocity;  // the demand's own slope: the cascade follows the cubic without lag
      const double t0 = from_offsets ? tau_off_prev_ : tau_off_prev2_, t1 = from_offsets ? tau_off_ : tau_off_prev_;
      t_ff = t0 + (t1 - t0) * std::min(ts / T, 1.0);
      break;
    }
  }
  demand_counts_ = d;
  follow_err_ = d - pos_counts_;
  if (od_.following_error_window != 0xFFFFFFFFu &&
      std::fabs(follow_err_) > static_cast<double>(od_.following_error_window)) {
    raise_fault(0x8611, 0x20, out);
    return 0.0;
  }
  return velocity_loop(v_ff + p_.kp_position * follow_err_, t_ff, dt);
}

double SimDrive::quick_stop_torque(double dt) noexcept {
  if (!qs_done_) {
    const double a = static_cast<double>(od_.quick_stop_decel) * dt;
    qs_vel_ = qs_vel_ > 0.0 ? std::max(0.0, qs_vel_ - a) : std::min(0.0, qs_vel_ + a);
    qs_pos_ += qs_vel_ * dt;
    if (qs_vel_ == 0.0 && std::fabs(vel_counts_s_) < p_.standstill_velocity) {
      qs_done_ = true;
      if (od_.quick_stop_option <= 4) {  // 1, 2: then switch on disabled (12)
        state_ = State::SwitchOnDisabled;
        integ_ = 0.0;
        return 0.0;
      }
    }
  }
  demand_counts_ = qs_pos_;
  follow_err_ = qs_pos_ - pos_counts_;
  return velocity_loop(qs_vel_ + p_.kp_position * follow_err_, 0.0, dt);
}

bool SimDrive::brake_engaged() const noexcept {
  if (!p_.brake) return false;
  const bool powered = state_ == State::OperationEnabled || state_ == State::QuickStopActive;
  return !powered || powered_s_ < p_.brake_release_s;
}

double SimDrive::substep(double dt, FrameSink& out) noexcept {
  double t = 0.0;
  limited_ = false;
  if (enable_pending_) {
    enable_wait_s_ += dt;
    if (enable_wait_s_ >= p_.enable_delay_s - 1e-12) {
      enable_pending_ = false;
      enter_operation();  // 4
    }
  }
  const bool powered = state_ == State::OperationEnabled || state_ == State::QuickStopActive;
  powered_s_ = powered ? powered_s_ + dt : 0.0;
  if (state_ == State::OperationEnabled) {
    if (od_.mode_display == c4::kModeCsp) {
      t = csp_torque(dt, out);
    } else if (od_.mode_display == c4::kModeCst) {
      t = static_cast<double>(od_.target_torque) * static_cast<double>(od_.rated_torque) * 1e-6 +
          offset_torque_Nm();
      const double tmax = max_torque_Nm();
      if (t > tmax) { t = tmax; limited_ = true; }
      else if (t < -tmax) { t = -tmax; limited_ = true; }
      demand_counts_ = pos_counts_;
      follow_err_ = 0.0;
    }
  } else if (state_ == State::QuickStopActive) {
    t = quick_stop_torque(dt);
  } else {
    integ_ = 0.0;
    demand_counts_ = pos_counts_;
    follow_err_ = 0.0;
  }
  ++substeps_since_sync_;
  t_motor_ = t;
  return static_cast<double>(p_.direction) * p_.gear_ratio * t;
}

}  // namespace delta::sim::drives
