// delta-canbridge: a userspace gateway between two CAN interfaces that loses, delays,
// duplicates and reorders frames on purpose, reproducibly (seeded), per direction. For
// fault-injection tests: the node on one (v)can interface, the drives on the other.
//
//   delta-canbridge --a vcan0 --b vcan2 [--a2b SPEC] [--b2a SPEC] [--seed N] [--duration S] [--fd]
//                   [--arm-on-signal]
//
// A is the node's side, B the drives'; a2b is what the node sends (SYNC, RPDOs, NMT, SDO
// requests), b2a what the drives send (TPDOs, heartbeats, EMCY, SDO responses).
// SPEC is a comma-separated list (fault_line.hpp has the exact order of decisions):
//   drop=P        lose each subject frame with probability P (0.01 or 1%)
//   burst=K/M     lose K consecutive subject frames out of every M
//   delay=MS      deliver subject frames MS milliseconds late (order kept)
//   delay-all     delay the frames not subject to faults too
//   dup=P         send a subject frame twice with probability P
//   reorder=P     swap a subject frame with the next one with probability P
//   after=S       faults only from S seconds after start ...
//   after-syncs=N ... and after N SYNCs have passed this direction
//   ids=LO-HI+ID  subject identifiers only (hex 0x... or decimal; default all)
//   seed=N        this direction's seed (default: --seed for a2b, --seed + 1 for b2a)
// --arm-on-signal: frames pass unchanged until the process gets SIGUSR1 (e.g. once the
// node is running), then the faults apply (after= counts from the signal).
// Error frames are not forwarded (a vcan bus has none). Exit status 0 on SIGTERM/SIGINT or
// at the end of --duration, 1 on a bus error at start, 2 on bad arguments. At exit one
// line per direction goes to stdout (fault_line.hpp: describe), plus machine-readable
// lines "BRIDGE<TAB>a2b|b2a<TAB>key<TAB>value".
#include <CLI/CLI.hpp>
#include <poll.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

#include "delta/io/socketcan.hpp"
#include "fault_line.hpp"

namespace {

namespace fl = delta::faults;

std::atomic<bool> g_stop{false};
std::atomic<bool> g_arm{false};
void on_signal(int) { g_stop.store(true); }
void on_arm(int) { g_arm.store(true); }

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

double probability(const std::string& v, const std::string& key) {
  std::string s = v;
  double scale = 1.0;
  if (!s.empty() && s.back() == '%') {
    s.pop_back();
    scale = 0.01;
  }
  std::size_t used = 0;
  double p = -1.0;
  try {
    p = std::stod(s, &used) * scale;
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != s.size() || !(p >= 0.0 && p <= 1.0))
    throw std::invalid_argument(key + "=" + v + ": a probability 0..1 or 0..100%");
  return p;
}

double number(const std::string& v, const std::string& key) {
  std::size_t used = 0;
  double x = -1.0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != v.size() || !(x >= 0.0)) throw std::invalid_argument(key + "=" + v + ": a number >= 0");
  return x;
}

fl::LineOptions parse_spec(const std::string& spec, std::uint64_t seed) {
  fl::LineOptions o;
  o.seed = seed;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    const std::string k = item.substr(0, eq);
    const std::string v = eq == std::string::npos ? "" : item.substr(eq + 1);
    if (k == "delay-all" && eq == std::string::npos) {
      o.delay_all = true;
      continue;
    }
    if (eq == std::string::npos) throw std::invalid_argument("'" + item + "': KEY=VALUE expected");
    if (k == "drop") o.drop_p = probability(v, k);
    else if (k == "dup") o.dup_p = probability(v, k);
    else if (k == "reorder") o.reorder_p = probability(v, k);
    else if (k == "delay") o.delay_ns = static_cast<std::int64_t>(number(v, k) * 1e6);
    else if (k == "after") o.start_after_ns = static_cast<std::int64_t>(number(v, k) * 1e9);
    else if (k == "after-syncs") o.start_after_syncs = static_cast<std::uint64_t>(number(v, k));
    else if (k == "seed") o.seed = static_cast<std::uint64_t>(number(v, k));
    else if (k == "burst") {
      const auto sl = v.find('/');
      if (sl == std::string::npos) throw std::invalid_argument("burst=" + v + ": K/M expected");
      o.burst_len = static_cast<std::uint32_t>(number(v.substr(0, sl), k));
      o.burst_every = static_cast<std::uint32_t>(number(v.substr(sl + 1), k));
    } else if (k == "ids") {
      std::string list = v;
      for (char& c : list)
        if (c == '+') c = ',';
      o.ids = fl::parse_id_ranges(list);
    } else {
      throw std::invalid_argument("unknown fault '" + k + "' (drop, burst, delay, delay-all, dup, reorder, after, "
                                  "after-syncs, ids, seed)");
    }
  }
  return o;
}

void print_counts(const char* dir, const fl::LineCounts& c, std::uint64_t tx_dropped) {
  std::printf("%s\n", fl::describe(dir, c).c_str());
  const std::pair<const char*, std::uint64_t> kv[] = {
      {"in", c.in},           {"subject", c.subject},         {"out", c.out},
      {"dropped", c.dropped()}, {"dropped_random", c.dropped_random}, {"dropped_burst", c.dropped_burst},
      {"duplicated", c.duplicated}, {"reordered", c.reordered}, {"delayed", c.delayed},
      {"overflow", c.overflow}, {"syncs", c.syncs},            {"tx_dropped", tx_dropped}};
  for (const auto& [k, v] : kv) std::printf("BRIDGE\t%s\t%s\t%llu\n", dir, k, static_cast<unsigned long long>(v));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"CAN gateway between two interfaces with seeded, reproducible faults per direction"};
  std::string a, b, a2b, b2a;
  std::uint64_t seed = 1;
  double duration = 0.0;
  bool fd = false, arm_on_signal = false;
  app.add_option("--a", a, "interface A (the node's side)")->required();
  app.add_option("--b", b, "interface B (the drives' side)")->required();
  app.add_option("--a2b", a2b, "faults on frames from A to B (see the header of canbridge.cpp)");
  app.add_option("--b2a", b2a, "faults on frames from B to A");
  app.add_option("--seed", seed, "seed of a2b (b2a: seed + 1) unless a SPEC gives seed=")->capture_default_str();
  app.add_option("--duration", duration, "exit after this many seconds (0: until SIGTERM)")->check(CLI::NonNegativeNumber);
  app.add_flag("--fd", fd, "forward CAN FD frames too (both interfaces with the FD MTU)");
  app.add_flag("--arm-on-signal", arm_on_signal, "no faults until SIGUSR1");
  std::optional<fl::FaultLine> ab, ba;
  const std::int64_t t0 = now_ns();
  try {
    app.parse(argc, argv);
    if (a == b) throw std::invalid_argument("--a and --b must be different interfaces");
    fl::LineOptions oa = parse_spec(a2b, seed), ob = parse_spec(b2a, seed + 1);
    oa.wait_for_arm = ob.wait_for_arm = arm_on_signal;
    ab.emplace(oa, t0);
    ba.emplace(ob, t0);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "delta-canbridge: %s\n", e.what());
    return 2;
  }

  std::unique_ptr<delta::io::SocketCanTransport> ta, tb;
  for (auto* p : {&a, &b}) {
    delta::io::SocketCanOptions opt;
    opt.interface = *p;
    opt.fd = fd;
    opt.error_mask = 0;
    std::string err;
    auto t = delta::io::SocketCanTransport::open(opt, err);
    if (!t) {
      std::fprintf(stderr, "delta-canbridge: %s\n", err.c_str());
      return 1;
    }
    (p == &a ? ta : tb) = std::move(t);
  }
  std::fprintf(stderr, "delta-canbridge: %s <-> %s, a2b '%s', b2a '%s', seeds %llu/%llu\n", a.c_str(), b.c_str(),
               a2b.c_str(), b2a.c_str(), static_cast<unsigned long long>(ab->options().seed),
               static_cast<unsigned long long>(ba->options().seed));
  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  std::signal(SIGUSR1, on_arm);

  std::array<delta::canopen::CanFrame, delta::io::SocketCanTransport::kBatch> rx{};
  std::array<delta::canopen::CanFrame, 64> tx{};
  std::uint64_t tx_drop_ab = 0, tx_drop_ba = 0;
  const std::int64_t end = duration > 0 ? t0 + static_cast<std::int64_t>(duration * 1e9) : 0;
  while (!g_stop.load()) {
    std::int64_t now = now_ns();
    if (end != 0 && now >= end) break;
    // Sleep until a frame arrives or a delayed one is due (at most 100 ms).
    std::int64_t wait = 100'000'000;
    for (const auto* l : {&*ab, &*ba}) {
      const std::int64_t d = l->next_due_ns();
      if (d >= 0) wait = std::min(wait, std::max<std::int64_t>(0, d - now));
    }
    pollfd fds[2] = {{ta->native_handle(), POLLIN, 0}, {tb->native_handle(), POLLIN, 0}};
    timespec ts{static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    const int r = ppoll(fds, 2, &ts, nullptr);
    if (r < 0 && errno != EINTR) {
      std::perror("delta-canbridge: ppoll");
      break;
    }
    now = now_ns();
    if (g_arm.load() && arm_on_signal) {
      arm_on_signal = false;
      ab->arm(now);
      ba->arm(now);
      std::fprintf(stderr, "delta-canbridge: armed\n");
    }
    if (r > 0 && (fds[0].revents & POLLIN) != 0) {
      const std::size_t k = ta->receive(rx.data(), rx.size());
      for (std::size_t i = 0; i < k; ++i)
        if (!rx[i].error()) ab->push(rx[i], now);
    }
    if (r > 0 && (fds[1].revents & POLLIN) != 0) {
      const std::size_t k = tb->receive(rx.data(), rx.size());
      for (std::size_t i = 0; i < k; ++i)
        if (!rx[i].error()) ba->push(rx[i], now);
    }
    for (std::size_t k; (k = ab->pop_due(now, tx.data(), tx.size())) > 0;)
      for (std::size_t i = 0; i < k; ++i)
        if (tb->send(tx[i]) != delta::io::SendResult::Ok) ++tx_drop_ab;
    for (std::size_t k; (k = ba->pop_due(now, tx.data(), tx.size())) > 0;)
      for (std::size_t i = 0; i < k; ++i)
        if (ta->send(tx[i]) != delta::io::SendResult::Ok) ++tx_drop_ba;
  }
  print_counts("a2b", ab->counts(), tx_drop_ab);
  print_counts("b2a", ba->counts(), tx_drop_ba);
  std::fflush(stdout);
  return 0;
}
