// delta-capture: decoding and checks of a candump log (see capture.hpp).
#include "capture.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <istream>
#include <limits>
#include <numbers>
#include <ostream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace delta::capture {

namespace {

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool fail(std::string* why, const char* what) {
  if (why != nullptr) *why = what;
  return false;
}

std::string hex(std::uint32_t v, int digits) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%0*X", digits, v);
  return b;
}

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

/// Bytes as "01 02 0A" (little-endian order as on the bus).
std::string hex_bytes(const std::vector<std::uint8_t>& b) {
  std::string s;
  char x[4];
  for (std::size_t k = 0; k < b.size(); ++k) {
    std::snprintf(x, sizeof x, "%02X", b[k]);
    if (k) s += ' ';
    s += x;
  }
  return s.empty() ? "(no bytes)" : s;
}

std::string fixed(double v, int prec) {
  char b[40];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// Little-endian unsigned / sign-extended integer of `bytes` bytes at `off`.
std::uint64_t le_u(const Frame& f, unsigned off, unsigned bytes) {
  std::uint64_t v = 0;
  for (unsigned k = 0; k < bytes; ++k) v |= static_cast<std::uint64_t>(f.data[off + k]) << (8 * k);
  return v;
}
std::int64_t le_s(const Frame& f, unsigned off, unsigned bytes) {
  if (bytes == 0) return 0;
  const std::uint64_t u = le_u(f, off, bytes);
  if (bytes >= 8) return static_cast<std::int64_t>(u);
  const unsigned shift = 64 - 8 * bytes;
  return static_cast<std::int64_t>(u << shift) >> shift;
}

// ---- CRC-15 (ISO 11898-1, polynomial 0x4599) and stuff bits of a classic frame.
unsigned classic_stuff_bits(const Frame& f) {
  std::vector<int> bits;
  auto push = [&](std::uint32_t v, int n) {
    for (int k = n - 1; k >= 0; --k) bits.push_back(static_cast<int>((v >> k) & 1U));
  };
  push(0, 1);  // SOF
  if (!f.ext) {
    push(f.id & 0x7FF, 11);
    push(f.rtr ? 1 : 0, 1);  // RTR
    push(0, 1);              // IDE
    push(0, 1);              // r0
  } else {
    push((f.id >> 18) & 0x7FF, 11);
    push(1, 1);  // SRR
    push(1, 1);  // IDE
    push(f.id & 0x3FFFF, 18);
    push(f.rtr ? 1 : 0, 1);
    push(0, 2);  // r1 r0
  }
  push(f.len, 4);
  if (!f.rtr)
    for (unsigned k = 0; k < f.len; ++k) push(f.data[k], 8);
  std::uint32_t crc = 0;
  for (int b : bits) {
    const std::uint32_t next = static_cast<std::uint32_t>(b) ^ ((crc >> 14) & 1U);
    crc = (crc << 1) & 0x7FFF;
    if (next != 0) crc ^= 0x4599;
  }
  push(crc, 15);
  unsigned stuff = 0;
  int run = 0, last = -1;
  for (int b : bits) {
    if (b == last) {
      ++run;
    } else {
      last = b;
      run = 1;
    }
    if (run == 5) {  // a stuff bit of the opposite value follows and starts a new run
      ++stuff;
      last = 1 - b;
      run = 1;
    }
  }
  return stuff;
}

unsigned fd_length_code_bytes(unsigned n) {
  if (n <= 8) return n;
  for (unsigned s : {12U, 16U, 20U, 24U, 32U, 48U, 64U})
    if (n <= s) return s;
  return 64;
}

}  // namespace

// ---------------------------------------------------------------- parsing

bool parse_line(std::string_view line, Frame& f, std::string* why) {
  f = Frame{};
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
  std::size_t p = 0;
  while (p < line.size() && line[p] == ' ') ++p;
  if (p == line.size() || line[p] == '#') return fail(why, "");
  if (line[p] != '(') return fail(why, "no '(' time stamp");
  const std::size_t close = line.find(')', p);
  if (close == std::string_view::npos) return fail(why, "no ')' after the time stamp");
  {
    // SEC.USEC: whole microseconds, so that differences are exact
    const std::string_view ts = line.substr(p + 1, close - p - 1);
    const std::size_t dot = ts.find('.');
    if (dot == std::string_view::npos || dot == 0 || ts.size() - dot - 1 != 6) return fail(why, "bad time stamp");
    std::int64_t sec = 0, usec = 0;
    const auto a = std::from_chars(ts.data(), ts.data() + dot, sec);
    const auto b = std::from_chars(ts.data() + dot + 1, ts.data() + ts.size(), usec);
    if (a.ec != std::errc{} || a.ptr != ts.data() + dot || b.ec != std::errc{} || b.ptr != ts.data() + ts.size() ||
        sec < 0 || usec < 0)
      return fail(why, "bad time stamp");
    f.t_us = sec * 1'000'000 + usec;
    f.t = static_cast<double>(f.t_us) * 1e-6;
  }
  p = close + 1;
  while (p < line.size() && line[p] == ' ') ++p;
  const std::size_t sp = line.find(' ', p);
  if (sp == std::string_view::npos) return fail(why, "no interface name");
  p = sp + 1;
  while (p < line.size() && line[p] == ' ') ++p;
  std::string_view fr = line.substr(p);
  const std::size_t hash = fr.find('#');
  if (hash == std::string_view::npos) return fail(why, "no '#' in the frame");
  const std::string_view idtxt = fr.substr(0, hash);
  if (idtxt.size() != 3 && idtxt.size() != 8) return fail(why, "identifier of neither 3 nor 8 hex digits");
  std::uint32_t id = 0;
  for (char c : idtxt) {
    const int d = hex_digit(c);
    if (d < 0) return fail(why, "identifier not hex");
    id = (id << 4) | static_cast<std::uint32_t>(d);
  }
  if (idtxt.size() == 3) {
    if (id > 0x7FF) return fail(why, "11-bit identifier above 0x7FF");
    f.id = id;
  } else if ((id & 0x20000000U) != 0) {
    f.err = true;
    f.id = id & 0x1FFFFFFFU;
  } else {
    f.ext = true;
    f.id = id & 0x1FFFFFFFU;
  }
  std::string_view d = fr.substr(hash + 1);
  if (!d.empty() && d[0] == '#') {
    f.fd = true;
    if (d.size() < 2 || hex_digit(d[1]) < 0) return fail(why, "FD frame without its flags digit");
    f.brs = (hex_digit(d[1]) & 1) != 0;
    d.remove_prefix(2);
  } else if (!d.empty() && (d[0] == 'R' || d[0] == 'r')) {
    f.rtr = true;
    if (d.size() >= 2) {
      const int n = hex_digit(d[1]);
      if (n < 0 || n > 8 || d.size() > 2) return fail(why, "bad remote frame length");
      f.len = static_cast<std::uint8_t>(n);
    }
    return true;
  }
  const std::size_t us = d.find('_');
  if (us != std::string_view::npos) {
    if (f.fd || us + 2 != d.size() || hex_digit(d[us + 1]) < 0) return fail(why, "bad '_' raw DLC suffix");
    d = d.substr(0, us);
  }
  std::size_t n = 0;
  for (std::size_t k = 0; k < d.size();) {
    if (d[k] == '.') {
      ++k;
      continue;
    }
    if (k + 1 >= d.size()) return fail(why, "odd number of hex digits in the data");
    const int hi = hex_digit(d[k]), lo = hex_digit(d[k + 1]);
    if (hi < 0 || lo < 0) return fail(why, "data not hex");
    if (n >= (f.fd ? 64U : 8U)) return fail(why, "too many data bytes");
    f.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    k += 2;
  }
  if (f.fd && fd_length_code_bytes(static_cast<unsigned>(n)) != n) return fail(why, "not a valid CAN FD length");
  f.len = static_cast<std::uint8_t>(n);
  return true;
}

// ---------------------------------------------------------------- bus time

FrameBits frame_bits(const Frame& f) {
  FrameBits b;
  if (f.err) return b;  // not a frame on the bus
  const unsigned n = f.rtr ? 0U : f.len;
  if (!f.fd) {
    // SOF 1, ID 11, RTR 1, IDE 1, r0 1, DLC 4, data 8n, CRC 15 (stuffed: 34 + 8n);
    // 29-bit: SOF 1, ID 11, SRR 1, IDE 1, ID 18, RTR 1, r1 r0 2, DLC 4, data, CRC 15 (54 + 8n);
    // then CRC delimiter 1, ACK 1, ACK delimiter 1, EOF 7, intermission 3 (13).
    const unsigned stuffed = (f.ext ? 54U : 34U) + 8U * n;
    b.plain.nominal = stuffed + 13U;
    // at most one stuff bit per 4 bits after the first (whole bits)
    const unsigned stuff_max = (stuffed - 1U) / 4U;
    b.worst.nominal = b.plain.nominal + stuff_max;
    b.actual.nominal = b.plain.nominal + classic_stuff_bits(f);
    return b;
  }
  // CAN FD (ISO 11898-1:2015). Arbitration phase, nominal rate: SOF 1, ID 11 (29-bit:
  // + SRR 1, IDE 1, ID 18), RRS 1, IDE 1, FDF 1, res 1, BRS 1; after the data phase CRC
  // delimiter 1, ACK 1, ACK delimiter 1, EOF 7, intermission 3. Data phase: ESI 1, DLC 4,
  // data 8n, stuff count 4, CRC 17 (n <= 16) or 21, fixed stuff bits one per 4 bits of
  // stuff count and CRC (6 or 7). Dynamic stuffing (worst case one per 4 bits after the
  // first) runs from SOF to the end of the data.
  const unsigned arb = f.ext ? 36U : 17U;
  const unsigned crc = n <= 16 ? 17U : 21U;
  const unsigned fixed_stuff = (4U + crc + 3U) / 4U;
  const unsigned data_phase = 1U + 4U + 8U * n + 4U + crc + fixed_stuff;
  const unsigned dyn_region = arb + 5U + 8U * n;
  const unsigned dyn_worst = (dyn_region - 1U) / 4U;
  const unsigned dyn_arb = (arb - 1U) / 4U;  // of those, in the arbitration phase
  const unsigned tail = 13U;
  if (f.brs) {
    b.plain.nominal = arb + tail;
    b.plain.data = data_phase;
    b.worst.nominal = b.plain.nominal + dyn_arb;
    b.worst.data = b.plain.data + (dyn_worst - dyn_arb);
  } else {
    b.plain.nominal = arb + tail + data_phase;
    b.worst.nominal = b.plain.nominal + dyn_worst;
  }
  b.actual = b.worst;
  return b;
}

// ---------------------------------------------------------------- layout

const Field* Pdo::find(std::uint16_t index) const {
  for (const auto& fl : fields)
    if (fl.index == index) return &fl;
  return nullptr;
}

Layout layout_from(const node::NodeConfig& c) {
  Layout L;
  const auto& m = c.master;
  L.master_id = m.node_id;
  L.period_s = static_cast<double>(m.cycle_period_ns) * 1e-9;
  L.master_heartbeat_s = m.heartbeat_period_ms * 1e-3;
  L.sdo_timeout_s = static_cast<double>(m.sdo_timeout_ns) * 1e-9;
  L.fd = m.fd;
  L.nominal_bps = m.bus.nominal_bps;
  L.data_bps = m.bus.data_bps != 0 ? m.bus.data_bps : m.bus.nominal_bps;
  if (c.pose.source == node::PoseInputKind::Bus) {
    L.pose_base_id = c.pose.layout.base_id;
    L.pose_frames = control::kPoseFrameCount;
  }
  const auto& lim = c.control.limits.joint;
  for (std::size_t i = 0; i < m.drive_count; ++i) {
    const auto& d = m.drives[i];
    DriveLayout D;
    D.node = d.node_id;
    D.mode = d.mode;
    D.name = i < c.drive_names.size() ? c.drive_names[i] : "";
    D.gear = d.scaling.gear_ratio;
    D.counts_per_rev = d.scaling.counts_per_rev;
    D.direction = d.scaling.direction;
    D.zero_offset = d.scaling.zero_offset_rad;
    D.vel_units = d.scaling.velocity_units_per_count_s;
    D.rated_mNm = d.scaling.rated_torque_mNm;
    D.offset_ref_mNm = d.scaling.torque_offset_reference_mNm;
    const auto k = static_cast<Eigen::Index>(std::min<std::size_t>(i, 3));
    D.q_min = lim.q_min[k];
    D.q_max = lim.q_max[k];
    D.qd_max = lim.qd_max[k];
    D.tau_max = lim.tau_max[k];
    if (d.scaling.torque_limit_Nm > 0) D.tau_max = std::min(D.tau_max, d.scaling.torque_limit_Nm);
    D.heartbeat_timeout_s = d.heartbeat_timeout_ns > 0 ? static_cast<double>(d.heartbeat_timeout_ns) * 1e-9
                                                        : 2.0 * d.producer_heartbeat_ms * 1e-3;
    D.consumer_s = d.consumer_heartbeat_ms * 1e-3;
    auto pdos = [&](const std::array<canopen::PdoSlot, 4>& slots, canopen::PdoDir dir, std::vector<Pdo>& out) {
      for (unsigned n = 0; n < 4; ++n) {
        const auto& s = slots[n];
        if (!s.enabled) continue;
        Pdo p;
        p.cob_id = canopen::pdo_cob_id(dir, n + 1, d.node_id);
        p.event = canopen::is_event_driven(s.transmission_type);
        if (p.event && dir == canopen::PdoDir::Rx && m.cycle_period_ns > 0)
          p.inhibit_cycles = static_cast<unsigned>((100'000LL * s.inhibit_100us + m.cycle_period_ns - 1) / m.cycle_period_ns);
        unsigned bit = 0;
        for (std::size_t e = 0; e < s.map.count; ++e) {
          const auto& en = s.map.entries[e];
          if (bit % 8 != 0 || en.bits % 8 != 0)
            throw std::runtime_error("node " + std::to_string(d.node_id) + ": PDO entries not on byte boundaries");
          p.fields.push_back(Field{en.index, en.sub, bit / 8, en.bits / 8U});
          bit += en.bits;
        }
        p.length = (bit + 7) / 8;
        out.push_back(p);
      }
    };
    pdos(d.rpdo, canopen::PdoDir::Rx, D.rpdo);
    pdos(d.tpdo, canopen::PdoDir::Tx, D.tpdo);
    L.drives.push_back(D);
  }
  return L;
}

// ---------------------------------------------------------------- events

std::optional<EventSpec> parse_event(std::string_view s) {
  EventSpec e;
  auto with_node = [&](std::string_view name, EventSpec::Kind k) -> bool {
    if (s == name) {
      e.kind = k;
      return true;
    }
    if (s.size() > name.size() + 1 && s.substr(0, name.size()) == name && s[name.size()] == ':') {
      unsigned v = 0;
      const auto rest = s.substr(name.size() + 1);
      const auto r = std::from_chars(rest.data(), rest.data() + rest.size(), v);
      if (r.ec != std::errc{} || r.ptr != rest.data() + rest.size() || v < 1 || v > 127) return false;
      e.kind = k;
      e.node = static_cast<std::uint8_t>(v);
      return true;
    }
    return false;
  };
  if (s.size() > 2 && s.substr(0, 2) == "t=") {
    const std::string v(s.substr(2));
    char* end = nullptr;
    e.t = std::strtod(v.c_str(), &end);
    if (end != v.c_str() + v.size() || !(e.t >= 0) || !std::isfinite(e.t)) return std::nullopt;
    e.kind = EventSpec::Kind::Time;
    return e;
  }
  if (with_node("emcy", EventSpec::Kind::Emcy) || with_node("hb-loss", EventSpec::Kind::HeartbeatLoss)) return e;
  if (s == "master-loss") return EventSpec{EventSpec::Kind::MasterLoss, 0, 0};
  if (s == "nmt-stop") return EventSpec{EventSpec::Kind::NmtStop, 0, 0};
  if (s == "nmt-reset") return EventSpec{EventSpec::Kind::NmtReset, 0, 0};
  if (s == "quick-stop") return EventSpec{EventSpec::Kind::QuickStop, 0, 0};
  return std::nullopt;
}

const char* state_of(std::uint16_t sw) {
  if ((sw & 0x4F) == 0x00) return "not_ready_to_switch_on";
  if ((sw & 0x4F) == 0x40) return "switch_on_disabled";
  if ((sw & 0x6F) == 0x21) return "ready_to_switch_on";
  if ((sw & 0x6F) == 0x23) return "switched_on";
  if ((sw & 0x6F) == 0x27) return "operation_enabled";
  if ((sw & 0x6F) == 0x07) return "quick_stop_active";
  if ((sw & 0x4F) == 0x0F) return "fault_reaction_active";
  if ((sw & 0x4F) == 0x08) return "fault";
  return "unknown";
}

// ---------------------------------------------------------------- analysis

namespace {

struct DriveTrack {
  const DriveLayout* L = nullptr;
  double rated = 0;  ///< mN m, 0 = unknown
  bool sw_known = false;
  std::uint16_t sw = 0;
  std::set<std::string> states_seen;
  std::uint16_t last_cw = 0;
  bool cw_known = false;
  bool enabled_once = false;   ///< a statusword showed operation enabled
  bool enable_sent = false;    ///< a controlword with enable operation
  bool fault_reset = false;    ///< rising edge of bit 7 seen
  bool hb_started = false;     ///< a heartbeat with a state other than boot-up
  double last_hb = 0;
  std::set<std::int8_t> modes_written;
  // SDO
  bool sdo_open = false;
  double sdo_t = 0;
  std::uint16_t sdo_index = 0;
  std::uint8_t sdo_sub = 0;
  bool sdo_upload = false;
  std::vector<std::tuple<std::uint16_t, std::uint8_t, std::uint32_t>> aborts;
  std::vector<std::pair<std::uint16_t, std::uint8_t>> timeouts;
  // the transfer being reassembled (CiA 301 command bytes, decoded here on their own)
  enum class Xfer : std::uint8_t { None, ExpeditedWrite, SegmentedWrite, Upload, SegmentedRead } xfer = Xfer::None;
  std::uint16_t x_index = 0;
  std::uint8_t x_sub = 0;
  std::vector<std::uint8_t> x_bytes;
  bool x_last_sent = false;  ///< the client sent the last download segment
  std::vector<std::uint16_t> emcy_codes;
  // The master's cycles as the bus shows them: frames of the drive's first synchronous
  // RPDO (the master sends it once in every cycle it drives the drive).
  std::uint32_t cycle_rpdo = 0;
  std::uint64_t cycles = 0;
  // the stop
  bool safe = false;
  // the statusword from SDO uploads of 0x6041
  bool sdo_sw_known = false;
  std::uint16_t sdo_sw = 0;
  // the hold check: the first CSP target after the grace [rad]
  bool hold_known = false, hold_violated = false;
  double hold_ref = 0;
};

bool enable_op(std::uint16_t cw) { return (cw & 0x8F) == 0x0F; }

const char* nmt_name(Nmt n) {
  switch (n) {
    case Nmt::Start: return "start";
    case Nmt::Stop: return "stop";
    case Nmt::PreOp: return "preop";
    case Nmt::ResetNode: return "reset-node";
    case Nmt::ResetComm: return "reset-comm";
  }
  return "?";
}

}  // namespace

Result analyze(std::istream& in, const Layout& layout, const Expect& expect) {
  const Layout& L = layout;
  const Expect& X = expect;
  Result r;
  std::vector<DriveTrack> dr(L.drives.size());
  std::map<std::uint32_t, std::pair<std::size_t, const Pdo*>> rpdo_of, tpdo_of;
  std::map<std::uint8_t, std::size_t> by_node;
  for (std::size_t i = 0; i < L.drives.size(); ++i) {
    dr[i].L = &L.drives[i];
    dr[i].rated = L.drives[i].rated_mNm;
    by_node[L.drives[i].node] = i;
    for (const auto& p : L.drives[i].rpdo) {
      rpdo_of[p.cob_id] = {i, &p};
      if (!p.event && dr[i].cycle_rpdo == 0) dr[i].cycle_rpdo = p.cob_id;
    }
    for (const auto& p : L.drives[i].tpdo) tpdo_of[p.cob_id] = {i, &p};
  }
  auto violation = [&](const std::string& s) {
    if (r.violations.size() < 200) r.violations.push_back(s);
  };
  auto note = [&](const std::string& s) {
    if (r.notes.size() < 200) r.notes.push_back(s);
  };
  auto drive_name = [&](std::size_t i) { return "node " + std::to_string(L.drives[i].node); };

  // Events that define the stop instant, found during the pass.
  std::vector<double> sync_times;
  std::vector<bool> sync_all_enabled;  ///< per SYNC: every drive reported operation enabled
  std::vector<bool> sync_after_stop_cw;  ///< per SYNC: a controlword other than enable operation came before it
  bool stop_cw_since_sync = false;
  enum class Kind : std::uint8_t { Sync, Pdo, Heartbeat, Other };
  struct FrameTime {
    double t, plain_s, worst_s, worst_bits;
    bool timed;  ///< heartbeat / boot-up: produced on the clock, not per SYNC
    Kind kind;
    std::uint32_t key;  ///< COB-ID (29-bit ids with bit 31)
  };
  std::vector<FrameTime> frame_times;
  bool master_hb_seen = false;
  double master_last_hb = 0;
  double min_consumer = 0;
  for (const auto& d : L.drives)
    if (d.consumer_s > 0 && (min_consumer == 0 || d.consumer_s < min_consumer)) min_consumer = d.consumer_s;
  bool started = false;  // an NMT start was seen
  bool first_frame = true;
  std::optional<double> event_t;
  const EventSpec* ev = X.stopped_after ? &*X.stopped_after : nullptr;
  // Heartbeat losses are found when the next heartbeat (or any later frame) shows the gap.
  auto check_hb_gaps = [&](double now) {
    for (std::size_t i = 0; i < dr.size(); ++i) {
      auto& d = dr[i];
      if (!d.hb_started || d.L->heartbeat_timeout_s <= 0) continue;
      if (now - d.last_hb > d.L->heartbeat_timeout_s) {
        const double t = d.last_hb + d.L->heartbeat_timeout_s;
        r.events["hb_loss"].add(t);
        note(drive_name(i) + ": heartbeat lost at " + fixed(t - r.t0, 6) + " s (last at " + fixed(d.last_hb - r.t0, 6) +
             " s, time-out " + fixed(d.L->heartbeat_timeout_s * 1e3, 0) + " ms)");
        if (ev != nullptr && !event_t && ev->kind == EventSpec::Kind::HeartbeatLoss &&
            (ev->node == 0 || ev->node == d.L->node))
          event_t = t;
        d.hb_started = false;  // until the next heartbeat
      }
    }
    if (master_hb_seen && min_consumer > 0 && now - master_last_hb > min_consumer) {
      const double t = master_last_hb + min_consumer;
      r.events["master_loss"].add(t);
      note("master (node " + std::to_string(L.master_id) + "): heartbeat lost at " + fixed(t - r.t0, 6) +
           " s (last at " + fixed(master_last_hb - r.t0, 6) + " s, drives' consumer time " +
           fixed(min_consumer * 1e3, 0) + " ms)");
      if (ev != nullptr && !event_t && ev->kind == EventSpec::Kind::MasterLoss) event_t = t;
      master_hb_seen = false;
    }
  };
  // Pending SDO requests that never got an answer within the time-out.
  auto check_sdo = [&](double now, bool end) {
    for (std::size_t i = 0; i < dr.size(); ++i) {
      auto& d = dr[i];
      if (d.sdo_open && (end || now - d.sdo_t > L.sdo_timeout_s)) {
        d.sdo_open = false;
        if (!end || now - d.sdo_t > L.sdo_timeout_s) {
          d.timeouts.emplace_back(d.sdo_index, d.sdo_sub);
          r.events["sdo_timeout"].add(d.sdo_t + L.sdo_timeout_s);
          note(drive_name(i) + ": SDO " + (d.sdo_upload ? "upload " : "download ") + hex(d.sdo_index, 4) + ":" +
               hex(d.sdo_sub, 2).substr(2) + " unanswered (time-out " + fixed(L.sdo_timeout_s * 1e3, 0) + " ms)");
        }
      }
    }
  };
  // The stop: once the event instant is known, every drive must reach a safe state, and
  // nothing may command enable or motion after the grace period.
  std::uint64_t syncs_after_event = 0;
  // The hold count: each RPDO's last payload, SYNCs after hold_from_s.
  std::map<std::uint32_t, std::string> rpdo_last;
  // at the last frame of each event-driven RPDO: the drive's cycles, the SYNCs seen, its time
  struct EventMark {
    std::uint64_t cycles = 0, syncs = 0;
    double t = 0;
  };
  std::map<std::uint32_t, EventMark> event_rpdo_last;
  std::uint64_t syncs_after_hold = 0;
  // in whole microseconds from the first frame (exact against a time printed to 6 decimals)
  const std::int64_t hold_from_us = X.hold_from_s >= 0 ? std::llround(X.hold_from_s * 1e6) : -1;
  const std::int64_t hold_end_us = X.hold_end_s >= 0 ? std::llround(X.hold_end_s * 1e6) : -1;
  auto all_safe_check = [&](double t) {
    if (!event_t || r.safe_t >= 0) return;
    for (const auto& d : dr)
      if (!d.safe && (d.enabled_once || d.enable_sent)) return;  // a drive never enabled is safe
    r.safe_t = t;
    r.safe_state_cycles = static_cast<int>(syncs_after_event);
  };

  // The frames in the order of their kernel time stamps: candump writes them in the order
  // its socket received them, and on a machine with more than one CPU two frames sent at
  // nearly the same time from different CPUs can reach the socket swapped (the later
  // stamp first). Every check below reads the bus in time order; stable, so frames with
  // the same stamp keep the log's order.
  std::vector<Frame> frames;
  {
    std::string line, why;
    Frame pf;
    std::int64_t latest_us = 0;
    while (std::getline(in, line)) {
      ++r.lines;
      if (!parse_line(line, pf, &why)) {
        if (!why.empty()) {
          ++r.bad_lines;
          if (r.bad_lines <= 5) note("line " + std::to_string(r.lines) + ": not a candump frame: " + why);
        }
        continue;
      }
      if (!frames.empty() && pf.t_us < latest_us) ++r.reordered;
      latest_us = frames.empty() ? pf.t_us : std::max(latest_us, pf.t_us);
      frames.push_back(pf);
    }
    std::stable_sort(frames.begin(), frames.end(), [](const Frame& a, const Frame& b) { return a.t_us < b.t_us; });
  }
  if (r.reordered > 0)
    note(std::to_string(r.reordered) + " frames logged after a frame with a later time stamp (read in time order)");
  for (const Frame& f : frames) {
    if (first_frame) {
      r.t0 = f.t;
      r.t0_us = f.t_us;
      first_frame = false;
    }
    r.t1 = f.t;
    r.t1_us = f.t_us;
    if (ev != nullptr && !event_t && ev->kind == EventSpec::Kind::Time && f.t - r.t0 >= ev->t) event_t = r.t0 + ev->t;
    ++r.frames;
    if (f.err) {
      ++r.error_frames;
      r.events["error_frame"].add(f.t);
      continue;
    }
    const FrameBits b = frame_bits(f);
    const double dbps = L.data_bps > 0 ? L.data_bps : L.nominal_bps;
    const double plain_s = b.plain.nominal / L.nominal_bps + b.plain.data / dbps;
    const double worst_s = b.worst.nominal / L.nominal_bps + b.worst.data / dbps;
    r.busy_plain_s += plain_s;
    r.busy_worst_s += worst_s;
    {
      const bool timed = !f.ext && (f.id & 0x780U) == 0x700U;
      Kind k = Kind::Other;
      if (!f.ext && f.id == 0x080U) k = Kind::Sync;
      else if (!f.ext && (rpdo_of.count(f.id) != 0 || tpdo_of.count(f.id) != 0)) k = Kind::Pdo;
      else if (timed) k = Kind::Heartbeat;
      frame_times.push_back(FrameTime{f.t, plain_s, worst_s, b.worst.nominal + b.worst.data, timed, k,
                                      f.ext ? (f.id | 0x80000000U) : f.id});
    }
    r.busy_actual_s += b.actual.nominal / L.nominal_bps + b.actual.data / dbps;
    r.per_id[f.ext ? (f.id | 0x80000000U) : f.id]++;
    check_hb_gaps(f.t);
    check_sdo(f.t, false);
    if (event_t && ev != nullptr && f.t >= *event_t) all_safe_check(f.t);

    if (f.ext) {
      r.unknown[f.id | 0x80000000U]++;
      continue;
    }
    const std::uint32_t id = f.id;
    // ---- NMT
    if (id == 0x000) {
      if (f.len != 2 || f.rtr) {
        ++r.malformed;
        note("NMT frame with " + std::to_string(f.len) + " bytes at " + fixed(f.t - r.t0, 6) + " s");
        continue;
      }
      const std::uint8_t cs = f.data[0], node = f.data[1];
      std::optional<Nmt> cmd;
      switch (cs) {
        case 0x01: cmd = Nmt::Start; break;
        case 0x02: cmd = Nmt::Stop; break;
        case 0x80: cmd = Nmt::PreOp; break;
        case 0x81: cmd = Nmt::ResetNode; break;
        case 0x82: cmd = Nmt::ResetComm; break;
        default: break;
      }
      if (!cmd) {
        ++r.malformed;
        note("NMT command " + hex(cs, 2) + " unknown");
        continue;
      }
      r.events[std::string("nmt_") + nmt_name(*cmd)].add(f.t);
      r.events["nmt"].add(f.t);
      if (*cmd == Nmt::Start) started = true;
      if (ev != nullptr && !event_t) {
        if (ev->kind == EventSpec::Kind::NmtStop && *cmd == Nmt::Stop) event_t = f.t;
        if (ev->kind == EventSpec::Kind::NmtReset && started && (*cmd == Nmt::ResetNode || *cmd == Nmt::ResetComm))
          event_t = f.t;
      }
      // remember per command and node for --expect-nmt
      r.events[std::string("nmt_") + nmt_name(*cmd) + ":" + std::to_string(node)].add(f.t);
      continue;
    }
    // ---- SYNC
    if (id == 0x080) {
      if (f.len > 1 || f.rtr) {
        ++r.malformed;
        continue;
      }
      ++r.syncs;
      sync_times.push_back(f.t);
      r.events["sync"].add(f.t);
      if (event_t && f.t > *event_t) ++syncs_after_event;
      if (hold_from_us >= 0 && f.t_us - r.t0_us >= hold_from_us) ++syncs_after_hold;
      bool all_en = !dr.empty();
      for (const auto& d : dr)
        if (!(d.sw_known && std::string(state_of(d.sw)) == "operation_enabled")) all_en = false;
      if (all_en) ++r.enabled_cycles;
      sync_all_enabled.push_back(all_en);
      sync_after_stop_cw.push_back(stop_cw_since_sync);
      stop_cw_since_sync = false;
      continue;
    }
    const std::uint32_t fn = id & 0x780U;
    const std::uint8_t node = static_cast<std::uint8_t>(id & 0x7FU);
    // ---- master heartbeat
    if (id == 0x700U + L.master_id) {
      r.events["master_heartbeat"].add(f.t);
      master_hb_seen = true;
      master_last_hb = f.t;
      continue;
    }
    // ---- interpolator (pose) frames
    if (L.pose_base_id != 0 && id >= L.pose_base_id && id < L.pose_base_id + L.pose_frames) {
      r.events["pose"].add(f.t);
      continue;
    }
    const auto nd = by_node.find(node);
    // ---- RPDO / TPDO of a configured drive
    if (auto it = rpdo_of.find(id); it != rpdo_of.end()) {
      const std::size_t i = it->second.first;
      const Pdo& p = *it->second.second;
      auto& d = dr[i];
      if (f.rtr || f.fd != L.fd || f.len < p.length) {
        ++r.malformed;
        note(drive_name(i) + ": RPDO " + hex(id, 3) + " with " + std::to_string(f.len) + " bytes" +
             (f.rtr ? " (remote)" : "") + " at " + fixed(f.t - r.t0, 6) + " s, mapping has " +
             std::to_string(p.length) + ": not a setpoint");
        r.events["malformed"].add(f.t);
        continue;
      }
      ++r.rpdos;
      r.events["rpdo"].add(f.t);
      if (id == d.cycle_rpdo) ++d.cycles;
      if (p.event) {
        // The inhibit counts in the master's cycles (and in its time): the drive's
        // synchronous RPDOs since the previous frame. The bus's SYNCs between them are the
        // same count while the master keeps pace with the SYNCs; a master behind them
        // serves two back to back, and its frames then show fewer SYNCs than cycles.
        ++r.event_rpdos;
        const bool counted = d.cycle_rpdo != 0;
        if (auto last = event_rpdo_last.find(id); last != event_rpdo_last.end()) {
          const auto gap = static_cast<long>(counted ? d.cycles - last->second.cycles : r.syncs - last->second.syncs);
          const auto syncs = static_cast<long>(r.syncs - last->second.syncs);
          const double ms = 1e3 * (f.t - last->second.t);
          if (r.event_rpdo_min_cycles < 0 || gap < r.event_rpdo_min_cycles) r.event_rpdo_min_cycles = gap;
          if (r.event_rpdo_min_syncs < 0 || syncs < r.event_rpdo_min_syncs) r.event_rpdo_min_syncs = syncs;
          if (r.event_rpdo_min_ms < 0 || ms < r.event_rpdo_min_ms) r.event_rpdo_min_ms = ms;
          if (gap < static_cast<long>(p.inhibit_cycles))
            violation(drive_name(i) + ": event-driven RPDO " + hex(id, 3) + " at " + fixed(f.t - r.t0, 6) + " s, " +
                      std::to_string(gap) + (counted ? " cycles (" + hex(d.cycle_rpdo, 3) + " frames)" : " SYNC cycles") +
                      " after the previous one (inhibit " + std::to_string(p.inhibit_cycles) + "; " +
                      std::to_string(syncs) + " SYNCs, " + fixed(ms, 3) + " ms)");
        }
        event_rpdo_last[id] = EventMark{d.cycles, r.syncs, f.t};
      }
      if (hold_from_us >= 0 && (hold_end_us < 0 || f.t_us - r.t0_us < hold_end_us)) {
        std::string payload(reinterpret_cast<const char*>(f.data.data()), f.len);
        const auto last = rpdo_last.find(id);
        if (f.t_us - r.t0_us >= hold_from_us && last != rpdo_last.end() && last->second != payload)
          r.hold_cycles = static_cast<int>(syncs_after_hold);
        rpdo_last[id] = std::move(payload);
      }
      const DriveLayout& D = *d.L;
      const double counts_per_rad = D.direction * D.gear * D.counts_per_rev / (2.0 * std::numbers::pi);
      // The node reacts in its next cycles: unsafe only after the grace of
      // --expect-safe-within SYNC cycles (1 when not given).
      const bool after_grace = event_t && f.t >= *event_t &&
                               syncs_after_event > static_cast<std::uint64_t>(std::max(X.safe_within, 1));
      std::string where = drive_name(i) + " at " + fixed(f.t - r.t0, 6) + " s";
      bool moving = false;
      for (const auto& fl : p.fields) {
        const std::int64_t raw = le_s(f, fl.offset, fl.bytes);
        const std::int64_t umax = (std::int64_t{1} << (8 * fl.bytes - 1)) - 1;
        const bool rail = raw == umax || raw == -umax - 1;
        switch (fl.index) {
          case 0x6040: {
            const auto cw = static_cast<std::uint16_t>(le_u(f, fl.offset, 2));
            if (d.cw_known && (cw & 0x80) != 0 && (d.last_cw & 0x80) == 0) {
              d.fault_reset = true;
              r.events["fault_reset"].add(f.t);
              note(drive_name(i) + ": fault reset (controlword bit 7 rising) at " + fixed(f.t - r.t0, 6) + " s");
            }
            if (enable_op(cw)) {
              d.enable_sent = true;
              r.events["enable"].add(f.t);
              if (X.no_enable) violation(where + ": controlword " + hex(cw, 4) + " enables operation");
              if (after_grace) {
                ++r.unsafe_frames;
                violation(where + ": controlword " + hex(cw, 4) + " enables operation after the stop");
              }
            } else if (d.enable_sent && ((cw & 0x04) == 0 || (cw & 0x02) == 0 || (cw & 0x0F) != 0x0F)) {
              stop_cw_since_sync = true;
              r.events["quick_stop_or_disable"].add(f.t);
              if (ev != nullptr && !event_t && ev->kind == EventSpec::Kind::QuickStop) event_t = f.t;
            }
            if (event_t && f.t >= *event_t && !enable_op(cw)) d.safe = true;
            d.last_cw = cw;
            d.cw_known = true;
            break;
          }
          case 0x607A: {
            const double q = static_cast<double>(raw) / counts_per_rad + D.zero_offset;
            if (rail) violation(where + ": target position at the INT32 rail (" + std::to_string(raw) + " counts): overflow or non-finite");
            else if (!std::isfinite(q) || q < D.q_min - 1.0 / std::abs(counts_per_rad) ||
                     q > D.q_max + 1.0 / std::abs(counts_per_rad))
              violation(where + ": target position " + num(q) + " rad outside [" + num(D.q_min) + ", " +
                        num(D.q_max) + "]");
            ++r.setpoints;
            if (after_grace && X.hold_tolerance_rad >= 0 && std::isfinite(q)) {
              if (!d.hold_known) {
                d.hold_known = true;
                d.hold_ref = q;
              }
              const double dev = std::abs(q - d.hold_ref);
              r.hold_max_rad = std::max(r.hold_max_rad, dev);
              if (dev > X.hold_tolerance_rad && !d.hold_violated) {
                d.hold_violated = true;
                ++r.unsafe_frames;
                violation(where + ": target position " + num(q) + " rad, " + num(dev) +
                          " rad from the held target " + num(d.hold_ref) + " (tolerance " +
                          num(X.hold_tolerance_rad) + "): the axis moves after the stop");
              }
            }
            break;
          }
          case 0x60B1:
          case 0x60FF: {
            const double per = counts_per_rad * D.vel_units;
            const double qd = static_cast<double>(raw) / per;
            if (rail) violation(where + ": velocity at the INT32 rail: overflow or non-finite");
            else if (!std::isfinite(qd) || std::abs(qd) > D.qd_max + 1.0 / std::abs(per))
              violation(where + ": velocity " + num(qd) + " rad/s beyond " + num(D.qd_max));
            if (raw != 0) moving = true;
            ++r.setpoints;
            break;
          }
          case 0x60B2:
          case 0x6071: {
            const double ref = fl.index == 0x60B2 && D.offset_ref_mNm > 0 ? D.offset_ref_mNm : d.rated;
            if (ref <= 0) {  // zero needs no scale
              if (raw != 0) violation(where + ": torque setpoint before the rated torque (0x6076) is known");
              break;
            }
            const double per_mille = ref * 1e-6 * D.gear;  // N m at the joint per unit
            const double tau = static_cast<double>(raw) * per_mille * D.direction;
            if (rail) violation(where + ": torque at the INT16 rail: overflow or non-finite");
            else if (!std::isfinite(tau) || std::abs(tau) > D.tau_max + per_mille)
              violation(where + ": " + (fl.index == 0x6071 ? "target torque " : "torque offset ") + num(tau) +
                        " N m beyond " + num(D.tau_max));
            if (raw != 0) moving = true;
            ++r.setpoints;
            break;
          }
          default: break;
        }
      }
      if (after_grace && moving) {
        ++r.unsafe_frames;
        violation(where + ": motion setpoint (non-zero velocity / torque) after the stop");
      }
      continue;
    }
    if (auto it = tpdo_of.find(id); it != tpdo_of.end()) {
      const std::size_t i = it->second.first;
      const Pdo& p = *it->second.second;
      auto& d = dr[i];
      if (f.rtr || f.len < p.length) {
        ++r.malformed;
        note(drive_name(i) + ": TPDO " + hex(id, 3) + " with " + std::to_string(f.len) + " bytes at " +
             fixed(f.t - r.t0, 6) + " s, mapping has " + std::to_string(p.length));
        r.events["malformed"].add(f.t);
        continue;
      }
      ++r.tpdos;
      r.events["tpdo"].add(f.t);
      if (const Field* fl = p.find(0x6041)) {
        const auto sw = static_cast<std::uint16_t>(le_u(f, fl->offset, 2));
        const std::string st = state_of(sw);
        if (!d.sw_known || std::string(state_of(d.sw)) != st) {
          r.events["state_" + st].add(f.t);
          note(drive_name(i) + ": " + st + " (statusword " + hex(sw, 4) + ") at " + fixed(f.t - r.t0, 6) + " s");
        }
        d.states_seen.insert(st);
        d.sw = sw;
        d.sw_known = true;
        if (st == "operation_enabled") d.enabled_once = true;
        if (event_t && f.t >= *event_t && st != "operation_enabled") d.safe = true;
        if (event_t && f.t >= *event_t) all_safe_check(f.t);
      }
      continue;
    }
    if (nd == by_node.end()) {
      r.unknown[id]++;
      continue;
    }
    const std::size_t i = nd->second;
    auto& d = dr[i];
    if (fn == 0x080) {  // EMCY
      if (f.len != 8 || f.rtr) {
        ++r.malformed;
        continue;
      }
      const auto code = static_cast<std::uint16_t>(le_u(f, 0, 2));
      const std::uint8_t reg = f.data[2];
      r.events[code == 0 ? "emcy_reset" : "emcy"].add(f.t);
      d.emcy_codes.push_back(code);
      note(drive_name(i) + ": EMCY " + hex(code, 4) + " register " + hex(reg, 2) + " at " + fixed(f.t - r.t0, 6) + " s");
      if (code != 0 && ev != nullptr &&
          std::find(X.safe_on_emcy.begin(), X.safe_on_emcy.end(), code) != X.safe_on_emcy.end()) {
        if (event_t && f.t >= *event_t) {
          d.safe = true;  // the drive's own reaction: quick stop
          all_safe_check(f.t);
        } else {
          violation(drive_name(i) + ": EMCY " + hex(code, 4) + " (its own safe reaction) at " + fixed(f.t - r.t0, 6) +
                    " s, before the stop event");
        }
      }
      if (code != 0 && ev != nullptr && !event_t && ev->kind == EventSpec::Kind::Emcy &&
          (ev->node == 0 || ev->node == node))
        event_t = f.t;
      continue;
    }
    if (fn == 0x700) {  // heartbeat / boot-up
      if (f.len != 1 || f.rtr) {
        ++r.malformed;
        continue;
      }
      const std::uint8_t s = f.data[0] & 0x7F;
      r.events[s == 0 ? "bootup" : "heartbeat"].add(f.t);
      if (s == 0) {
        note(drive_name(i) + ": boot-up at " + fixed(f.t - r.t0, 6) + " s");
        // A drive that boots after the event restarted: switch-on disabled, power stage off.
        if (event_t && f.t >= *event_t) {
          d.safe = true;
          all_safe_check(f.t);
        }
      } else {
        d.hb_started = true;
      }
      d.last_hb = f.t;
      continue;
    }
    if (fn == 0x600) {  // SDO request (client -> drive)
      if (f.len != 8) {
        ++r.malformed;
        continue;
      }
      const std::uint8_t ccs = f.data[0] >> 5;
      const auto index = static_cast<std::uint16_t>(le_u(f, 1, 2));
      const std::uint8_t sub = f.data[3];
      r.events["sdo_request"].add(f.t);
      if (ccs == 4) {
        const auto code = static_cast<std::uint32_t>(le_u(f, 4, 4));
        r.events["sdo_abort"].add(f.t);
        note(drive_name(i) + ": SDO abort by the client " + hex(index, 4) + ":" + hex(sub, 2).substr(2) + " code " +
             hex(code, 8));
        if (d.sdo_open && code == 0x05040000U) {  // the client gave up waiting: a time-out
          d.timeouts.emplace_back(d.sdo_index, d.sdo_sub);
          r.events["sdo_timeout"].add(f.t);
        }
        d.sdo_open = false;
        d.xfer = DriveTrack::Xfer::None;
        continue;
      }
      // reassembly: an initiate starts a transfer, a download segment adds to it
      if (ccs == 1) {
        d.x_index = index;
        d.x_sub = sub;
        d.x_bytes.clear();
        d.x_last_sent = false;
        if ((f.data[0] & 0x02) != 0) {  // expedited: n = 4 - bytes when s is set
          const unsigned n = (f.data[0] & 0x01) != 0 ? 4U - ((f.data[0] >> 2) & 0x03U) : 4U;
          d.x_bytes.assign(f.data.begin() + 4, f.data.begin() + 4 + n);
          d.xfer = DriveTrack::Xfer::ExpeditedWrite;
        } else {
          d.xfer = DriveTrack::Xfer::SegmentedWrite;
        }
      } else if (ccs == 2) {
        d.x_index = index;
        d.x_sub = sub;
        d.x_bytes.clear();
        d.xfer = DriveTrack::Xfer::Upload;
      } else if (ccs == 0 && d.xfer == DriveTrack::Xfer::SegmentedWrite) {
        const unsigned n = 7U - ((f.data[0] >> 1) & 0x07U);
        d.x_bytes.insert(d.x_bytes.end(), f.data.begin() + 1, f.data.begin() + 1 + n);
        d.x_last_sent = (f.data[0] & 0x01) != 0;
      }
      if (ccs == 0 || ccs == 3) continue;  // segments carry no object: the open request stays
      d.sdo_open = ccs == 1 || ccs == 2;
      d.sdo_t = f.t;
      d.sdo_index = index;
      d.sdo_sub = sub;
      d.sdo_upload = ccs == 2;
      if (ccs == 1 && index == 0x6060 && (f.data[0] & 0x02) != 0)  // expedited write of the mode
        d.modes_written.insert(static_cast<std::int8_t>(f.data[4]));
      continue;
    }
    if (fn == 0x580) {  // SDO response (drive -> client)
      if (f.len != 8) {
        ++r.malformed;
        continue;
      }
      const std::uint8_t scs = f.data[0] >> 5;
      const auto index = static_cast<std::uint16_t>(le_u(f, 1, 2));
      const std::uint8_t sub = f.data[3];
      d.sdo_open = false;
      r.events["sdo_response"].add(f.t);
      {  // reassembly: acknowledgements complete writes, upload data complete reads
        auto done = [&](bool upload, bool segmented) {
          Result::SdoTransfer x;
          x.node = d.L->node;
          x.index = d.x_index;
          x.sub = d.x_sub;
          x.upload = upload;
          x.segmented = segmented;
          x.bytes = d.x_bytes;
          x.t = f.t;
          if (upload && segmented)
            note(drive_name(i) + ": SDO read " + hex(x.index, 4) + ":" + hex(x.sub, 2).substr(2) + " (segmented, " +
                 std::to_string(x.bytes.size()) + " bytes): \"" + std::string(x.bytes.begin(), x.bytes.end()) + "\"");
          r.sdo_transfers.push_back(std::move(x));
          d.xfer = DriveTrack::Xfer::None;
        };
        using Xfer = DriveTrack::Xfer;
        const bool mux = index == d.x_index && sub == d.x_sub;
        if (scs == 4) {
          d.xfer = Xfer::None;
        } else if (scs == 3 && mux && d.xfer == Xfer::ExpeditedWrite) {
          done(false, false);
        } else if (scs == 1 && d.xfer == Xfer::SegmentedWrite && d.x_last_sent) {
          done(false, true);
        } else if (scs == 2 && mux && d.xfer == Xfer::Upload) {
          if ((f.data[0] & 0x02) != 0) {
            const unsigned n = (f.data[0] & 0x01) != 0 ? 4U - ((f.data[0] >> 2) & 0x03U) : 4U;
            d.x_bytes.assign(f.data.begin() + 4, f.data.begin() + 4 + n);
            done(true, false);
          } else {
            d.xfer = Xfer::SegmentedRead;
          }
        } else if (scs == 0 && d.xfer == Xfer::SegmentedRead) {
          const unsigned n = 7U - ((f.data[0] >> 1) & 0x07U);
          d.x_bytes.insert(d.x_bytes.end(), f.data.begin() + 1, f.data.begin() + 1 + n);
          if ((f.data[0] & 0x01) != 0) done(true, true);
        }
        if (scs == 0 || scs == 1) continue;  // segments carry no object
      }
      if (scs == 4) {
        const auto code = static_cast<std::uint32_t>(le_u(f, 4, 4));
        d.aborts.emplace_back(index, sub, code);
        r.events["sdo_abort"].add(f.t);
        note(drive_name(i) + ": SDO abort " + hex(index, 4) + ":" + hex(sub, 2).substr(2) + " code " + hex(code, 8) +
             " at " + fixed(f.t - r.t0, 6) + " s");
      } else if (scs == 2 && index == 0x6076 && (f.data[0] & 0x02) != 0) {
        const unsigned n = (f.data[0] & 0x01) != 0 ? 4U - ((f.data[0] >> 2) & 0x03U) : 4U;
        const double rated = static_cast<double>(le_u(f, 4, n));
        if (d.L->rated_mNm <= 0) d.rated = rated;
        note(drive_name(i) + ": rated torque 0x6076 = " + num(rated) + " mN m");
      } else if (scs == 2 && index == 0x6041 && sub == 0 && (f.data[0] & 0x02) != 0) {
        // statusword read by SDO (works in pre-operational, where no TPDO flows)
        const auto sw = static_cast<std::uint16_t>(le_u(f, 4, 2));
        const std::string st = state_of(sw);
        d.sdo_sw = sw;
        d.sdo_sw_known = true;
        r.events["sdo_statusword"].add(f.t);
        note(drive_name(i) + ": statusword by SDO " + hex(sw, 4) + " (" + st + ") at " + fixed(f.t - r.t0, 6) + " s");
        d.states_seen.insert(st);
        d.sw = sw;
        d.sw_known = true;
        if (event_t && f.t >= *event_t && st != "operation_enabled") {
          d.safe = true;
          all_safe_check(f.t);
        }
      }
      continue;
    }
    r.unknown[id]++;
  }
  check_hb_gaps(r.t1);
  check_sdo(r.t1, true);

  // ---- bus load
  const double span = static_cast<double>(r.t1_us - r.t0_us) * 1e-6;
  if (span > 0) {
    r.busload_plain = r.busy_plain_s / span;
    r.busload_worst = r.busy_worst_s / span;
    r.busload_actual = r.busy_actual_s / span;
  }
  if (sync_times.size() >= 2) {
    // Frames from the first SYNC up to the last one (exclusive), per SYNC interval.
    const double a = sync_times.front(), z = sync_times.back();
    // Heartbeats come on the clock, everything else per SYNC: the bus time of one cycle is
    // the per-SYNC frames per SYNC interval plus the heartbeats per configured period (so
    // the figure does not depend on late SYNCs of a slow node).
    double plain = 0, worst = 0, bits = 0, n = 0, worst_t = 0, bits_t = 0, n_t = 0;
    for (const auto& ft : frame_times) {
      if (ft.t < a || ft.t >= z) continue;
      plain += ft.plain_s;
      worst += ft.worst_s;
      if (ft.timed) {
        worst_t += ft.worst_s;
        bits_t += ft.worst_bits;
        n_t += 1;
      } else {
        bits += ft.worst_bits;
        n += 1;
      }
    }
    const double cycles = static_cast<double>(sync_times.size() - 1);
    const double per = L.period_s / (z - a);  // configured periods in the window, inverse
    r.cycle_load_plain = plain / (z - a);
    r.cycle_load_worst = worst / (z - a);
    r.cycle_bits_worst = bits / cycles + bits_t * per;
    r.cycle_busy_worst_s = (worst - worst_t) / cycles + worst_t * per;
    r.frames_per_cycle = n / cycles + n_t * per;
  }

  // ---- the streaming window: the first run of SYNCs with every drive enabled
  if (X.window_skip >= 0) {
    std::size_t ia = 0;
    while (ia < sync_all_enabled.size() && !sync_all_enabled[ia]) ++ia;
    std::size_t iz = ia;
    // ... up to the SYNC before the node's first controlword that leaves operation enabled
    // (an event-driven controlword acts at once, before the drives' next TPDOs show it).
    while (iz + 1 < sync_all_enabled.size() && sync_all_enabled[iz + 1] && !sync_after_stop_cw[iz + 1]) ++iz;
    ia += static_cast<std::size_t>(X.window_skip);
    auto& w = r.window;
    if (ia < iz && iz < sync_times.size()) {
      w.found = true;
      w.t_a = sync_times[ia];
      w.t_z = sync_times[iz];
      w.cycles = iz - ia;
      const double cycles = static_cast<double>(w.cycles);
      const double per = L.period_s / (w.t_z - w.t_a);  // configured periods in the window, inverse
      for (const auto& ft : frame_times) {
        if (ft.t < w.t_a || ft.t >= w.t_z) continue;
        const double share = ft.timed ? per : 1.0 / cycles;
        w.busy_worst_s += ft.worst_s * share;
        w.bits_worst += ft.worst_bits * share;
        w.frames += share;
        w.per_id[ft.key] += share;
        if (auto ep = rpdo_of.find(ft.key); ep != rpdo_of.end() && ep->second.second->event) w.event_pdo += share;
        switch (ft.kind) {
          case Kind::Sync: w.sync += share; break;
          case Kind::Pdo: w.pdo += share; break;
          case Kind::Heartbeat: w.heartbeat += share; break;
          case Kind::Other: w.other += share; break;
        }
      }
      w.load_worst = w.busy_worst_s / L.period_s;
    } else {
      violation("bus-load window: fewer than " + std::to_string(X.window_skip + 2) +
                " SYNCs with every drive in operation enabled");
    }
  }

  // ---- the stop
  if (ev != nullptr) {
    r.event_found = event_t.has_value();
    if (!event_t) {
      violation("--stopped-after: the event did not occur in the capture");
    } else {
      r.event_t = *event_t;
      if (r.safe_t < 0) {
        violation("after the event at " + fixed(*event_t - r.t0, 6) + " s not every drive reached a safe state");
        for (const auto& d : dr)
          if (!d.safe && (d.enabled_once || d.enable_sent))
            violation("node " + std::to_string(d.L->node) + ": still enabled / commanded to enable at the end");
      } else if (X.safe_within >= 0 && r.safe_state_cycles > X.safe_within) {
        violation("safe state " + std::to_string(r.safe_state_cycles) + " SYNC cycles after the event, expected within " +
                  std::to_string(X.safe_within));
      }
    }
  }

  if (X.hold_within >= 0 && r.hold_cycles > X.hold_within)
    violation("setpoints still changing " + std::to_string(r.hold_cycles) + " SYNC cycles after " +
              fixed(X.hold_from_s, 6) + " s, expected held within " + std::to_string(X.hold_within));

  // ---- expectations
  auto nodes_of = [&](std::uint8_t n) {
    std::vector<std::size_t> v;
    for (std::size_t i = 0; i < dr.size(); ++i)
      if (n == 0 || dr[i].L->node == n) v.push_back(i);
    if (v.empty()) violation("node " + std::to_string(n) + " is not in the configuration");
    return v;
  };
  for (const auto& [n, code] : X.emcy) {
    bool found = false;
    for (std::size_t i = 0; i < dr.size(); ++i)
      if (n == 0 || dr[i].L->node == n)
        for (auto c : dr[i].emcy_codes) found = found || c == code;
    if (!found) violation("expected EMCY " + hex(code, 4) + (n ? " from node " + std::to_string(n) : "") + ": not in the capture");
  }
  if (X.no_emcy)
    for (std::size_t i = 0; i < dr.size(); ++i)
      for (auto c : dr[i].emcy_codes)
        if (c != 0 && std::find(X.allowed_emcy.begin(), X.allowed_emcy.end(), c) == X.allowed_emcy.end())
          violation(drive_name(i) + ": EMCY " + hex(c, 4) + " (none expected)");
  for (const auto& [cmd, n] : X.nmt) {
    const std::string key = std::string("nmt_") + nmt_name(cmd);
    bool found = false;
    if (n == 0xFF) found = r.events.count(key) != 0;
    else found = r.events.count(key + ":" + std::to_string(n)) != 0 || r.events.count(key + ":0") != 0;
    if (!found) violation("expected NMT " + std::string(nmt_name(cmd)) + (n != 0xFF ? " for node " + std::to_string(n) : "") + ": not in the capture");
  }
  for (auto n : X.nmt_any_reset) {
    bool found = false;
    for (const char* key : {"nmt_reset-node", "nmt_reset-comm"}) {
      if (n == 0xFF) found = found || r.events.count(key) != 0;
      else found = found || r.events.count(std::string(key) + ":" + std::to_string(n)) != 0 ||
                   r.events.count(std::string(key) + ":0") != 0;
    }
    if (!found) violation("expected an NMT reset" + (n != 0xFF ? " for node " + std::to_string(n) : std::string()) +
                          ": not in the capture");
  }
  for (const auto& [n, st] : X.state)
    for (auto i : nodes_of(n))
      if (!dr[i].states_seen.count(st)) violation(drive_name(i) + ": never reported " + st);
  for (const auto& [n, st] : X.final_state)
    for (auto i : nodes_of(n)) {
      const std::string last = dr[i].sw_known ? state_of(dr[i].sw) : "no statusword";
      if (last != st) {
        std::string msg = drive_name(i);
        msg += ": last state ";
        msg += last;
        msg += ", expected ";
        msg += st;
        violation(msg);
      }
    }
  for (const auto& [n, m] : X.mode)
    for (auto i : nodes_of(n))
      if (!dr[i].modes_written.count(m)) violation(drive_name(i) + ": mode " + std::to_string(m) + " never written to 0x6060");
  for (auto n : X.fault_reset)
    for (auto i : nodes_of(n))
      if (!dr[i].fault_reset) violation(drive_name(i) + ": no fault reset (controlword bit 7 rising edge)");
  for (auto n : X.hb_loss) {
    bool found = false;
    for (const auto& s : r.notes)
      found = found || s.rfind("node " + std::to_string(n) + ": heartbeat lost", 0) == 0;
    if (!found) violation("node " + std::to_string(n) + ": no heartbeat loss in the capture");
  }
  for (const auto& [n, index, code] : X.sdo_abort) {
    bool found = false;
    for (auto i : nodes_of(n))
      for (const auto& [ix, sub, c] : dr[i].aborts) found = found || (ix == index && c == code);
    if (!found)
      violation("node " + std::to_string(n) + ": no SDO abort " + hex(code, 8) + " on " + hex(index, 4) + " in the capture");
  }
  for (const auto& w : X.sdo_write)
    for (auto i : nodes_of(w.node)) {
      const std::uint8_t node = dr[i].L->node;
      bool found = false;
      std::string seen;
      for (const auto& x : r.sdo_transfers) {
        if (x.node != node || x.upload || x.index != w.index || x.sub != w.sub) continue;
        if (!w.text.empty()) {
          found = found || std::string(x.bytes.begin(), x.bytes.end()) == w.text;
        } else if (x.bytes.size() <= 8) {
          std::uint64_t v = 0;
          for (std::size_t k = 0; k < x.bytes.size(); ++k) v |= static_cast<std::uint64_t>(x.bytes[k]) << (8 * k);
          found = found || v == w.value;
        }
        seen += " [" + hex_bytes(x.bytes) + "]";
      }
      if (!found)
        violation(drive_name(i) + ": no acknowledged SDO write of " + hex(w.index, 4) + ":" + hex(w.sub, 2).substr(2) +
                  " = " + (w.text.empty() ? num(static_cast<double>(w.value)) : "\"" + w.text + "\"") +
                  (seen.empty() ? " (none of that object)" : " (written:" + seen + ")"));
    }
  for (const auto& [n, index, sub] : X.sdo_read)
    for (auto i : nodes_of(n)) {
      bool found = false;
      for (const auto& x : r.sdo_transfers) found = found || (x.node == dr[i].L->node && x.upload && x.index == index && x.sub == sub);
      if (!found)
        violation(drive_name(i) + ": no completed SDO read of " + hex(index, 4) + ":" + hex(sub, 2).substr(2));
    }
  for (const auto& [n, index] : X.sdo_timeout) {
    bool found = false;
    for (auto i : nodes_of(n))
      for (const auto& [ix, sub] : dr[i].timeouts) found = found || ix == index;
    if (!found) violation("node " + std::to_string(n) + ": no unanswered SDO request on " + hex(index, 4));
  }
  for (const auto& [n, states] : X.sdo_state)
    for (auto i : nodes_of(n)) {
      if (!dr[i].sdo_sw_known) {
        violation(drive_name(i) + ": no SDO upload response of the statusword 0x6041 in the capture");
        continue;
      }
      const std::string st = state_of(dr[i].sdo_sw);
      if (std::find(states.begin(), states.end(), st) == states.end()) {
        std::string list;
        for (const auto& s2 : states) {
          if (!list.empty()) list += " or ";
          list += s2;
        }
        std::string msg = drive_name(i);
        msg += ": statusword by SDO ";
        msg += hex(dr[i].sdo_sw, 4);
        msg += " shows ";
        msg += st;
        msg += ", expected ";
        msg += list;
        violation(msg);
      }
    }
  if (X.min_cycles > 0 && r.enabled_cycles < static_cast<std::uint64_t>(X.min_cycles))
    violation(std::to_string(r.enabled_cycles) + " SYNC cycles with every drive enabled, expected at least " +
              std::to_string(X.min_cycles));
  if (X.strict) {
    for (const auto& [id, n] : r.unknown)
      violation("unknown identifier " + ((id & 0x80000000U) ? hex(id & 0x1FFFFFFFU, 8) : hex(id, 3)) + " (" +
                std::to_string(n) + " frames)");
    if (r.malformed > 0) violation(std::to_string(r.malformed) + " malformed frames on configured identifiers");
  }
  if (r.bad_lines > 0) violation(std::to_string(r.bad_lines) + " lines that are not candump frames");
  return r;
}

// ---------------------------------------------------------------- output

void print_summary(std::ostream& os, const Result& r, const Layout& L) {
  (void)L;
  os << "delta-capture: " << r.frames << " frames over " << fixed(r.t1 - r.t0, 6) << " s, " << r.syncs << " SYNC, "
     << r.rpdos << " RPDO, " << r.tpdos << " TPDO, " << r.error_frames << " error frames\n";
  os << "frames per COB-ID:\n";
  for (const auto& [id, n] : r.per_id)
    os << "  " << ((id & 0x80000000U) ? hex(id & 0x1FFFFFFFU, 8) : hex(id, 3)) << "  " << n << "\n";
  os << "bus load over the capture: " << fixed(100 * r.busload_worst, 2) << " % (worst-case stuffing), "
     << fixed(100 * r.busload_actual, 2) << " % (the frames' own stuff bits), " << fixed(100 * r.busload_plain, 2)
     << " % (no stuffing)\n";
  if (r.syncs >= 2)
    os << "per SYNC period (first to last SYNC): " << fixed(100 * r.cycle_load_worst, 2) << " % worst case, "
       << fixed(100 * r.cycle_load_plain, 2) << " % without stuffing, " << fixed(r.frames_per_cycle, 3)
       << " frames, " << fixed(r.cycle_bits_worst, 1) << " bits (worst case)\n";
  os << "events (first .. last, s after the first frame):\n";
  for (const auto& [k, s] : r.events) {
    if (k.find(':') != std::string::npos) continue;
    os << "  " << k << ": " << s.count << "  " << fixed(s.first - r.t0, 6) << " .. " << fixed(s.last - r.t0, 6) << "\n";
  }
  for (const auto& n : r.notes) os << "  " << n << "\n";
  if (!r.unknown.empty()) {
    os << "unknown identifiers:";
    for (const auto& [id, n] : r.unknown)
      os << " " << ((id & 0x80000000U) ? hex(id & 0x1FFFFFFFU, 8) : hex(id, 3)) << "(" << n << ")";
    os << "\n";
  }
  if (r.window.found) {
    const auto& w = r.window;
    os << "streaming window (" << w.cycles << " SYNC cycles, " << fixed(w.t_a - r.t0, 6) << " .. "
       << fixed(w.t_z - r.t0, 6) << " s): " << fixed(1e6 * w.busy_worst_s, 1) << " us per cycle ("
       << fixed(100 * w.load_worst, 2) << " % of the configured period, worst-case stuffing), "
       << fixed(w.frames, 3) << " frames per cycle: SYNC " << fixed(w.sync, 3) << ", PDO " << fixed(w.pdo, 3)
       << ", heartbeat " << fixed(w.heartbeat, 3) << " (per configured period), other " << fixed(w.other, 3) << "\n";
    os << "  per COB-ID:";
    for (const auto& [id, n] : w.per_id)
      os << " " << ((id & 0x80000000U) ? hex(id & 0x1FFFFFFFU, 8) : hex(id, 3)) << "=" << fixed(n, 4);
    os << "\n";
  }
  if (r.event_rpdos > 0)
    os << "event-driven RPDOs: " << r.event_rpdos << " frames, at least " << r.event_rpdo_min_cycles
       << " of the master's cycles apart (at least " << r.event_rpdo_min_syncs << " SYNCs, "
       << fixed(r.event_rpdo_min_ms, 3) << " ms)\n";
  if (r.event_found)
    os << "stop event at " << fixed(r.event_t - r.t0, 6) << " s; safe state "
       << (r.safe_t >= 0 ? "at " + fixed(r.safe_t - r.t0, 6) + " s, " + std::to_string(r.safe_state_cycles) + " SYNC cycles later"
                         : std::string("never reached"))
       << "\n";
  for (const auto& v : r.violations) os << "VIOLATION: " << v << "\n";
}

void print_machine(std::ostream& os, const Result& r) {
  auto kv = [&](const char* k, const std::string& v) { os << "CAPTURE\t" << k << "\t" << v << "\n"; };
  kv("frames", std::to_string(r.frames));
  kv("reordered_frames", std::to_string(r.reordered));
  kv("duration_s", fixed(r.t1 - r.t0, 6));
  kv("syncs", std::to_string(r.syncs));
  kv("event_rpdos", std::to_string(r.event_rpdos));
  kv("event_rpdo_min_cycles", std::to_string(r.event_rpdo_min_cycles));
  kv("event_rpdo_min_syncs", std::to_string(r.event_rpdo_min_syncs));
  kv("event_rpdo_min_ms", fixed(r.event_rpdo_min_ms, 3));
  kv("rpdos", std::to_string(r.rpdos));
  kv("tpdos", std::to_string(r.tpdos));
  kv("setpoints", std::to_string(r.setpoints));
  kv("enabled_cycles", std::to_string(r.enabled_cycles));
  kv("error_frames", std::to_string(r.error_frames));
  kv("malformed", std::to_string(r.malformed));
  std::uint64_t unk = 0;
  for (const auto& [id, n] : r.unknown) unk += n;
  kv("unknown_frames", std::to_string(unk));
  kv("busload_pct", num(100 * r.busload_worst));
  kv("busload_actual_pct", num(100 * r.busload_actual));
  kv("busload_nostuff_pct", num(100 * r.busload_plain));
  kv("cycle_load_pct", num(100 * r.cycle_load_worst));
  kv("cycle_load_nostuff_pct", num(100 * r.cycle_load_plain));
  kv("frames_per_cycle", num(r.frames_per_cycle));
  kv("cycle_busy_us", num(1e6 * r.cycle_busy_worst_s));
  kv("cycle_bits", num(r.cycle_bits_worst));
  for (const char* k : {"emcy", "hb_loss", "master_loss", "sdo_abort", "sdo_timeout", "fault_reset", "enable",
                        "quick_stop_or_disable", "sdo_statusword"}) {
    const auto it = r.events.find(k);
    kv((std::string(k) + "_count").c_str(), std::to_string(it == r.events.end() ? 0 : it->second.count));
    if (it != r.events.end()) kv((std::string(k) + "_first_s").c_str(), fixed(it->second.first - r.t0, 6));
  }
  if (r.event_found) kv("event_s", fixed(r.event_t - r.t0, 6));
  kv("safe_state_cycles", std::to_string(r.safe_state_cycles));
  if (r.safe_t >= 0) kv("safe_state_s", fixed(r.safe_t - r.event_t, 6));
  kv("unsafe_frames", std::to_string(r.unsafe_frames));
  kv("hold_max_rad", num(r.hold_max_rad));
  kv("hold_cycles", std::to_string(r.hold_cycles));
  if (r.window.found) {
    const auto& w = r.window;
    kv("window_cycles", std::to_string(w.cycles));
    kv("window_start_s", fixed(w.t_a - r.t0, 6));
    kv("window_end_s", fixed(w.t_z - r.t0, 6));
    kv("window_cycle_busy_us", num(1e6 * w.busy_worst_s));
    kv("window_cycle_load_pct", num(100 * w.load_worst));
    kv("window_cycle_bits", num(w.bits_worst));
    kv("window_frames_per_cycle", num(w.frames));
    kv("window_sync_per_cycle", num(w.sync));
    kv("window_pdo_per_cycle", num(w.pdo));
    kv("window_heartbeat_per_cycle", num(w.heartbeat));
    kv("window_other_per_cycle", num(w.other));
    kv("window_event_pdo_per_cycle", num(w.event_pdo));
  }
  kv("violations", std::to_string(r.violations.size()));
}

}  // namespace delta::capture
