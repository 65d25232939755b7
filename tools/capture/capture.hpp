#pragma once
// delta-capture: what crossed a CAN bus, from a can-utils candump log, decoded by explicit
// byte offsets (independent of the master's codecs), and the safety invariants a
// scenario expects of it.
//
// Input: `candump -l` / `candump -L` lines
//   (1690000000.123456) vcan0 201#0F00A0860100          classic, 3 hex digits = 11-bit id
//   (1690000000.123456) vcan0 12345678#00               8 hex digits = 29-bit id
//   (1690000000.123456) vcan0 20000004#0000000000000000  8 digits with 0x20000000 = error frame
//   (1690000000.123456) vcan0 181##1400502000000        CAN FD: '##', one hex digit of flags
//                                                       (1 = BRS, 2 = ESI), then the data
//   (1690000000.123456) vcan0 201#R  /  201#R6          remote frame (optional DLC)
// A classic frame may carry a trailing `_D` (raw DLC 9..F); it is ignored.
//
// Layout: what the node's YAML (the deltactd config) says: node ids, the PDO mappings
// (entries in order, packed from bit 0, little-endian: each field's byte offset is the sum
// of the lengths before it), unit scaling and the limits. The rated torque of a drive
// whose configuration leaves it to the drive is taken from the SDO upload response of
// 0x6076 in the capture.
//
// Units of the decoded setpoints (joint side, the model's convention q > 0 = crank down):
//   q   [rad]   = counts / (d G c / 2 pi) + q0
//   qd  [rad/s] = velocity units / (d G c / 2 pi * velocity_units_per_count_s)
//   tau [N m]   = per mille * reference [mN m] * 1e-6 * G * d
//
// Bus time per frame (bits, 11-bit identifier; see capture.cpp for the field lists):
//   classic  47 + 8n bits, worst-case stuffing + floor((34 + 8n - 1) / 4),
//            the exact stuff bits of the frame's bit stream (CRC-15 computed) as "actual"
//   CAN FD   nominal and data-phase bits as in ISO 11898-1:2015 (BRS: data phase at the
//            data rate); "actual" = worst case for FD frames (the stuff pattern of the FD
//            CRC region is not reproduced)
//
// Not real-time code: allocates, throws std::runtime_error on unreadable input.
#include <array>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "delta/canopen/master.hpp"
#include "delta/node/config.hpp"

namespace delta::capture {

// ---------------------------------------------------------------- frames

struct Frame {
  double t = 0.0;          ///< candump time stamp [s]
  std::int64_t t_us = 0;   ///< the same in whole microseconds (exact differences)
  std::uint32_t id = 0;    ///< identifier (without flag bits); error class for error frames
  bool ext = false;        ///< 29-bit identifier
  bool rtr = false;
  bool err = false;        ///< error frame (controller / bus error report, not a bus frame)
  bool fd = false;
  bool brs = false;        ///< FD bit-rate switch
  std::uint8_t len = 0;    ///< data bytes
  std::array<std::uint8_t, 64> data{};
};

/// Parses one candump line; false (with the reason in `why`) for anything else. Blank
/// lines and lines starting with '#' give false with an empty reason.
bool parse_line(std::string_view line, Frame& f, std::string* why = nullptr);

// ---------------------------------------------------------------- bus time

struct Bits {
  double nominal = 0;  ///< bits at the nominal (arbitration) rate
  double data = 0;     ///< bits at the FD data rate (BRS frames only)
};
/// Bits on the wire of one frame: without stuff bits, with the worst-case number, and
/// with the frame's own stuff bits (classic frames; FD: the worst case).
struct FrameBits {
  Bits plain, worst, actual;
};
FrameBits frame_bits(const Frame& f);

// ---------------------------------------------------------------- layout

/// One mapped field of a PDO as the capture decodes it.
struct Field {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  unsigned offset = 0;  ///< bytes from the start of the payload
  unsigned bytes = 0;
};
struct Pdo {
  std::uint32_t cob_id = 0;
  unsigned length = 0;  ///< mapped bytes
  bool event = false;           ///< event-driven (transmission 254/255)
  unsigned inhibit_cycles = 0;  ///< RPDO: cycles the master keeps between two of its frames
  std::vector<Field> fields;
  [[nodiscard]] const Field* find(std::uint16_t index) const;
};

struct DriveLayout {
  std::uint8_t node = 0;
  std::int8_t mode = 8;  ///< 8 CSP, 9 CSV, 10 CST
  std::string name;
  double gear = 1.0, counts_per_rev = 131072.0, zero_offset = 0.0, vel_units = 1.0;
  int direction = 1;
  double rated_mNm = 0.0;         ///< 0: from 0x6076 in the capture
  double offset_ref_mNm = 0.0;    ///< 0x60B2 reference; 0 = rated
  double q_min = 0, q_max = 0, qd_max = 0, tau_max = 0;  ///< limits (joint side, SI)
  double heartbeat_timeout_s = 0;  ///< master's watch of this drive's heartbeat
  double consumer_s = 0;           ///< this drive's watch of the master's heartbeat (0x1016)
  std::vector<Pdo> rpdo, tpdo;     ///< enabled PDOs
};

struct Layout {
  std::uint8_t master_id = 127;
  double period_s = 0.004;
  double master_heartbeat_s = 0.1;
  double sdo_timeout_s = 0.1;
  bool fd = false;
  double nominal_bps = 1e6, data_bps = 0;
  std::vector<DriveLayout> drives;
  std::uint32_t pose_base_id = 0;  ///< interpolator frames (bus pose input), 0 = none
  unsigned pose_frames = 0;
};
/// The capture's view of a node configuration (ids, PDOs, scaling, limits, time-outs).
Layout layout_from(const node::NodeConfig& c);

// ---------------------------------------------------------------- checks

/// An instant in the capture: the first occurrence of an event kind, or a time.
struct EventSpec {
  enum class Kind : std::uint8_t {
    Time,            ///< t=SEC after the first frame
    Emcy,            ///< first EMCY with a non-zero code (of `node`, 0 = any)
    HeartbeatLoss,   ///< a drive's heartbeat missing past the master's time-out
    MasterLoss,      ///< the master's heartbeat missing past a drive's consumer time
    NmtStop,         ///< first NMT stop command
    NmtReset,        ///< first NMT reset node / communication after the first NMT start
    QuickStop,       ///< first RPDO with a quick-stop or disable controlword after enable
  };
  Kind kind = Kind::Time;
  std::uint8_t node = 0;
  double t = 0.0;
};
/// "t=1.25", "emcy", "emcy:3", "hb-loss", "hb-loss:4", "master-loss", "nmt-stop",
/// "nmt-reset", "quick-stop". nullopt for anything else.
std::optional<EventSpec> parse_event(std::string_view s);

enum class Nmt : std::uint8_t { Start, Stop, PreOp, ResetNode, ResetComm };

struct Expect {
  std::optional<EventSpec> stopped_after;  ///< no enable / move setpoint after it (+ grace)
  int safe_within = -1;                    ///< SYNC cycles from the event to the safe state; -1 = not checked
  std::vector<std::pair<std::uint8_t, std::uint16_t>> emcy;       ///< node (0 any), code
  bool no_emcy = false;                                           ///< no EMCY with a code other than `allowed_emcy`
  std::vector<std::uint16_t> allowed_emcy;
  std::vector<std::pair<Nmt, std::uint8_t>> nmt;                  ///< command, node (0xFF any)
  std::vector<std::uint8_t> nmt_any_reset;                        ///< reset node or communication, node (0xFF any)
  std::vector<std::pair<std::uint8_t, std::string>> state;        ///< node (0 all), state seen
  std::vector<std::pair<std::uint8_t, std::string>> final_state;  ///< node (0 all), last state
  std::vector<std::pair<std::uint8_t, std::int8_t>> mode;         ///< node (0 all), 0x6060 written
  std::vector<std::uint8_t> fault_reset;                          ///< node (0 all): rising edge of bit 7
  std::vector<std::uint8_t> hb_loss;                              ///< node: heartbeat loss in the capture
  std::vector<std::tuple<std::uint8_t, std::uint16_t, std::uint32_t>> sdo_abort;  ///< node, index, code
  std::vector<std::pair<std::uint8_t, std::uint16_t>> sdo_timeout;                ///< node, index
  /// An SDO download of index:sub that the drive acknowledged (expedited or segmented,
  /// reassembled from the capture): with the bytes of `text`, or (text empty) whose bytes
  /// read as a little-endian integer are `value`.
  struct SdoWriteExpect {
    std::uint8_t node = 0;  ///< 0: all drives
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::string text;
    std::uint64_t value = 0;
  };
  std::vector<SdoWriteExpect> sdo_write;
  /// node (0 all), index, sub: an SDO upload of index:sub that completed (expedited or segmented)
  std::vector<std::tuple<std::uint8_t, std::uint16_t, std::uint8_t>> sdo_read;
  bool no_enable = false;  ///< no controlword with enable operation at all
  int min_cycles = 0;      ///< at least this many SYNCs with every drive enabled
  bool strict = false;     ///< unknown identifiers and malformed frames are violations
  /// node (0 all), states: the drive's last SDO upload response of its statusword 0x6041
  /// shows one of them (e.g. read by a test after the master is gone and no PDO flows)
  std::vector<std::pair<std::uint8_t, std::vector<std::string>>> sdo_state;
  /// >= 0: after the stop event plus the grace of --expect-safe-within cycles, every CSP
  /// target position stays within this many rad (joint side) of the drive's first target
  /// after the grace: the axis is held, not moved (-1: not checked)
  double hold_tolerance_rad = -1.0;
  /// >= 0: the streaming window for the bus load: SYNCs while every drive reported
  /// operation enabled, from this many SYNCs after the first such SYNC to the last SYNC of
  /// that run before the node sent a controlword other than enable operation (-1: no window)
  int window_skip = -1;
  /// >= 0 (s after the first frame, to the microsecond): the hold count starts here, a SYNC
  /// at this instant being its first cycle (Result::hold_cycles)
  double hold_from_s = -1.0;
  /// >= 0 (s after the first frame): RPDOs from here on are not looked at by the hold count
  /// (e.g. a test's end marker, before the node's own shutdown changes its controlwords)
  double hold_end_s = -1.0;
  /// >= 0: the setpoints are held within this many SYNC cycles of hold_from_s: no RPDO's
  /// payload changes later than that (before hold_end_s); needs hold_from_s (-1: not checked)
  int hold_within = -1;
  /// EMCY codes with which a drive reports its own safe reaction, e.g. 0x8130 (heartbeat /
  /// life guard error: the drive quick-stops by itself, and no TPDO may show its state any
  /// more). From the stop event on, such an EMCY makes the drive safe; before the event it
  /// is a violation (the drive reacted to a loss that had not happened).
  std::vector<std::uint16_t> safe_on_emcy;
};

/// First and last time of an event kind, and how often.
struct Seen {
  double first = 0, last = 0;
  std::uint64_t count = 0;
  void add(double t) {
    if (count++ == 0) first = t;
    last = t;
  }
};

struct Result {
  std::uint64_t lines = 0, frames = 0, bad_lines = 0, error_frames = 0;
  /// Frames the log has after a frame with a later kernel time stamp; analyze() reads
  /// the frames sorted by their stamps (stable), so these are checked in time order.
  std::uint64_t reordered = 0;
  double t0 = 0, t1 = 0;                        ///< first and last frame time
  std::int64_t t0_us = 0, t1_us = 0;
  std::map<std::uint32_t, std::uint64_t> per_id;  ///< frames per COB-ID (ext ids with bit 31)
  std::map<std::string, Seen> events;           ///< by kind name ("sync", "emcy", "rpdo", ...)
  std::map<std::uint32_t, std::uint64_t> unknown;  ///< identifiers not in the layout
  std::uint64_t malformed = 0;                  ///< configured PDO ids with a wrong length / RTR / FD flag
  // bus time
  double busy_plain_s = 0, busy_worst_s = 0, busy_actual_s = 0;
  double busload_plain = 0, busload_worst = 0, busload_actual = 0;  ///< over [t0, t1]
  /// Over the streaming window (first to last SYNC), per SYNC period.
  double cycle_load_plain = 0, cycle_load_worst = 0, cycle_bits_worst = 0, frames_per_cycle = 0;
  /// Bus time of one cycle, worst-case stuffing: per-SYNC frames per SYNC interval plus
  /// heartbeats per configured period (comparable with the node's computed budget).
  double cycle_busy_worst_s = 0;
  /// The streaming window (Expect::window_skip): SYNC cycles in it, its edges, and the
  /// same per-cycle figures as above over it (heartbeats per configured period), plus the
  /// frames per cycle by kind (SYNC, PDO, heartbeat / boot-up, anything else).
  struct Window {
    bool found = false;
    std::uint64_t cycles = 0;
    double t_a = 0, t_z = 0;
    double busy_worst_s = 0, bits_worst = 0, frames = 0, load_worst = 0;
    double sync = 0, pdo = 0, heartbeat = 0, other = 0;
    double event_pdo = 0;  ///< of `pdo`: event-driven RPDOs
    std::map<std::uint32_t, double> per_id;  ///< frames per cycle (heartbeats: per configured period)
  } window;
  std::uint64_t syncs = 0;
  std::uint64_t rpdos = 0, tpdos = 0, setpoints = 0;
  /// Event-driven RPDOs: frames, and the fewest of the master's cycles between two frames
  /// of one PDO (the drive's synchronous RPDO frames between them; SYNCs where the drive has
  /// no synchronous RPDO); -1: no two frames of one PDO. Fewer than its inhibit cycles is
  /// a violation. Also the fewest SYNCs and milliseconds between two frames of one PDO
  /// (SYNCs fewer than cycles: the master served SYNCs that had queued, back to back).
  std::uint64_t event_rpdos = 0;
  long event_rpdo_min_cycles = -1;
  long event_rpdo_min_syncs = -1;
  double event_rpdo_min_ms = -1;
  std::uint64_t enabled_cycles = 0;  ///< SYNCs while every drive reported operation enabled
  // the stop
  bool event_found = false;
  double event_t = 0;
  double safe_t = -1;          ///< all drives safe (not enabled, or commanded so)
  int safe_state_cycles = -1;  ///< SYNCs after the event up to the safe instant
  std::uint64_t unsafe_frames = 0;
  double hold_max_rad = 0;     ///< largest CSP target excursion after the grace (hold check)
  /// SYNC cycles after Expect::hold_from_s up to the last change of any RPDO's payload
  /// (before Expect::hold_end_s): from then on every drive's setpoints repeat unchanged.
  /// -1 if none changed after hold_from_s (or no hold_from_s).
  int hold_cycles = -1;
  /// SDO transfers that completed, in order, per node: index, sub, upload, the bytes.
  struct SdoTransfer {
    std::uint8_t node = 0;
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    bool upload = false;
    bool segmented = false;
    std::vector<std::uint8_t> bytes;
    double t = 0;
  };
  std::vector<SdoTransfer> sdo_transfers;
  std::vector<std::string> violations;  ///< one line each
  std::vector<std::string> notes;       ///< decoded events worth a line (EMCY, SDO aborts, ...)
};

/// Reads `in` (candump text) against `layout` and checks `expect`.
Result analyze(std::istream& in, const Layout& layout, const Expect& expect);

/// The human summary and the machine-readable lines (CAPTURE\tkey\tvalue).
void print_summary(std::ostream& os, const Result& r, const Layout& layout);
void print_machine(std::ostream& os, const Result& r);

/// CiA 402 state name of a statusword ("operation_enabled", "quick_stop_active", ...).
const char* state_of(std::uint16_t sw);

}  // namespace delta::capture
