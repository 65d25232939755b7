// delta-sync: a lock-step SYNC clock for closed-loop runs on a (virtual) CAN bus, so that
// the cycle does not depend on how fast the machine is.
//
//   delta-sync --iface vcan0 --wait 0x181:6,0x182:6,...,0x201:6,0x202:6,...
//              [--period-us 4000] [--stall-ms 3000] [--lost-min-ms 0] [--lost-factor 4]
//              [--stall-cycles 1] [--min-cycle-us 0] [--free-wait] [--fd] [--quiet]
//
// It sends SYNC k+1 once every identifier of --wait has been seen on the bus after SYNC k:
// e.g. the four drives' TPDOs of cycle k, the interpolator's pose set and the node's RPDOs.
// ID:LEN counts a frame on ID only with LEN data bytes (a short foreign frame on a PDO's
// identifier does not end the cycle early); a bare ID counts any length. Drives in
// lock-step (delta-simdrive --lockstep) advance exactly one period per SYNC, so each cycle
// sees the same frames in the same order however slow the machine is (a TCG guest is
// 10-50x slower than real time).
//
// Before the first complete cycle (drives booting, PDOs not yet flowing) it sends SYNC
// freely, one per --period-us of wall-clock time, and so again after a stall. Once locked,
// a cycle whose frames do not all arrive within its bound is closed as lost (a frame lost
// on the line must not stop the clock): the next SYNC goes out at once and the clock stays
// locked; --stall-cycles lost cycles in a row are a stall (reported; free-running again).
// The bound is --stall-ms, or with --lost-min-ms > 0: --lost-factor times the longest of
// the last 64 complete cycles, at least --lost-min-ms, at most --stall-ms (cycle_gate.hpp).
// The defaults keep the first rule: the first incomplete cycle after 3 s is a stall.
// --min-cycle-us P: a complete cycle is closed no sooner than P after its SYNC, so a fast
// machine runs lock-step at most at the real rate (what is timed on the wall clock, the
// heartbeats and their time-outs, then comes no later in the trajectory than on a real
// bus); 0 (the default): as fast as the frames come.
// --free-wait: while free-running, the next SYNC also waits (at most --stall-ms) for the
// awaited frames that came in an earlier cycle: once the drives answer SYNC, the SYNCs
// before the lock come no faster than they answer (a lock-step drive set working through
// a queue of SYNCs would leave the node's SDO requests waiting behind them).
// SIGTERM or SIGINT ends it; on exit it prints its counts, and lines
// "SYNC<TAB>key<TAB>value" (syncs, complete, lost, stalls, wrong_length, complete_ms, lost_ms,
// missed_0xID).
// Exit status 0, or 1 if it could not open the bus, 2 on bad arguments.
#include <CLI/CLI.hpp>

#include <array>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "cycle_gate.hpp"
#include "delta/config/parse_number.hpp"
#include "delta/canopen/cia301.hpp"
#include "delta/io/socketcan.hpp"
#include "delta/rt/time.hpp"

namespace {

namespace ls = delta::lockstep;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

unsigned long number(const std::string& s, const std::string& what) {
  unsigned long v = 0;
  if (!delta::config::parse_unsigned(s, v)) throw std::invalid_argument(what + ": '" + s + "' is not a number");
  return v;
}

/// "ID[:LEN],..." with 11-bit ids and lengths 0..64.
std::vector<ls::WaitId> parse_ids(const std::string& s) {
  std::vector<ls::WaitId> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto colon = item.find(':');
    ls::WaitId w;
    const unsigned long id = number(item.substr(0, colon), "identifier");
    if (id > 0x7FF) throw std::invalid_argument("'" + item + "': an 11-bit identifier expected");
    w.id = static_cast<std::uint32_t>(id);
    if (colon != std::string::npos) {
      const unsigned long len = number(item.substr(colon + 1), "length");
      if (len > 64) throw std::invalid_argument("'" + item + "': a length of 0..64 bytes expected");
      w.len = static_cast<int>(len);
    }
    out.push_back(w);
  }
  if (out.empty() || out.size() > ls::CycleGate::kMaxIds) throw std::invalid_argument("1..64 identifiers expected");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"delta-sync: lock-step SYNC clock (next SYNC once the cycle's frames are all on the bus)"};
  std::string iface, wait_s;
  long period_us = 4000, stall_ms = 3000;
  double lost_min_ms = 0.0, lost_factor = 4.0;
  unsigned stall_cycles = 1;
  long min_cycle_us = 0;
  bool fd = false, quiet = false;
  app.add_option("--iface", iface, "CAN interface")->required();
  app.add_option("--wait", wait_s, "ID[:LEN] that must be seen after each SYNC (comma separated)")->required();
  app.add_option("--period-us", period_us, "free-running SYNC period before locking and after a stall [us]")
      ->capture_default_str()
      ->check(CLI::Range(100L, 1000000L));
  app.add_option("--stall-ms", stall_ms, "the longest a locked cycle waits for its frames [ms]")
      ->capture_default_str()
      ->check(CLI::Range(1L, 600000L));
  app.add_option("--lost-min-ms", lost_min_ms, "shortest bound of a locked cycle [ms]; 0: always --stall-ms")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 600000.0));
  app.add_option("--lost-factor", lost_factor, "bound = this x the longest of the last 64 complete cycles")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1000.0));
  app.add_option("--stall-cycles", stall_cycles, "lost cycles in a row that make a stall (free-running again)")
      ->capture_default_str()
      ->check(CLI::Range(1U, 1000000U));
  app.add_option("--min-cycle-us", min_cycle_us, "a complete cycle lasts at least this long [us]; 0: no pacing")
      ->capture_default_str()
      ->check(CLI::Range(0L, 1000000L));
  bool free_wait = false;
  app.add_flag("--free-wait", free_wait,
               "free-running: the next SYNC also waits for the awaited frames seen in earlier cycles (at most --stall-ms)");
  app.add_flag("--fd", fd, "CAN FD interface (accept FD frames)");
  app.add_flag("--quiet", quiet, "no message on lock and stall");
  CLI11_PARSE(app, argc, argv);
  std::vector<ls::WaitId> ids;
  try {
    ids = parse_ids(wait_s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "delta-sync: --wait: %s\n", e.what());
    return 2;
  }

  delta::io::SocketCanOptions opt;
  opt.interface = iface;
  opt.fd = fd;
  std::string err;
  auto bus = delta::io::SocketCanTransport::open(opt, err);
  if (!bus) {
    std::fprintf(stderr, "delta-sync: %s\n", err.c_str());
    return 1;
  }
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);

  ls::GateOptions go;
  go.free_period_ns = period_us * 1000;
  go.stall_ns = stall_ms * 1'000'000;
  go.lost_min_ns = static_cast<std::int64_t>(lost_min_ms * 1e6);
  go.lost_factor = lost_factor;
  go.stall_cycles = stall_cycles;
  go.min_cycle_ns = min_cycle_us * 1000;
  go.free_wait = free_wait;
  ls::CycleGate gate(ids, go);
  const delta::canopen::CanFrame sync = delta::canopen::make_sync();
  std::uint64_t send_fail = 0;
  std::array<delta::canopen::CanFrame, 64> rx{};

  auto send_sync = [&] {
    if (bus->send(sync) != delta::io::SendResult::Ok) ++send_fail;
    gate.start(delta::rt::now_ns());
  };
  send_sync();
  while (!g_stop.load()) {
    const std::int64_t now = delta::rt::now_ns();
    const ls::Verdict v = gate.poll(now);
    if (v == ls::Verdict::Wait) {
      bus->wait_readable(gate.deadline() - now);
      for (;;) {
        const std::size_t n = bus->receive(rx.data(), rx.size());
        for (std::size_t k = 0; k < n; ++k) gate.on_frame(rx[k]);
        if (n < rx.size()) break;
      }
      continue;
    }
    if (!quiet && v == ls::Verdict::Locked)
      std::fprintf(stderr, "delta-sync: locked at SYNC %llu\n", static_cast<unsigned long long>(gate.counts().cycles));
    if (!quiet && v == ls::Verdict::Stall)
      std::fprintf(stderr, "delta-sync: stall after SYNC %llu (%zu of %zu frames missing): free-running\n",
                   static_cast<unsigned long long>(gate.counts().cycles), gate.missing(), gate.size());
    send_sync();
  }
  const ls::GateCounts& c = gate.counts();
  std::printf("delta-sync: %llu SYNC sent, %llu lock-step cycles, %llu lost cycles, %llu locks, %llu stalls, "
              "%llu frames of another length, %llu send failures, longest locked cycle %.3f ms, bound %.3f ms; "
              "%.3f s in complete and %.3f s in lost locked cycles\n",
              static_cast<unsigned long long>(c.cycles), static_cast<unsigned long long>(c.complete),
              static_cast<unsigned long long>(c.lost), static_cast<unsigned long long>(c.locks),
              static_cast<unsigned long long>(c.stalls), static_cast<unsigned long long>(c.wrong_length),
              static_cast<unsigned long long>(send_fail), 1e-6 * static_cast<double>(c.longest_ns),
              1e-6 * static_cast<double>(gate.bound_ns()), 1e-9 * static_cast<double>(c.complete_ns),
              1e-9 * static_cast<double>(c.lost_ns));
  const std::pair<const char*, std::uint64_t> kv[] = {{"syncs", c.cycles},   {"complete", c.complete},
                                                      {"lost", c.lost},       {"locks", c.locks},
                                                      {"stalls", c.stalls},   {"wrong_length", c.wrong_length},
                                                      {"send_failures", send_fail}};
  for (const auto& [k, val] : kv) std::printf("SYNC\t%s\t%llu\n", k, static_cast<unsigned long long>(val));
  std::printf("SYNC\tcomplete_ms\t%.3f\nSYNC\tlost_ms\t%.3f\n", 1e-6 * static_cast<double>(c.complete_ns),
              1e-6 * static_cast<double>(c.lost_ns));
  for (std::size_t i = 0; i < gate.size(); ++i)
    if (gate.missed(i) != 0)
      std::printf("SYNC\tmissed_0x%03X\t%llu\n", static_cast<unsigned>(gate.id(i).id),
                  static_cast<unsigned long long>(gate.missed(i)));
  return 0;
}
