#include "delta/canopen/master.hpp"

#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <limits>

namespace delta::canopen {

namespace {

constexpr std::uint16_t kConsumerHeartbeat = 0x1016;
constexpr std::uint32_t kQuietTag = 0xFFFFFFFFu;             ///< SDO tag of quiesce's 0x1016 write
constexpr std::uint64_t kQuietDisableNs = 500'000'000ull;    ///< wait for the disable to show

bool maps(const std::array<PdoSlot, 4>& slots, std::uint16_t index) { return pdo_maps(slots, index); }

/// A setpoint (changes every cycle while streaming), not a command.
bool maps_setpoint(const PdoMapping& m) {
  for (std::size_t i = 0; i < m.count && i < kMaxPdoEntries; ++i) {
    switch (pdo_field(m.entries[i].index, m.entries[i].sub)) {
      case PdoField::TargetPosition:
      case PdoField::TargetVelocity:
      case PdoField::VelocityOffset:
      case PdoField::TorqueOffset:
      case PdoField::TargetTorque: return true;
      default: break;
    }
  }
  return false;
}

/// Frames per cycle of one PDO (see LoadCase).
double pdo_per_cycle(const PdoSlot& s, bool rx, LoadCase which, std::int64_t period_ns) {
  const std::uint8_t type = s.transmission_type;
  if (!is_event_driven(type)) return rx || type <= 1 ? 1.0 : 1.0 / type;
  const double cycle_s = static_cast<double>(period_ns) * 1e-9;
  const std::int64_t inhibit_ns = 100'000LL * s.inhibit_100us;
  // TPDO: the drive's inhibit time on its own clock; RPDO: the master's, in whole cycles.
  if (!rx) return inhibit_ns > 0 ? cycle_s / (static_cast<double>(inhibit_ns) * 1e-9) : 1.0;
  const std::int64_t cycles = period_ns > 0 ? (inhibit_ns + period_ns - 1) / period_ns : 1;
  const double worst = cycles > 1 ? 1.0 / static_cast<double>(cycles) : 1.0;
  if (which == LoadCase::WorstCase || maps_setpoint(s.map)) return worst;
  if (s.event_ms == 0) return 0.0;
  const double timer = cycle_s / (1e-3 * s.event_ms);
  return timer < worst ? timer : worst;
}

const char* mode_name(std::int8_t m) {
  switch (m) {
    case cia402::kModeCsp: return "CSP";
    case cia402::kModeCsv: return "CSV";
    case cia402::kModeCst: return "CST";
    default: return "?";
  }
}

std::uint64_t ns(std::int64_t v) { return v > 0 ? static_cast<std::uint64_t>(v) : 0; }

/// A string read by SDO into a NUL-terminated status field (what did not fit is dropped,
/// trailing NULs of a fixed-length field too).
template <std::size_t N>
void copy_string(std::array<char, N>& out, const SdoResult& r) {
  std::size_t n = r.length < r.data.size() ? r.length : r.data.size();
  if (n > N - 1) n = N - 1;
  while (n > 0 && r.data[n - 1] == 0) --n;
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<char>(r.data[i]);
  out[n] = '\0';
}

}  // namespace

DriveConfig default_drive_config(std::uint8_t node, std::int8_t mode, bool fd) {
  DriveConfig c;
  c.node_id = node;
  c.mode = mode;
  c.rpdo[0].enabled = true;
  c.rpdo[0].map = default_rpdo1(mode, fd);
  if (mode != cia402::kModeCst) {
    c.rpdo[1].enabled = true;
    c.rpdo[1].map = default_rpdo2(fd);
  }
  c.tpdo[0].enabled = true;
  c.tpdo[0].map = default_tpdo1(fd);
  c.tpdo[1].enabled = true;
  c.tpdo[1].map = default_tpdo2(fd);
  return c;
}

CycleTraffic cycle_traffic(const MasterConfig& c, LoadCase which) {
  CycleTraffic t;
  const double cycle_s = static_cast<double>(c.cycle_period_ns) * 1e-9;
  const bool brs = c.fd && c.bus.data_bps > c.bus.nominal_bps;
  t.add(CycleFrame{0, false, false, 1.0});  // SYNC
  std::size_t heartbeats = c.heartbeat_period_ms ? 1 : 0;
  double hb_frames = c.heartbeat_period_ms ? cycle_s / (1e-3 * c.heartbeat_period_ms) : 0.0;
  for (std::size_t i = 0; i < c.drive_count && i < kMaxDrives; ++i) {
    const DriveConfig& d = c.drives[i];
    for (const auto* slots : {&d.rpdo, &d.tpdo})
      for (const PdoSlot& s : *slots)
        if (s.enabled) {
          const std::uint8_t len = s.map.length();
          const double n = pdo_per_cycle(s, slots == &d.rpdo, which, c.cycle_period_ns);
          if (n > 0.0) t.add(CycleFrame{s.map.fd ? fd_padded_length(len) : len, s.map.fd, s.map.fd && brs, n});
        }
    if (d.producer_heartbeat_ms) {
      ++heartbeats;
      hb_frames += cycle_s / (1e-3 * d.producer_heartbeat_ms);
    }
  }
  if (heartbeats) t.add(CycleFrame{1, false, false, hb_frames});
  if (c.interpolator_frames)
    t.add(CycleFrame{c.fd ? fd_padded_length(c.interpolator_len) : c.interpolator_len, c.fd,
                     c.fd && brs, static_cast<double>(c.interpolator_frames)});
  return t;
}

BusLoad bus_load(const MasterConfig& c) {
  return compute_bus_load(cycle_traffic(c), c.bus, static_cast<double>(c.cycle_period_ns) * 1e-9);
}

BusLoad bus_load_streaming(const MasterConfig& c) {
  return compute_bus_load(cycle_traffic(c, LoadCase::Streaming), c.bus, static_cast<double>(c.cycle_period_ns) * 1e-9);
}

const char* boot_step_name(BootStep s) {
  switch (s) {
    case BootStep::Idle: return "idle";
    case BootStep::WaitBootUp: return "waiting for boot-up";
    case BootStep::Sdo: return "SDO configuration";
    case BootStep::Configured: return "configured, waiting for the other drives";
    case BootStep::WaitOperational: return "waiting for operational";
    case BootStep::Operational: return "operational";
    case BootStep::Failed: return "failed";
  }
  return "?";
}

int format_drive_error(std::uint8_t node, const DriveError& e, char* buf, std::size_t size) {
  switch (e.kind) {
    case DriveErrorKind::None: return std::snprintf(buf, size, "node %u: no error", node);
    case DriveErrorKind::NoBootUp:
      return std::snprintf(buf, size, "node %u: no boot-up message within the boot time-out", node);
    case DriveErrorKind::NotOperational:
      return std::snprintf(buf, size, "node %u: NMT start sent, no operational heartbeat within the boot time-out", node);
    case DriveErrorKind::SdoAbort:
    case DriveErrorKind::SdoTimeout:
    case DriveErrorKind::SdoProtocol: {
      SdoResult r;
      r.node = node;
      r.index = e.index;
      r.sub = e.sub;
      r.write = e.expected != 0;
      r.abort_code = e.code;
      r.status = e.kind == DriveErrorKind::SdoAbort     ? SdoStatus::Abort
                 : e.kind == DriveErrorKind::SdoTimeout ? SdoStatus::Timeout
                                                        : SdoStatus::Protocol;
      return format_sdo_result(r, buf, size);
    }
    case DriveErrorKind::IdentityMismatch:
      return std::snprintf(buf, size, "node %u: identity 0x%04X:%02X is 0x%08X, expected 0x%08X%s%s%s", node,
                           e.index, e.sub, e.code, e.expected, e.source != nullptr && e.source[0] != '\0' ? " (" : "",
                           e.source != nullptr ? e.source : "", e.source != nullptr && e.source[0] != '\0' ? ")" : "");
    case DriveErrorKind::DeviceTypeMismatch:
      return std::snprintf(buf, size,
                           "node %u: device type 0x1000 is 0x%08X: device profile %u, not CiA 402 (402 in the low 16 bits); nothing enabled",
                           node, e.code, static_cast<unsigned>(device_profile(e.code)));
    case DriveErrorKind::ModeUnsupported:
      return std::snprintf(buf, size,
                           "node %u: mode %d (%s) not supported (0x6502 supported modes = 0x%08X); nothing enabled",
                           node, static_cast<int>(e.expected), mode_name(static_cast<std::int8_t>(e.expected)),
                           e.code);
    case DriveErrorKind::RatedTorqueZero:
      return std::snprintf(buf, size, "node %u: rated torque 0x6076 reads 0: cannot scale torque", node);
    case DriveErrorKind::HeartbeatLost:
      return std::snprintf(buf, size, "node %u: heartbeat lost (no heartbeat for %u ms)", node, e.code);
    case DriveErrorKind::UnexpectedBootUp:
      return std::snprintf(buf, size, "node %u: unexpected boot-up: the drive restarted, booting it again", node);
    case DriveErrorKind::EnableTimeout:
      return std::snprintf(buf, size, "node %u: did not reach operation enabled in time (last state: %s)", node,
                           cia402::state_name(e.last_state));
    case DriveErrorKind::FaultResetFailed:
      return std::snprintf(buf, size, "node %u: fault reset did not clear the fault (last state: %s)", node,
                           cia402::state_name(e.last_state));
  }
  return 0;
}

bool Master::set_error(const char* fmt, ...) {
  std::va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(error_.data(), error_.size(), fmt, ap);
  va_end(ap);
  return false;
}

bool Master::configure(const MasterConfig& c) {
  configured_ = false;
  started_ = false;
  quiesce_ = false;
  boot_requested_ = !c.boot_on_request;
  error_[0] = '\0';
  if (c.drive_count == 0 || c.drive_count > kMaxDrives)
    return set_error("drive count %zu: expected 1..%zu", c.drive_count, kMaxDrives);
  if (!valid_node_id(c.node_id)) return set_error("master node id %u: expected 1..127", c.node_id);
  if (c.cycle_period_ns <= 0) return set_error("cycle period must be > 0");
  if (c.sdo_timeout_ns <= 0 || c.boot_timeout_ns <= 0) return set_error("SDO and boot time-outs must be > 0");
  if (c.bus.nominal_bps == 0) return set_error("nominal bit rate must be > 0");
  if (c.fd && c.bus.data_bps != 0 && c.bus.data_bps < c.bus.nominal_bps)
    return set_error("CAN FD data rate %u below the nominal rate %u", c.bus.data_bps, c.bus.nominal_bps);
  for (std::size_t i = 0; i < c.drive_count; ++i) {
    const DriveConfig& d = c.drives[i];
    const unsigned n = d.node_id;
    if (!valid_node_id(n)) return set_error("drive %zu: node id %u: expected 1..127", i, n);
    if (n == c.node_id) return set_error("drive %zu: node id %u is the master's own id", i, n);
    for (std::size_t j = 0; j < i; ++j)
      if (c.drives[j].node_id == n) return set_error("drive %zu: node id %u used twice", i, n);
    if (d.mode != cia402::kModeCsp && d.mode != cia402::kModeCsv && d.mode != cia402::kModeCst)
      return set_error("node %u: mode %d: expected 8 (CSP), 9 (CSV) or 10 (CST)", n, d.mode);
    const ScalingStatus ss = validate(d.scaling, false);
    if (ss != ScalingStatus::Ok) return set_error("node %u: scaling: %s", n, scaling_status_text(ss));
    for (int dir = 0; dir < 2; ++dir) {
      const auto& slots = dir == 0 ? d.rpdo : d.tpdo;
      for (std::size_t k = 0; k < 4; ++k) {
        if (!slots[k].enabled) continue;
        const PdoStatus ps = validate(slots[k].map);
        if (ps != PdoStatus::Ok)
          return set_error("node %u: %cPDO%zu: %s", n, dir == 0 ? 'R' : 'T', k + 1, pdo_status_text(ps));
        if (slots[k].map.fd && !c.fd)
          return set_error("node %u: %cPDO%zu is CAN FD on a classic bus", n, dir == 0 ? 'R' : 'T', k + 1);
        if (slots[k].map.count == 0)
          return set_error("node %u: %cPDO%zu enabled with no entries", n, dir == 0 ? 'R' : 'T', k + 1);
        const std::uint8_t type = slots[k].transmission_type;
        if (!is_synchronous(type) && !is_event_driven(type))
          return set_error("node %u: %cPDO%zu transmission type %u: expected 0..240, 254 or 255", n,
                           dir == 0 ? 'R' : 'T', k + 1, type);
        if (dir == 1 && is_event_driven(type) && slots[k].inhibit_100us == 0)
          return set_error("node %u: TPDO%zu is event-driven without an inhibit time: its bus load has no bound", n,
                           k + 1);
      }
    }
    if (!maps(d.rpdo, cia402::kControlword)) return set_error("node %u: no RPDO maps the controlword 0x6040", n);
    if (!maps(d.tpdo, cia402::kStatusword)) return set_error("node %u: no TPDO maps the statusword 0x6041", n);
    if (d.mode == cia402::kModeCsp && !maps(d.rpdo, cia402::kTargetPosition))
      return set_error("node %u: CSP needs 0x607A target position in an RPDO", n);
    if (d.mode == cia402::kModeCst && !maps(d.rpdo, cia402::kTargetTorque))
      return set_error("node %u: CST needs 0x6071 target torque in an RPDO", n);
    if (d.mode == cia402::kModeCsv && !maps(d.rpdo, 0x60FF))
      return set_error("node %u: CSV needs 0x60FF target velocity in an RPDO", n);
    if (!maps(d.tpdo, cia402::kPositionActual))
      return set_error("node %u: no TPDO maps 0x6064 position actual", n);
    if (d.extra_write_count > kMaxExtraSdoWrites)
      return set_error("node %u: %zu extra SDO writes, at most %zu", n, d.extra_write_count, kMaxExtraSdoWrites);
  }
  load_ = bus_load(c);
  streaming_load_ = bus_load_streaming(c);
  char msg[200];
  if (!check_bus_load(load_, c.bus_load_ceiling, msg, sizeof msg)) return set_error("%s", msg);

  cfg_ = c;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    Drive& d = d_[i];
    d = Drive{};
    d.cfg = cfg_.drives[i];
    d.scaler.set(d.cfg.scaling);
    d.sdo.reset(d.cfg.node_id, cfg_.sdo_timeout_ns);
    d.driver.set_enable_timeout(cfg_.enable_timeout_ns);
    d.driver.set_fault_reset_timeout(cfg_.fault_reset_timeout_ns);
    d.st.node = d.cfg.node_id;
    d.st.rated_torque_mNm = d.cfg.scaling.rated_torque_mNm;
    d.pv.mode = d.cfg.mode;
    PdoDir bad_dir = PdoDir::Rx;
    unsigned bad_num = 0;
    const PdoStatus ps = compile_pdo_plan(d.cfg.pdo_layout(), d.cfg.node_id, d.plan, &bad_dir, &bad_num);
    if (ps != PdoStatus::Ok)
      return set_error("node %u: %cPDO%u: %s", d.cfg.node_id, bad_dir == PdoDir::Rx ? 'R' : 'T', bad_num,
                       pdo_status_text(ps));
    const auto period = static_cast<std::uint64_t>(cfg_.cycle_period_ns);
    for (std::size_t k = 0; k < d.plan.rx_count; ++k)
      d.inhibit_cycles[k] = (d.plan.rx[k].inhibit_ns + period - 1) / period;
    if (!build_boot_plan(d.cfg, cfg_.node_id, cfg_.cycle_period_ns, d.boot))
      return set_error("node %u: boot sequence exceeds %zu SDO transfers", d.cfg.node_id, kMaxBootOps);
  }
  nmt_n_ = 0;
  sync_pending_ = false;
  sync_count_ = sync_overruns_ = foreign_sync_ = frames_ignored_ = 0;
  configured_ = true;
  return true;
}

void Master::fail(Drive& d, const DriveError& e) {
  d.st.error = e;
  ++d.st.error_count;
  if (d.st.boot != BootStep::Operational) d.st.boot = BootStep::Failed;
}

void Master::restart_boot(Drive& d, bool send_reset) {
  d.sdo.clear();
  d.op_next = 0;
  d.op_in_flight = false;
  d.booted = !send_reset;
  d.st.heartbeat_monitored = false;
  d.driver.disable();
  d.st.boot = BootStep::Idle;
  // A drive booting again is in none of the states its last statusword showed (a restarted
  // drive is switch-on disabled at best, and sends no TPDO until operational): its state is
  // unknown, so that the supervisor sees it out of operation enabled at once.
  d.pv.statusword = 0;
  d.st.statusword = 0;
  d.st.state = cia402::decode_state(0);
  d.events = {};
  d.pos_count = 0;
}

void Master::nmt(NmtCommand cmd, std::uint8_t node) {
  if (nmt_n_ < nmt_q_.size()) nmt_q_[nmt_n_++] = make_nmt(cmd, node);
}

void Master::on_frame(const CanFrame& f, std::uint64_t now) {
  if (!configured_) return;
  if (f.flags & (CanFrame::kErr | CanFrame::kExt | CanFrame::kRtr)) {
    ++frames_ignored_;
    return;
  }
  if (f.id == kSyncId) {
    if (f.len > 1 || f.fd()) {
      ++frames_ignored_;
    } else if (cfg_.sync_producer) {
      ++foreign_sync_;
    } else {
      sync_pending_ = true;
    }
    return;
  }
  const std::uint32_t fn = f.id & 0x780;
  const auto node = static_cast<std::uint8_t>(f.id & 0x7F);
  Drive* d = nullptr;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i)
    if (d_[i].cfg.node_id == node) d = &d_[i];
  if (!d) {
    ++frames_ignored_;
    return;
  }
  DriveStatus& st = d->st;
  switch (fn) {
    case kHeartbeatBase: {
      const auto hb = parse_heartbeat(f);
      if (!hb) {
        ++frames_ignored_;
        return;
      }
      st.heartbeat_seen = true;
      st.last_heartbeat_ns =
          cfg_.rx_timestamps && f.timestamp_ns != 0 && f.timestamp_ns < now ? f.timestamp_ns : now;
      st.nmt_known = true;
      st.nmt = hb->state;
      if (hb->state == NmtState::BootUp) {
        if (st.boot == BootStep::WaitBootUp) {
          d->booted = true;
        } else if (st.boot == BootStep::Sdo || st.boot == BootStep::WaitOperational ||
                   st.boot == BootStep::Operational) {
          DriveError e;
          e.kind = DriveErrorKind::UnexpectedBootUp;
          e.time_ns = now;
          st.error = e;
          ++st.error_count;
          restart_boot(*d, false);
        }
      } else if (st.boot == BootStep::WaitBootUp && !d->cfg.reset_communication) {
        d->booted = true;
      }
      return;
    }
    case kEmcyBase: {
      const auto m = parse_emcy(f);
      if (!m) {
        ++frames_ignored_;
        return;
      }
      st.has_emcy = true;
      st.last_emcy = *m;
      st.emcy_time_ns = now;
      ++st.emcy_count;
      return;
    }
    case kSdoTxBase:
      d->sdo.on_frame(f, now);
      return;
    default: break;
  }
  for (std::size_t k = 0; k < d->plan.tx_count; ++k) {
    const PlannedPdo& p = d->plan.tx[k];
    if (f.id != p.cob_id) continue;
    if (st.boot != BootStep::Operational) {
      ++frames_ignored_;
      return;
    }
    if (!decode_planned(p, f, d->pv)) {
      ++st.tpdo_errors;
      return;
    }
    ++st.tpdo_received;
    d->tpdo_sync = sync_count_;
    st.statusword = d->pv.statusword;
    st.state = cia402::decode_state(d->pv.statusword);
    if ((p.fields & field_bit(PdoField::PositionActual)) != 0) {
      // The history for the velocity estimate: one sample per SYNC (a repeat replaces it).
      if (d->pos_count > 0 && d->pos_sync[2] == sync_count_) {
        d->pos[2] = d->pv.position_actual;
      } else {
        d->pos = {d->pos[1], d->pos[2], d->pv.position_actual};
        d->pos_sync = {d->pos_sync[1], d->pos_sync[2], sync_count_};
        if (d->pos_count < 3) ++d->pos_count;
      }
    }
    return;
  }
  ++frames_ignored_;
}

void Master::handle_result(Drive& d, const SdoResult& r, std::uint64_t now) {
  if (!d.op_in_flight || r.tag != d.op_next || d.op_next >= d.boot.count) return;  // not a boot transfer
  const BootOp& op = d.boot.ops[d.op_next];
  d.op_in_flight = false;
  if (r.status != SdoStatus::Ok) {
    if (op.optional && r.status == SdoStatus::Abort) {
      ++d.op_next;
      return;
    }
    DriveError e;
    e.kind = r.status == SdoStatus::Abort     ? DriveErrorKind::SdoAbort
             : r.status == SdoStatus::Timeout ? DriveErrorKind::SdoTimeout
                                              : DriveErrorKind::SdoProtocol;
    e.index = r.index;
    e.sub = r.sub;
    e.code = r.abort_code;
    e.expected = r.write ? 1 : 0;
    e.time_ns = now;
    fail(d, e);
    return;
  }
  auto check_id = [&](std::uint32_t expected) {
    if (expected != 0 && r.value != expected) {
      DriveError e;
      e.kind = DriveErrorKind::IdentityMismatch;
      e.index = r.index;
      e.sub = r.sub;
      e.code = r.value;
      e.expected = expected;
      e.time_ns = now;
      e.source = d.cfg.expected_source.data();
      fail(d, e);
      return false;
    }
    return true;
  };
  switch (op.action) {
    case BootAction::IdVendor:
      d.st.identity.vendor = r.value;
      if (!check_id(d.cfg.expected.vendor)) return;
      break;
    case BootAction::IdProduct:
      d.st.identity.product = r.value;
      if (!check_id(d.cfg.expected.product)) return;
      break;
    case BootAction::IdRevision: d.st.identity.revision = r.value; break;
    case BootAction::IdSerial: d.st.identity.serial = r.value; break;
    case BootAction::DeviceType:
      d.st.device_type = r.value;
      if (device_profile(r.value) != kProfileCia402) {
        DriveError e;
        e.kind = DriveErrorKind::DeviceTypeMismatch;
        e.index = r.index;
        e.code = r.value;
        e.expected = kProfileCia402;
        e.time_ns = now;
        fail(d, e);
        return;
      }
      break;
    case BootAction::DeviceName: copy_string(d.st.device_name, r); break;
    case BootAction::HardwareVersion: copy_string(d.st.hardware_version, r); break;
    case BootAction::SoftwareVersion: copy_string(d.st.software_version, r); break;
    case BootAction::MaxTorque: break;
    case BootAction::Modes:
      d.st.supported_modes = r.value;
      if ((r.value & cia402::supported_bit(d.cfg.mode)) == 0) {
        DriveError e;
        e.kind = DriveErrorKind::ModeUnsupported;
        e.index = r.index;
        e.code = r.value;
        e.expected = static_cast<std::uint32_t>(d.cfg.mode);
        e.time_ns = now;
        fail(d, e);
        return;
      }
      break;
    case BootAction::RatedTorque:
      if (r.value == 0) {
        DriveError e;
        e.kind = DriveErrorKind::RatedTorqueZero;
        e.index = r.index;
        e.time_ns = now;
        fail(d, e);
        return;
      }
      d.cfg.scaling.rated_torque_mNm = static_cast<double>(r.value);
      d.scaler.set(d.cfg.scaling);
      d.st.rated_torque_mNm = d.cfg.scaling.rated_torque_mNm;
      break;
    case BootAction::ArmHeartbeat:
      if (d.cfg.producer_heartbeat_ms) {
        d.st.heartbeat_monitored = true;
        d.st.heartbeat_lost = false;
        d.st.last_heartbeat_ns = now;  // grace: the first heartbeat is one period away
      }
      break;
    case BootAction::None: break;
  }
  ++d.op_next;
}

void Master::boot_poll(Drive& d, std::uint64_t now, FrameSink& out) {
  DriveStatus& st = d.st;
  switch (st.boot) {
    case BootStep::Idle:
      if (d.cfg.reset_communication && !d.booted) {
        out.push(make_nmt(NmtCommand::ResetCommunication, d.cfg.node_id));
      }
      st.boot = BootStep::WaitBootUp;
      d.deadline_ns = now + ns(cfg_.boot_timeout_ns);
      [[fallthrough]];
    case BootStep::WaitBootUp:
      if (d.booted) {
        if (!d.cfg.reset_communication && st.nmt_known && st.nmt != NmtState::PreOperational &&
            st.nmt != NmtState::BootUp)
          out.push(make_nmt(NmtCommand::PreOperational, d.cfg.node_id));
        st.boot = BootStep::Sdo;
        d.op_next = 0;
        d.op_in_flight = false;
      } else if (now >= d.deadline_ns) {
        DriveError e;
        e.kind = DriveErrorKind::NoBootUp;
        e.time_ns = now;
        fail(d, e);
        return;
      } else {
        return;
      }
      [[fallthrough]];
    case BootStep::Sdo:
      while (auto r = d.sdo.take_result()) {
        handle_result(d, *r, now);
        if (st.boot != BootStep::Sdo) return;
      }
      if (!d.op_in_flight) {
        if (d.op_next < d.boot.count) {
          SdoRequest req = d.boot.ops[d.op_next].req;
          if (d.boot.ops[d.op_next].action == BootAction::MaxTorque)  // from the rated torque known now
            req.value = max_torque_permille(d.cfg.max_torque_Nm, d.cfg.scaling);
          if (d.sdo.submit(req)) d.op_in_flight = true;
        } else {
          st.boot = BootStep::Configured;  // NMT start with the others: start_configured()
        }
      }
      return;
    case BootStep::WaitOperational:
      if (d.cfg.producer_heartbeat_ms == 0 || (st.nmt_known && st.nmt == NmtState::Operational)) {
        st.boot = BootStep::Operational;
      } else if (now >= d.deadline_ns) {
        DriveError e;
        e.kind = DriveErrorKind::NotOperational;
        e.time_ns = now;
        fail(d, e);
      }
      return;
    case BootStep::Configured:
    case BootStep::Operational:
    case BootStep::Failed:
      return;  // results of transfers the caller submits with sdo(i) are taken there
  }
}

void Master::start_configured(std::uint64_t now, FrameSink& out) {
  bool any = false;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    const BootStep b = d_[i].st.boot;
    if (b == BootStep::Configured) any = true;
    else if (b != BootStep::WaitOperational && b != BootStep::Operational) return;  // not all configured
  }
  if (!any) return;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    Drive& d = d_[i];
    if (d.st.boot != BootStep::Configured) continue;
    out.push(make_nmt(NmtCommand::Start, d.cfg.node_id));
    d.st.boot = BootStep::WaitOperational;
    d.deadline_ns = now + ns(cfg_.boot_timeout_ns);
  }
}

void Master::begin_boot(std::uint64_t now_ns) {
  (void)now_ns;
  if (quiesce_) return;
  boot_requested_ = true;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    Drive& d = d_[i];
    if (d.st.boot != BootStep::Failed) continue;
    d.sdo.clear();
    d.op_next = 0;
    d.op_in_flight = false;
    d.booted = false;
    d.st.boot = BootStep::Idle;  // boots again from the start (NMT reset communication)
  }
}

void Master::abandon_boot() {
  if (cfg_.boot_on_request) boot_requested_ = false;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    Drive& d = d_[i];
    switch (d.st.boot) {
      case BootStep::WaitOperational: nmt(NmtCommand::PreOperational, d.cfg.node_id); [[fallthrough]];
      case BootStep::WaitBootUp:
      case BootStep::Sdo:
      case BootStep::Configured:
        d.sdo.clear();
        d.op_next = 0;
        d.op_in_flight = false;
        d.booted = false;
        d.st.boot = BootStep::Idle;
        break;
      case BootStep::Idle:
      case BootStep::Operational:
      case BootStep::Failed: break;
    }
  }
}

bool Master::boot_failed() const {
  for (std::size_t i = 0; i < cfg_.drive_count; ++i)
    if (d_[i].st.boot == BootStep::Failed) return true;
  return false;
}

void Master::quiesce(std::uint64_t now_ns) {
  if (!configured_ || quiesce_) return;
  quiesce_ = true;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    Drive& d = d_[i];
    QuietReport& q = d.st.quiet;
    q = QuietReport{};
    q.heard = d.st.heartbeat_seen;
    d.sdo.clear();  // a boot transfer under way is dropped
    d.op_in_flight = false;
    q.enabled_here = d.enabled_here && d.st.boot == BootStep::Operational;
    if (q.enabled_here) {
      d.driver.disable();
      q.step = QuietStep::Disabling;
      d.quiet_deadline_ns = now_ns + kQuietDisableNs;
    } else {
      q.step = QuietStep::Disarm;  // never enabled by this master: nothing to disable
    }
  }
}

bool Master::quiesce_done() const {
  if (!quiesce_) return false;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i)
    if (d_[i].st.quiet.step != QuietStep::Done) return false;
  return true;
}

void Master::quiet_poll(Drive& d, std::uint64_t now, FrameSink& out) {
  QuietReport& q = d.st.quiet;
  switch (q.step) {
    case QuietStep::None:
    case QuietStep::Done: return;
    case QuietStep::Disabling: {
      const cia402::State s = d.st.state;
      const bool off = s == cia402::State::SwitchOnDisabled || s == cia402::State::ReadyToSwitchOn ||
                       s == cia402::State::NotReadyToSwitchOn || s == cia402::State::Fault;
      if (off) {
        q.disabled = true;
      } else if (now < d.quiet_deadline_ns) {
        // Half-way, a drive still holding (quick stop active with 0x605A 5..7, or not
        // answering the shutdown) gets disable voltage.
        if (now + kQuietDisableNs / 2 >= d.quiet_deadline_ns) d.driver.power_off();
        return;
      }
      q.step = QuietStep::Disarm;
      [[fallthrough]];
    }
    case QuietStep::Disarm:
      if (!q.heard) {  // nothing on the bus to talk to: leave it alone
        q.step = QuietStep::Done;
        return;
      }
      if (d.cfg.consumer_heartbeat_ms == 0) {
        q.consumer_off = true;
      } else if (!d.op_in_flight) {
        if (d.sdo.submit(SdoRequest{kConsumerHeartbeat, 1, true, 0, 4, kQuietTag})) d.op_in_flight = true;
        return;
      } else {
        bool answered = false;
        while (auto r = d.sdo.take_result()) {
          if (r->tag != kQuietTag) continue;
          answered = true;
          q.consumer_off = r->status == SdoStatus::Ok;
        }
        if (!answered) return;
        d.op_in_flight = false;
      }
      out.push(make_nmt(NmtCommand::PreOperational, d.cfg.node_id));
      q.preoperational = true;
      q.step = QuietStep::Done;
      return;
  }
}

bool Master::enable(std::size_t i, std::uint64_t now_ns) {
  if (quiesce_ || i >= cfg_.drive_count || d_[i].st.boot != BootStep::Operational || d_[i].st.heartbeat_lost)
    return false;
  d_[i].enabled_here = true;
  d_[i].driver.enable(now_ns);
  d_[i].st.enable_timed_out = false;
  d_[i].st.dropped_out = false;
  return true;
}

void Master::disable(std::size_t i) {
  if (i < cfg_.drive_count && !quiesce_) d_[i].driver.disable();
}

void Master::quick_stop(std::size_t i) {
  if (i < cfg_.drive_count && !quiesce_) d_[i].driver.quick_stop();
}

void Master::fault_reset(std::size_t i, std::uint64_t now_ns) {
  if (i < cfg_.drive_count && !quiesce_) d_[i].driver.fault_reset(now_ns);
}

bool Master::enable_all(std::uint64_t now_ns) {
  bool ok = true;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) ok = enable(i, now_ns) && ok;
  return ok;
}

void Master::quick_stop_all() {
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) quick_stop(i);
}

bool Master::all_operational() const {
  if (!configured_) return false;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i)
    if (d_[i].st.boot != BootStep::Operational) return false;
  return true;
}

bool Master::all_enabled() const {
  if (!configured_) return false;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i)
    if (d_[i].st.state != cia402::State::OperationEnabled) return false;
  return true;
}

std::int64_t Master::heartbeat_age_ns(std::size_t i, std::uint64_t now_ns) const {
  if (i >= cfg_.drive_count || !d_[i].st.heartbeat_seen) return -1;
  return static_cast<std::int64_t>(now_ns - d_[i].st.last_heartbeat_ns);
}

bool Master::set_setpoint(std::size_t i, const JointSetpoint& sp) {
  if (i >= cfg_.drive_count) return false;
  Drive& d = d_[i];
  const Scaler& s = d.scaler;
  bool sat = false;
  switch (d.cfg.mode) {
    case cia402::kModeCst: {
      const auto t = s.torque_to_permille(sp.tau_Nm);
      d.pv.target_torque = t.value;
      sat = t.saturated;
      break;
    }
    case cia402::kModeCsv: {
      const auto v = s.velocity_to_device(sp.qd_rad_s);
      const auto t = s.torque_offset_to_permille(sp.tau_Nm);
      d.pv.target_velocity = v.value;
      d.pv.torque_offset = t.value;
      sat = v.saturated || t.saturated;
      break;
    }
    default: {
      const auto p = s.position_to_counts(sp.q_rad);
      const auto v = s.velocity_to_device(sp.qd_rad_s);
      const auto t = s.torque_offset_to_permille(sp.tau_Nm);
      d.pv.target_position = p.value;
      d.pv.velocity_offset = v.value;
      d.pv.torque_offset = t.value;
      sat = p.saturated || v.saturated || t.saturated;
      break;
    }
  }
  if (sat) ++d.st.saturations;
  return !sat;
}

JointFeedback Master::feedback(std::size_t i) const {
  JointFeedback fb;
  if (i >= cfg_.drive_count) return fb;
  const Drive& d = d_[i];
  fb.q_rad = d.scaler.counts_to_position(d.pv.position_actual);
  if (d.plan.receives(PdoField::VelocityActual)) {
    fb.qd_rad_s = d.scaler.device_to_velocity(d.pv.velocity_actual);
  } else {
    fb.qd_rad_s = estimated_velocity(d);
    fb.velocity_estimated = true;
  }
  fb.tau_Nm = d.plan.receives(PdoField::TorqueActual) ? d.scaler.permille_to_torque(d.pv.torque_actual)
                                                      : std::numeric_limits<double>::quiet_NaN();
  fb.statusword = d.pv.statusword;
  fb.state = cia402::decode_state(d.pv.statusword);
  fb.sync_count = d.tpdo_sync;
  fb.fresh = d.st.tpdo_received > 0 && d.tpdo_sync == sync_count_;
  return fb;
}

double Master::estimated_velocity(const Drive& d) const {
  if (d.pos_count < 2 || cfg_.cycle_period_ns <= 0) return 0.0;
  const double T = static_cast<double>(cfg_.cycle_period_ns) * 1e-9;
  // Differences modulo 2^32: the counts may wrap.
  auto diff = [](std::int32_t b, std::int32_t a) {
    return static_cast<double>(static_cast<std::int32_t>(static_cast<std::uint32_t>(b) - static_cast<std::uint32_t>(a)));
  };
  const std::uint64_t gap = d.pos_sync[2] - d.pos_sync[1];
  if (gap == 0) return 0.0;
  double counts_per_s = 0.0;
  if (d.pos_count >= 3 && gap == 1 && d.pos_sync[1] - d.pos_sync[0] == 1)
    counts_per_s = (3.0 * diff(d.pos[2], d.pos[1]) - diff(d.pos[1], d.pos[0])) / (2.0 * T);
  else
    counts_per_s = diff(d.pos[2], d.pos[1]) / (static_cast<double>(gap) * T);
  return d.scaler.counts_rate_to_velocity(counts_per_s);
}

void Master::emit_event_pdo(Drive& d, std::size_t k, const ProcessValues& pv, std::uint64_t now, FrameSink& out) {
  const PlannedPdo& p = d.plan.rx[k];
  Drive::EventState& e = d.events[k];
  CanFrame f;
  encode_planned(p, pv, f);
  const bool changed = !e.sent || e.len != f.len || std::memcmp(e.data.data(), f.data.data(), f.len) != 0;
  const bool timer = e.sent && p.event_ns != 0 && now - e.last_ns >= p.event_ns;
  if (!changed && !timer) return;
  // The inhibit time counts in cycles (rounded up), the unit of the budget, and in time:
  // a change inside it goes out in the first cycle after both have passed. The time
  // matters where cycles come faster than the bus's SYNCs: a SYNC consumer that fell
  // behind serves queued SYNCs back to back, and two frames those cycles apart would
  // leave within one period of the bus.
  if (e.sent && (sync_count_ - e.last_sync < d.inhibit_cycles[k] || now - e.last_ns < p.inhibit_ns)) return;
  if (!out.push(f)) return;
  e.sent = true;
  e.last_ns = now;
  e.last_sync = sync_count_;
  e.len = f.len;
  std::memcpy(e.data.data(), f.data.data(), f.len);
}

void Master::emit_cycle(std::uint64_t now, FrameSink& out) {
  if (cfg_.sync_producer) out.push(make_sync());
  ++sync_count_;
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    Drive& d = d_[i];
    if (d.st.boot != BootStep::Operational || d.st.quiet.step == QuietStep::Done) continue;
    d.pv.controlword = d.driver.update(d.pv.statusword, now);
    d.st.controlword = d.pv.controlword;
    if (d.driver.timed_out() && !d.st.enable_timed_out) {
      d.st.enable_timed_out = true;
      DriveError e;
      e.kind = DriveErrorKind::EnableTimeout;
      e.last_state = d.driver.last_state();
      e.time_ns = now;
      fail(d, e);
    }
    if (d.driver.fault_reset_failed() && d.st.error.kind != DriveErrorKind::FaultResetFailed) {
      DriveError e;
      e.kind = DriveErrorKind::FaultResetFailed;
      e.last_state = d.driver.last_state();
      e.time_ns = now;
      fail(d, e);
    }
    d.st.dropped_out = d.driver.dropped_out();
    ProcessValues pv = d.pv;
    if (d.driver.state() != cia402::State::OperationEnabled || d.driver.request() != cia402::Request::Enabled) {
      // Not (yet) driving: hold the actual position, no velocity. The torque (CST) and the
      // torque offset (CSP) go with the controlword that enables operation (transition 4,
      // or 3 + 4), so the drive has them from the instant it enables: the node's hold
      // torque against gravity, not nothing for the cycle before it sees the drive enabled.
      const bool enabling =
          d.driver.request() == cia402::Request::Enabled && (d.pv.controlword & 0x008F) == cia402::kCwEnableOperation;
      pv.target_position = d.pv.position_actual;
      pv.velocity_offset = 0;
      pv.target_velocity = 0;
      if (!enabling) {
        pv.torque_offset = 0;
        pv.target_torque = 0;
      }
    }
    // Event-driven RPDOs before the synchronous ones: a cycle's frames then end with the
    // frames every cycle has, and whoever waits for those (a lock-step SYNC clock, a drive
    // that acts on its last RPDO) has seen the event frame of the same cycle too.
    for (std::size_t k = 0; k < d.plan.rx_count; ++k)
      if (d.plan.rx[k].event) emit_event_pdo(d, k, pv, now, out);
    for (std::size_t k = 0; k < d.plan.rx_count; ++k) {
      if (d.plan.rx[k].event) continue;
      CanFrame f;
      encode_planned(d.plan.rx[k], pv, f);
      out.push(f);
    }
  }
}

PollResult Master::poll(std::uint64_t now, FrameSink& out) {
  PollResult res;
  if (!configured_) return res;
  if (!started_) {
    started_ = true;
    next_sync_ns_ = now;
    next_hb_ns_ = now;
  }
  // 1. the cycle: SYNC and RPDOs first, so their timing does not depend on housekeeping.
  bool cycle = false;
  if (cfg_.sync_producer) {
    if (now >= next_sync_ns_) {
      cycle = true;
      next_sync_ns_ += ns(cfg_.cycle_period_ns);
      if (next_sync_ns_ <= now) {  // late by a whole period or more: skip, count
        ++sync_overruns_;
        next_sync_ns_ = now + ns(cfg_.cycle_period_ns);
      }
    }
  } else if (sync_pending_) {
    cycle = true;
    sync_pending_ = false;
  }
  if (cycle) emit_cycle(now, out);
  res.cycle = cycle;
  res.sync_count = sync_count_;

  // 2. NMT commands queued by the caller.
  for (std::size_t i = 0; i < nmt_n_; ++i) out.push(nmt_q_[i]);
  nmt_n_ = 0;

  // 3. master heartbeat.
  if (cfg_.heartbeat_period_ms && now >= next_hb_ns_) {
    out.push(make_heartbeat(cfg_.node_id, NmtState::Operational));
    next_hb_ns_ += 1'000'000ull * cfg_.heartbeat_period_ms;
    if (next_hb_ns_ <= now) next_hb_ns_ = now + 1'000'000ull * cfg_.heartbeat_period_ms;
  }

  // 4. per drive: boot (or quiesce), SDO, heartbeat consumer; then the NMT start of the
  // drives configured, once all are.
  for (std::size_t i = 0; i < cfg_.drive_count; ++i) {
    Drive& d = d_[i];
    if (quiesce_)
      quiet_poll(d, now, out);
    else if (boot_requested_)
      boot_poll(d, now, out);
    if (auto f = d.sdo.poll(now)) out.push(*f);
    DriveStatus& st = d.st;
    if (st.heartbeat_monitored && !st.heartbeat_lost) {
      const std::uint64_t timeout =
          d.cfg.heartbeat_timeout_ns > 0 ? ns(d.cfg.heartbeat_timeout_ns) : 2'000'000ull * d.cfg.producer_heartbeat_ms;
      if (now - st.last_heartbeat_ns > timeout) {
        st.heartbeat_lost = true;
        d.driver.disable();
        DriveError e;
        e.kind = DriveErrorKind::HeartbeatLost;
        e.code = static_cast<std::uint32_t>((now - st.last_heartbeat_ns) / 1'000'000);
        e.time_ns = now;
        fail(d, e);
      }
    }
  }
  if (boot_requested_ && !quiesce_) start_configured(now, out);
  return res;
}

}  // namespace delta::canopen
