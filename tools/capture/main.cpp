// delta-capture: checks a candump log of a CANopen bus against the node's configuration
// (see capture.hpp for the decoding). Exit status: 0 every invariant and expectation
// holds, 1 violations (one line each, "VIOLATION: ..."), 2 bad usage or unreadable input.
#include <CLI/CLI.hpp>

#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "capture.hpp"
#include "delta/config/parse_number.hpp"
#include "delta/config/trajectory_csv.hpp"

using namespace delta;

namespace {

unsigned long number(const std::string& s, const std::string& opt) {
  unsigned long v = 0;
  if (!delta::config::parse_unsigned(s, v)) throw CLI::ValidationError(opt, "not a number: '" + s + "'");
  return v;
}

/// NODE: 1..127, or "all" / "any" (0).
std::uint8_t node_arg(const std::string& s, const std::string& opt) {
  if (s == "all" || s == "any") return 0;
  const auto v = number(s, opt);
  if (v < 1 || v > 127) throw CLI::ValidationError(opt, "node id 1..127 or all: '" + s + "'");
  return static_cast<std::uint8_t>(v);
}

const char* kStates[] = {"not_ready_to_switch_on", "switch_on_disabled", "ready_to_switch_on", "switched_on",
                         "operation_enabled", "quick_stop_active", "fault_reaction_active", "fault"};

std::string state_arg(const std::string& s, const std::string& opt) {
  for (const char* k : kStates)
    if (s == k) return s;
  throw CLI::ValidationError(opt, "unknown state '" + s + "' (operation_enabled, quick_stop_active, fault, "
                                  "switch_on_disabled, ready_to_switch_on, switched_on, ...)");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "delta-capture: decode a candump log (candump -l / -L) of the robot's CANopen bus with the node's YAML\n"
      "configuration, independently of the master's codecs, print what crossed the bus (frames per COB-ID,\n"
      "bus load, first/last time of each event kind, EMCY, SDO aborts, states) and check the safety\n"
      "invariants: every setpoint within the configured joint, velocity and torque limits (and off the\n"
      "integer rails), and what the scenario expects. Machine-readable lines: CAPTURE<TAB>key<TAB>value.\n"
      "Exit status 0 ok, 1 violations (one VIOLATION line each), 2 bad usage or input.\n"
      "EVENT for --stopped-after: t=SEC (after the first frame) | emcy[:NODE] (first EMCY with a non-zero\n"
      "code) | hb-loss[:NODE] (a drive's heartbeat missing past the master's time-out) | master-loss (the\n"
      "master's heartbeat missing past the drives' consumer time) | nmt-stop | nmt-reset (after the first\n"
      "NMT start) | quick-stop (first quick-stop / disable controlword after an enable).\n"
      "NODE: a node id, or all (any)."};
  std::string log_path, config_path, stopped_after;
  std::vector<std::string> sdo_state;
  std::vector<std::string> emcy, nmt, state, final_state, mode, fault_reset, sdo_abort, sdo_timeout, allow_emcy;
  std::vector<std::string> sdo_write, sdo_read;
  std::vector<unsigned> hb_loss;
  capture::Expect X;
  double bitrate = 0, data_bitrate = 0;
  bool quiet = false;
  app.add_option("log", log_path, "candump log file, - for standard input")->required();
  app.add_option("--config", config_path, "the node's YAML configuration (deltactd --config)")->required();
  app.add_option("--stopped-after", stopped_after,
                 "EVENT: from it (plus --expect-safe-within cycles) no controlword enables operation and no "
                 "velocity / torque setpoint is non-zero, and every drive reaches a safe state");
  app.add_option("--expect-safe-within", X.safe_within,
                 "N: every drive safe (statusword not operation enabled, or a controlword without enable "
                 "operation) within N SYNC cycles of the event")->check(CLI::NonNegativeNumber);
  app.add_option("--expect-emcy", emcy, "NODE:CODE an EMCY with CODE (hex 0x...) from NODE");
  app.add_flag("--expect-no-emcy", X.no_emcy, "no EMCY with a non-zero code (except --allow-emcy)");
  app.add_option("--allow-emcy", allow_emcy, "CODE tolerated by --expect-no-emcy (e.g. 0x8210 PDO length)");
  app.add_option("--expect-nmt", nmt, "CMD[:NODE] an NMT command start|stop|preop|reset|reset-node|reset-comm "
                                      "(to NODE or to all; reset = either reset)");
  app.add_option("--expect-state", state, "NODE:STATE the drive's statusword showed STATE (operation_enabled, ...)");
  app.add_option("--expect-final-state", final_state, "NODE:STATE the drive's last statusword shows STATE");
  app.add_option("--expect-mode", mode, "NODE:csp|cst|csv the master wrote this mode to 0x6060");
  app.add_option("--expect-fault-reset", fault_reset, "NODE a fault reset (controlword bit 7 rising edge)");
  app.add_option("--expect-hb-loss", hb_loss, "NODE the drive's heartbeat stops for longer than the time-out");
  app.add_option("--expect-sdo-abort", sdo_abort, "NODE:INDEX:CODE the drive aborted an SDO transfer of INDEX");
  app.add_option("--expect-sdo-timeout", sdo_timeout, "NODE:INDEX an SDO request on INDEX was never answered");
  app.add_option("--expect-sdo-write", sdo_write,
                 "NODE:INDEX:SUB:VALUE the drive acknowledged an SDO write of INDEX:SUB with VALUE (an integer, "
                 "the bytes little-endian, or s=TEXT: those bytes; expedited or segmented)");
  app.add_option("--expect-sdo-read", sdo_read, "NODE:INDEX:SUB an SDO upload of INDEX:SUB completed");
  app.add_flag("--expect-no-enable", X.no_enable, "no controlword with enable operation at all");
  app.add_option("--min-enabled-cycles", X.min_cycles, "N at least N SYNCs with every drive in operation enabled");
  app.add_flag("--strict", X.strict, "unknown identifiers and malformed frames on configured ones are violations");
  app.add_option("--expect-sdo-state", sdo_state,
                 "NODE:STATE[,STATE...] the drive's last SDO upload response of its statusword 0x6041 "
                 "shows one of the states (e.g. read after the master is gone: quick_stop_active,switch_on_disabled)");
  app.add_option("--hold-tolerance", X.hold_tolerance_rad,
                 "RAD: after the --stopped-after event and its grace, every CSP target position stays within "
                 "RAD (joint side) of the drive's first target after the grace (the axis is held)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--hold-from", X.hold_from_s,
                 "SEC (after the first frame): count the SYNC cycles from here to the last change of any RPDO's "
                 "payload (CAPTURE hold_cycles; -1: none changed)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--hold-end", X.hold_end_s, "SEC: RPDOs from here on are not counted by --hold-from")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--expect-hold-within", X.hold_within,
                 "N: no RPDO payload changes later than N SYNC cycles after --hold-from (the node holds)")
      ->check(CLI::NonNegativeNumber);
  std::vector<std::string> safe_emcy;
  app.add_option("--safe-on-emcy", safe_emcy,
                 "CODE: an EMCY with CODE from a drive at or after the --stopped-after event makes it safe (its "
                 "own quick stop, e.g. 0x8130 on the master's heartbeat loss); before the event: a violation");
  app.add_option("--load-window", X.window_skip,
                 "SKIP: the bus load over the streaming window, the first run of SYNCs with every drive in "
                 "operation enabled, from SKIP SYNCs after its first one to its last one (CAPTURE window_* lines: "
                 "bus time per cycle with heartbeats per configured period, frames per cycle by kind)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--bitrate", bitrate, "nominal bit rate [bit/s] (default: bus.bitrate)");
  app.add_option("--data-bitrate", data_bitrate, "CAN FD data rate [bit/s] (default: bus.data_bitrate)");
  app.add_flag("-q,--quiet", quiet, "only the CAPTURE lines and the violations");
  capture::Layout L;
  try {
    app.parse(argc, argv);
    if (!stopped_after.empty()) {
      X.stopped_after = capture::parse_event(stopped_after);
      if (!X.stopped_after) throw CLI::ValidationError("--stopped-after", "unknown event '" + stopped_after + "'");
    } else if (X.safe_within >= 0) {
      throw CLI::ValidationError("--expect-safe-within", "needs --stopped-after");
    } else if (X.hold_tolerance_rad >= 0) {
      throw CLI::ValidationError("--hold-tolerance", "needs --stopped-after");
    } else if (!safe_emcy.empty()) {
      throw CLI::ValidationError("--safe-on-emcy", "needs --stopped-after");
    }
    if ((X.hold_within >= 0 || X.hold_end_s >= 0) && X.hold_from_s < 0)
      throw CLI::ValidationError("--expect-hold-within", "--expect-hold-within and --hold-end need --hold-from");
    for (const auto& e : safe_emcy) X.safe_on_emcy.push_back(static_cast<std::uint16_t>(number(e, "--safe-on-emcy")));
    for (const auto& e : sdo_state) {
      const auto v = config::split_fields(e, ':');
      if (v.size() != 2) throw CLI::ValidationError("--expect-sdo-state", "NODE:STATE[,STATE...]");
      std::vector<std::string> states;
      for (const auto& st : config::split_fields(v[1], ',')) states.push_back(state_arg(st, "--expect-sdo-state"));
      X.sdo_state.emplace_back(node_arg(v[0], "--expect-sdo-state"), states);
    }
    for (const auto& e : emcy) {
      const auto v = config::split_fields(e, ':');
      if (v.size() != 2) throw CLI::ValidationError("--expect-emcy", "NODE:CODE");
      X.emcy.emplace_back(node_arg(v[0], "--expect-emcy"), static_cast<std::uint16_t>(number(v[1], "--expect-emcy")));
    }
    for (const auto& e : allow_emcy) X.allowed_emcy.push_back(static_cast<std::uint16_t>(number(e, "--allow-emcy")));
    for (const auto& e : nmt) {
      const auto v = config::split_fields(e, ':');
      if (v.empty() || v.size() > 2) throw CLI::ValidationError("--expect-nmt", "CMD[:NODE]");
      const std::uint8_t n = v.size() == 2 ? node_arg(v[1], "--expect-nmt") : 0xFF;
      std::vector<capture::Nmt> cmds;
      if (v[0] == "start") cmds = {capture::Nmt::Start};
      else if (v[0] == "stop") cmds = {capture::Nmt::Stop};
      else if (v[0] == "preop") cmds = {capture::Nmt::PreOp};
      else if (v[0] == "reset-node") cmds = {capture::Nmt::ResetNode};
      else if (v[0] == "reset-comm") cmds = {capture::Nmt::ResetComm};
      else if (v[0] == "reset") cmds = {capture::Nmt::ResetNode};  // either: checked below
      else throw CLI::ValidationError("--expect-nmt", "start, stop, preop, reset, reset-node or reset-comm");
      if (v[0] == "reset") X.nmt_any_reset.push_back(n);
      else X.nmt.emplace_back(cmds.front(), n);
    }
    auto node_state = [&](const std::vector<std::string>& in, const char* opt,
                          std::vector<std::pair<std::uint8_t, std::string>>& out) {
      for (const auto& e : in) {
        const auto v = config::split_fields(e, ':');
        if (v.size() != 2) throw CLI::ValidationError(opt, "NODE:STATE");
        out.emplace_back(node_arg(v[0], opt), state_arg(v[1], opt));
      }
    };
    node_state(state, "--expect-state", X.state);
    node_state(final_state, "--expect-final-state", X.final_state);
    for (const auto& e : mode) {
      const auto v = config::split_fields(e, ':');
      if (v.size() != 2) throw CLI::ValidationError("--expect-mode", "NODE:csp|cst|csv");
      std::int8_t m = 0;
      if (v[1] == "csp") m = 8;
      else if (v[1] == "csv") m = 9;
      else if (v[1] == "cst") m = 10;
      else throw CLI::ValidationError("--expect-mode", "csp, csv or cst");
      X.mode.emplace_back(node_arg(v[0], "--expect-mode"), m);
    }
    for (const auto& e : fault_reset) X.fault_reset.push_back(node_arg(e, "--expect-fault-reset"));
    for (auto n : hb_loss) {
      if (n < 1 || n > 127) throw CLI::ValidationError("--expect-hb-loss", "node id 1..127");
      X.hb_loss.push_back(static_cast<std::uint8_t>(n));
    }
    for (const auto& e : sdo_abort) {
      const auto v = config::split_fields(e, ':');
      if (v.size() != 3) throw CLI::ValidationError("--expect-sdo-abort", "NODE:INDEX:CODE");
      X.sdo_abort.emplace_back(node_arg(v[0], "--expect-sdo-abort"),
                               static_cast<std::uint16_t>(number(v[1], "--expect-sdo-abort")),
                               static_cast<std::uint32_t>(number(v[2], "--expect-sdo-abort")));
    }
    for (const auto& e : sdo_timeout) {
      const auto v = config::split_fields(e, ':');
      if (v.size() != 2) throw CLI::ValidationError("--expect-sdo-timeout", "NODE:INDEX");
      X.sdo_timeout.emplace_back(node_arg(v[0], "--expect-sdo-timeout"),
                                 static_cast<std::uint16_t>(number(v[1], "--expect-sdo-timeout")));
    }
    for (const auto& e : sdo_write) {
      // NODE:INDEX:SUB:VALUE, the value (s=TEXT) may hold ':' itself
      std::size_t p = 0;
      std::vector<std::string> v;
      for (int k = 0; k < 3; ++k) {
        const std::size_t q = e.find(':', p);
        if (q == std::string::npos) throw CLI::ValidationError("--expect-sdo-write", "NODE:INDEX:SUB:VALUE");
        v.push_back(e.substr(p, q - p));
        p = q + 1;
      }
      capture::Expect::SdoWriteExpect w;
      w.node = node_arg(v[0], "--expect-sdo-write");
      w.index = static_cast<std::uint16_t>(number(v[1], "--expect-sdo-write"));
      w.sub = static_cast<std::uint8_t>(number(v[2], "--expect-sdo-write"));
      const std::string value = e.substr(p);
      if (value.rfind("s=", 0) == 0) {
        w.text = value.substr(2);
        if (w.text.empty()) throw CLI::ValidationError("--expect-sdo-write", "s=TEXT with at least one byte");
      } else {
        w.value = static_cast<std::uint64_t>(number(value, "--expect-sdo-write"));
      }
      X.sdo_write.push_back(w);
    }
    for (const auto& e : sdo_read) {
      const auto v = config::split_fields(e, ':');
      if (v.size() != 3) throw CLI::ValidationError("--expect-sdo-read", "NODE:INDEX:SUB");
      X.sdo_read.emplace_back(node_arg(v[0], "--expect-sdo-read"), static_cast<std::uint16_t>(number(v[1], "--expect-sdo-read")),
                              static_cast<std::uint8_t>(number(v[2], "--expect-sdo-read")));
    }
    L = capture::layout_from(node::load_node_config(config_path));
    if (bitrate > 0) L.nominal_bps = bitrate;
    if (data_bitrate > 0) L.data_bps = data_bitrate;
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "delta-capture: " << e.what() << "\n";
    return 2;
  }

  capture::Result r;
  try {
    if (log_path == "-") {
      r = capture::analyze(std::cin, L, X);
    } else {
      std::ifstream in(log_path);
      if (!in) {
        std::cerr << "delta-capture: " << log_path << ": cannot open\n";
        return 2;
      }
      r = capture::analyze(in, L, X);
    }
  } catch (const std::exception& e) {
    std::cerr << "delta-capture: " << log_path << ": " << e.what() << "\n";
    return 2;
  }
  if (quiet) {
    for (const auto& v : r.violations) std::cout << "VIOLATION: " << v << "\n";
  } else {
    capture::print_summary(std::cout, r, L);
  }
  capture::print_machine(std::cout, r);
  return r.violations.empty() ? 0 : 1;
}
