// delta-sync: a lock-step SYNC clock for closed-loop runs on a (virtual) CAN bus, so that
// the cycle does not depend on how fast the machine is.
//
//   delta-sync --iface vcan0 --wait 0x181,0x182,0x183,0x184,0x201,0x202,0x203,0x204
//              [--period-us 4000] [--stall-ms 3000] [--fd]
//
// It sends SYNC k+1 only once every identifier of --wait has been seen on the bus after
// SYNC k: e.g. the four drives' TPDOs of cycle k, the interpolator's pose set and the
// node's RPDOs. Drives in lock-step (delta-simdrive --lockstep) advance exactly one period
// per SYNC, so each cycle sees the same frames in the same order however slow the machine
// is (a TCG guest is 10-50x slower than real time).
//
// Before the first complete cycle (drives booting, PDOs not yet flowing) it sends SYNC
// freely, one per --period-us of wall-clock time, and so again after a stall: once locked,
// a cycle whose frames do not all arrive within --stall-ms is a stall (reported; it
// returns to free-running). SIGTERM or SIGINT ends it; on exit it prints its counts.
// Exit status 0, or 1 if it could not open the bus, 2 on bad arguments.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/io/socketcan.hpp"
#include "delta/rt/time.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

std::vector<std::uint32_t> parse_ids(const std::string& s) {
  std::vector<std::uint32_t> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    std::size_t used = 0;
    const unsigned long v = std::stoul(item, &used, 0);
    if (used != item.size() || v > 0x7FF) throw CLI::ValidationError("--wait", "11-bit identifiers: '" + item + "'");
    out.push_back(static_cast<std::uint32_t>(v));
  }
  if (out.empty() || out.size() > 64) throw CLI::ValidationError("--wait", "1..64 identifiers");
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"delta-sync: lock-step SYNC clock (next SYNC once the cycle's frames are all on the bus)"};
  std::string iface, wait_s;
  long period_us = 4000, stall_ms = 3000;
  bool fd = false, quiet = false;
  app.add_option("--iface", iface, "CAN interface")->required();
  app.add_option("--wait", wait_s, "identifiers that must be seen after each SYNC (comma separated)")->required();
  app.add_option("--period-us", period_us, "free-running SYNC period before locking [us]")
      ->capture_default_str()
      ->check(CLI::Range(100L, 1000000L));
  app.add_option("--stall-ms", stall_ms, "a locked cycle incomplete after this long is a stall [ms]")
      ->capture_default_str()
      ->check(CLI::Range(1L, 600000L));
  app.add_flag("--fd", fd, "CAN FD interface (accept FD frames)");
  app.add_flag("--quiet", quiet, "no message on lock and stall");
  CLI11_PARSE(app, argc, argv);
  std::vector<std::uint32_t> ids;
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

  const std::int64_t period = period_us * 1000;
  const std::int64_t stall = stall_ms * 1'000'000;
  const delta::canopen::CanFrame sync = delta::canopen::make_sync();
  std::vector<bool> seen(ids.size(), false);
  std::size_t missing = ids.size();
  bool locked = false;
  std::uint64_t syncs = 0, locked_cycles = 0, stalls = 0, send_fail = 0, locks = 0;
  std::int64_t sent_at = 0, longest = 0;
  std::array<delta::canopen::CanFrame, 64> rx{};

  auto send_sync = [&] {
    if (bus->send(sync) != delta::io::SendResult::Ok) ++send_fail;
    ++syncs;
    sent_at = delta::rt::now_ns();
    seen.assign(ids.size(), false);
    missing = ids.size();
  };
  send_sync();
  while (!g_stop.load()) {
    const std::int64_t now = delta::rt::now_ns();
    const std::int64_t due = sent_at + (locked ? stall : period);
    if (now >= due) {
      if (locked) {
        ++stalls;
        locked = false;
        if (!quiet)
          std::fprintf(stderr, "delta-sync: stall after SYNC %llu (%zu of %zu frames missing): free-running\n",
                       static_cast<unsigned long long>(syncs), missing, ids.size());
      }
      send_sync();
      continue;
    }
    bus->wait_readable(due - now);
    for (;;) {
      const std::size_t n = bus->receive(rx.data(), rx.size());
      for (std::size_t k = 0; k < n; ++k) {
        const auto& f = rx[k];
        if ((f.flags & (delta::canopen::CanFrame::kErr | delta::canopen::CanFrame::kExt)) != 0) continue;
        for (std::size_t i = 0; i < ids.size(); ++i)
          if (!seen[i] && ids[i] == f.id) {
            seen[i] = true;
            --missing;
          }
      }
      if (n < rx.size()) break;
    }
    if (missing == 0) {
      if (!locked) {
        locked = true;
        ++locks;
        if (!quiet)
          std::fprintf(stderr, "delta-sync: locked at SYNC %llu\n", static_cast<unsigned long long>(syncs));
      } else {
        ++locked_cycles;
      }
      longest = std::max(longest, delta::rt::now_ns() - sent_at);
      send_sync();
    }
  }
  std::printf("delta-sync: %llu SYNC sent, %llu lock-step cycles, %llu locks, %llu stalls, %llu send failures, "
              "longest locked cycle %.3f ms\n",
              static_cast<unsigned long long>(syncs), static_cast<unsigned long long>(locked_cycles),
              static_cast<unsigned long long>(locks), static_cast<unsigned long long>(stalls),
              static_cast<unsigned long long>(send_fail), 1e-6 * static_cast<double>(longest));
  return 0;
}
