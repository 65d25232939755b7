// vcan_cantest: the SocketCAN transport exercised on a real (virtual) kernel bus, as
// separate processes driven by the scripts in tests/vcan/. Subcommands:
//   echo  --if I [--fd] --count N           answer each frame with id+1, same payload
//   ping  --if I [--fd] --count N           send N frames, check each echo and its stamp,
//                                           print round-trip figures
//   recv  --if I [--filter ID/MASK]... [--no-kernel-filter] --ready FILE --end ID
//         --expect ID,ID,... [--expect-filtered K]
//                                           receive until frame ID `end`, compare
//   flood --if I --count N [--sndbuf BYTES] [--expect-full] [--expect-errno E]
//                                           send N frames back to back, count QueueFull
//   count --if I --ready FILE --idle-ms T [--end ID] [--rcvbuf B --sleep-ms S --reading FILE
//         --expect-total N]             count frames until idle for T ms (or frame ID)
//   errors --if I --fd-if J --down-if K      open()/send() refusals with their messages
// Exit status 0 when every check holds; each failed check prints one line saying why.
#include <algorithm>
#include <cinttypes>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <time.h>

#include "delta/io/loopback.hpp"  // monotonic_ns
#include "delta/io/socketcan.hpp"

using delta::canopen::CanFrame;
using namespace delta::io;

namespace {

struct Args {
  std::string cmd, ifname, fd_if, down_if, ready, reading;
  bool has_end = false;
  bool fd = false, kernel_filters = true, expect_full = false;
  long count = 0, idle_ms = 500, expect_filtered = -1;
  int expect_errno = 0;
  int sndbuf = 0, rcvbuf = 0;
  long sleep_ms = 0, expect_total = -1;
  std::uint32_t end_id = 0x7FE;
  std::vector<CanFilter> filters;
  std::vector<std::uint32_t> expect;
  bool has_expect = false;
};

int failures = 0;
constexpr std::uint32_t kHelloId = 0x010;  // ping's start-up probe
void fail(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void fail(const char* fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  std::fputs("FAIL: ", stdout);
  std::vprintf(fmt, ap);
  std::fputc('\n', stdout);
  va_end(ap);
  ++failures;
}

std::uint32_t parse_u32(const std::string& s) { return static_cast<std::uint32_t>(std::stoul(s, nullptr, 16)); }

Args parse(int argc, char** argv) {
  Args a;
  if (argc < 2) {
    std::fprintf(stderr, "usage: vcan_cantest echo|ping|recv|flood|count|errors [options]\n");
    std::exit(2);
  }
  a.cmd = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "missing value for %s\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--if") a.ifname = val();
    else if (k == "--fd-if") a.fd_if = val();
    else if (k == "--down-if") a.down_if = val();
    else if (k == "--fd") a.fd = true;
    else if (k == "--count") a.count = std::stol(val());
    else if (k == "--idle-ms") a.idle_ms = std::stol(val());
    else if (k == "--sndbuf") a.sndbuf = std::stoi(val());
    else if (k == "--rcvbuf") a.rcvbuf = std::stoi(val());
    else if (k == "--sleep-ms") a.sleep_ms = std::stol(val());
    else if (k == "--expect-total") a.expect_total = std::stol(val());
    else if (k == "--ready") a.ready = val();
    else if (k == "--end") {
      a.end_id = parse_u32(val());
      a.has_end = true;
    } else if (k == "--reading") a.reading = val();
    else if (k == "--no-kernel-filter") a.kernel_filters = false;
    else if (k == "--expect-full") a.expect_full = true;
    else if (k == "--expect-errno") a.expect_errno = std::stoi(val());
    else if (k == "--expect-filtered") a.expect_filtered = std::stol(val());
    else if (k == "--filter") {
      const std::string v = val();
      const auto slash = v.find('/');
      a.filters.push_back(CanFilter::masked(parse_u32(v.substr(0, slash)), parse_u32(v.substr(slash + 1))));
    } else if (k == "--expect") {
      a.has_expect = true;
      std::string v = val();
      std::size_t p = 0;
      while (p < v.size()) {
        const auto c = v.find(',', p);
        a.expect.push_back(parse_u32(v.substr(p, c - p)));
        if (c == std::string::npos) break;
        p = c + 1;
      }
    } else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      std::exit(2);
    }
  }
  return a;
}

std::unique_ptr<SocketCanTransport> open_or_die(const Args& a) {
  SocketCanOptions o;
  o.interface = a.ifname;
  o.fd = a.fd;
  if (!a.filters.empty()) o.filters = a.filters;
  o.kernel_filters = a.kernel_filters;
  o.send_buffer_bytes = a.sndbuf;
  o.receive_buffer_bytes = a.rcvbuf;
  std::string err;
  auto t = SocketCanTransport::open(o, err);
  if (!t) {
    std::printf("FAIL: open: %s\n", err.c_str());
    std::exit(1);
  }
  return t;
}

void touch(const std::string& path) {
  if (!path.empty()) std::ofstream(path) << "ready\n";
}

void print_stats(const char* who, const TransportStats& s) {
  std::printf("%s stats: tx %" PRIu64 " rx %" PRIu64 " tx_dropped %" PRIu64 " rx_filtered %" PRIu64
              " error_frames %" PRIu64 " tx_errors %" PRIu64 " rx_errors %" PRIu64 " rx_overflow %" PRIu64 "\n",
              who, s.tx_frames, s.rx_frames, s.tx_dropped, s.rx_filtered, s.error_frames, s.tx_errors, s.rx_errors,
              s.rx_overflow);
}

// A frame of the ping sequence: identifiers, lengths and flags vary with k.
CanFrame ping_frame(long k, bool fd) {
  CanFrame f;
  f.id = 0x100 + static_cast<std::uint32_t>(k % 64) * 2;
  if (fd) {
    static constexpr std::uint8_t lens[] = {0, 1, 8, 12, 16, 20, 24, 32, 48, 64};
    f.flags = CanFrame::kFd | ((k % 2) ? CanFrame::kBrs : 0);
    f.len = lens[k % 10];
  } else {
    f.len = static_cast<std::uint8_t>(k % 9);
  }
  for (std::uint8_t i = 0; i < f.len; ++i) f.data[i] = static_cast<std::uint8_t>(k * 7 + i);
  return f;
}

int cmd_echo(const Args& a) {
  auto t = open_or_die(a);
  touch(a.ready);
  CanFrame buf[32];
  long answered = 0;
  while (answered < a.count) {
    if (!t->wait_readable(10'000'000'000LL)) {
      fail("echo: no frame for 10 s after %ld answers", answered);
      break;
    }
    const std::size_t n = t->receive(buf, 32);
    for (std::size_t i = 0; i < n; ++i) {
      CanFrame r = buf[i];
      const bool hello = r.id == kHelloId;
      r.id = (r.id + 1) & kSffMask;
      while (t->send(r) == SendResult::QueueFull) t->wait_readable(1'000'000);
      if (!hello) ++answered;  // the ping's start-up probes do not count
    }
  }
  print_stats("echo", t->stats());
  return failures ? 1 : 0;
}

int cmd_ping(const Args& a) {
  auto t = open_or_die(a);
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<std::size_t>(a.count));
  std::uint64_t last_stamp = 0;
  // The echo process may still be starting: repeat the first frame until it answers.
  // (The echo answers each copy; the surplus answers are skipped by sequence below.)
  CanFrame buf[32];
  long warmups = 0;
  for (;; ++warmups) {
    CanFrame hello;
    hello.id = kHelloId;
    hello.len = 1;
    hello.data[0] = 0xAA;
    t->send(hello);
    if (t->wait_readable(200'000'000)) break;
    if (warmups > 100) {
      fail("ping: no echo on %s within 20 s", a.ifname.c_str());
      return 1;
    }
  }
  // Drain the answers to the hello frames.
  for (int idle = 0; idle < 3;) {
    if (t->receive(buf, 32) == 0) {
      ++idle;
      t->wait_readable(50'000'000);
    }
  }
  for (long k = 0; k < a.count && failures < 10; ++k) {
    const CanFrame f = ping_frame(k, a.fd);
    const std::uint64_t t0 = monotonic_ns();
    if (t->send(f) != SendResult::Ok) {
      fail("ping: send %ld failed (errno %d)", k, t->last_errno());
      continue;
    }
    CanFrame r;
    std::size_t n = 0;
    while (n == 0) {
      if (!t->wait_readable(2'000'000'000LL)) break;
      n = t->receive(&r, 1);
    }
    const std::uint64_t t1 = monotonic_ns();
    if (n == 0) {
      fail("ping: no echo for frame %ld (id 0x%03x) within 2 s", k, f.id);
      continue;
    }
    if (r.id != f.id + 1 || r.len != f.len || r.flags != f.flags ||
        !std::equal(f.data.begin(), f.data.begin() + f.len, r.data.begin())) {
      fail("ping: frame %ld: sent id 0x%03x len %u flags 0x%02x, echo id 0x%03x len %u flags 0x%02x", k, f.id,
           unsigned(f.len), unsigned(f.flags), r.id, unsigned(r.len), unsigned(r.flags));
    }
    // Kernel receive stamps, converted to CLOCK_MONOTONIC: between send and return, and
    // increasing from frame to frame.
    if (r.timestamp_ns == 0) fail("ping: frame %ld has no timestamp", k);
    // 1 ms slack: the realtime-to-monotonic offset is sampled, not exact.
    if (r.timestamp_ns + 1'000'000 < t0 || r.timestamp_ns > t1 + 1'000'000)
      fail("ping: frame %ld stamp %" PRIu64 " outside [%" PRIu64 ", %" PRIu64 "]", k, r.timestamp_ns, t0, t1);
    if (r.timestamp_ns < last_stamp) fail("ping: frame %ld stamp goes backwards", k);
    last_stamp = r.timestamp_ns;
    rtt_us.push_back(static_cast<double>(t1 - t0) / 1e3);
  }
  print_stats("ping", t->stats());
  if (!rtt_us.empty()) {
    std::sort(rtt_us.begin(), rtt_us.end());
    const auto q = [&](double p) { return rtt_us[static_cast<std::size_t>(p * static_cast<double>(rtt_us.size() - 1))]; };
    std::printf("round trip %s %s over %zu frames: median %.1f us, p90 %.1f us, max %.1f us\n",
                a.fd ? "CAN FD" : "classic", a.ifname.c_str(), rtt_us.size(), q(0.5), q(0.9), rtt_us.back());
  }
  if (static_cast<long>(rtt_us.size()) != a.count) fail("ping: %zu of %ld round trips", rtt_us.size(), a.count);
  if (t->stats().rx_errors != 0) fail("ping: rx_errors %" PRIu64, t->stats().rx_errors);
  return failures ? 1 : 0;
}

int cmd_recv(const Args& a) {
  auto t = open_or_die(a);
  touch(a.ready);
  std::vector<std::uint32_t> got;
  CanFrame buf[32];
  bool end = false;
  while (!end) {
    if (!t->wait_readable(20'000'000'000LL)) {
      fail("recv: end frame 0x%03x not seen within 20 s", a.end_id);
      break;
    }
    const std::size_t n = t->receive(buf, 32);
    for (std::size_t i = 0; i < n && !end; ++i) {
      if (buf[i].id == a.end_id) end = true;
      else got.push_back(buf[i].id);
    }
  }
  std::printf("recv got:");
  for (auto id : got) std::printf(" %03X", id);
  std::printf("\n");
  print_stats("recv", t->stats());
  if (a.has_expect && got != a.expect) fail("recv: identifiers differ from the expected list");
  if (a.expect_filtered >= 0 && t->stats().rx_filtered != static_cast<std::uint64_t>(a.expect_filtered))
    fail("recv: rx_filtered %" PRIu64 ", expected %ld", t->stats().rx_filtered, a.expect_filtered);
  return failures ? 1 : 0;
}

int cmd_flood(const Args& a) {
  auto t = open_or_die(a);
  long ok = 0, full = 0, err = 0;
  for (long k = 0; k < a.count; ++k) {
    CanFrame f;
    f.id = 0x300 + static_cast<std::uint32_t>(k % 16);
    f.len = 8;
    delta::canopen::put_u32(f.data.data(), static_cast<std::uint32_t>(k));
    switch (t->send(f)) {
      case SendResult::Ok: ++ok; break;
      case SendResult::QueueFull: ++full; break;
      case SendResult::Error: ++err; break;
    }
  }
  std::printf("flood on %s: %ld sends, %ld ok, %ld queue full, %ld errors (last errno %d)\n", a.ifname.c_str(),
              a.count, ok, full, err, t->last_errno());
  print_stats("flood", t->stats());
  if (err != 0) fail("flood: %ld sends failed with an error", err);
  if (static_cast<std::uint64_t>(full) != t->stats().tx_dropped) fail("flood: tx_dropped differs from QueueFull count");
  if (static_cast<std::uint64_t>(ok) != t->stats().tx_frames) fail("flood: tx_frames differs from Ok count");
  if (a.expect_full && full == 0) fail("flood: the transmit queue never filled");
  if (a.expect_errno != 0 && t->last_errno() != a.expect_errno)
    fail("flood: last errno %d, expected %d", t->last_errno(), a.expect_errno);
  std::printf("flood_ok %ld\n", ok);
  return failures ? 1 : 0;
}

int cmd_count(const Args& a) {
  auto t = open_or_die(a);
  touch(a.ready);
  CanFrame buf[32];
  long n = 0;
  if (a.sleep_ms > 0) {  // let the socket's receive queue overflow
    timespec ts{a.sleep_ms / 1000, (a.sleep_ms % 1000) * 1'000'000L};
    nanosleep(&ts, nullptr);
  }
  touch(a.reading);
  // Wait up to 30 s for the first frame, then until the bus is idle (or the end frame).
  bool end = false;
  if (t->wait_readable(30'000'000'000LL)) {
    do {
      std::size_t k;
      while ((k = t->receive(buf, 32)) > 0) {
        n += static_cast<long>(k);
        for (std::size_t i = 0; i < k; ++i) end = end || (a.has_end && buf[i].id == a.end_id);
      }
    } while (!end && t->wait_readable((a.has_end ? 20'000 : a.idle_ms) * 1'000'000LL));
  }
  if (a.has_end && !end) fail("count: end frame 0x%03x not seen", a.end_id);
  std::printf("count %ld\n", n);
  print_stats("count", t->stats());
  if (a.expect_total >= 0) {
    // Every frame sent is either received or counted as dropped by the kernel.
    const auto lost = static_cast<long>(t->stats().rx_overflow);
    if (lost == 0) fail("count: expected the receive queue to overflow, rx_overflow is 0");
    if (n + lost != a.expect_total) fail("count: %ld received + %ld dropped != %ld sent", n, lost, a.expect_total);
  }
  return failures ? 1 : 0;
}

void expect_open_error(SocketCanOptions o, const char* must_contain) {
  std::string err;
  auto t = SocketCanTransport::open(o, err);
  if (t) fail("open(%s) succeeded, expected an error with '%s'", o.interface.c_str(), must_contain);
  else if (err.find(must_contain) == std::string::npos)
    fail("open(%s): message '%s' lacks '%s'", o.interface.c_str(), err.c_str(), must_contain);
  else
    std::printf("ok: %s\n", err.c_str());
}

int cmd_errors(const Args& a) {
  SocketCanOptions o;
  o.interface = "nosuchcan3";
  expect_open_error(o, "'nosuchcan3' not found");
  o.interface = "lo";
  expect_open_error(o, "'lo' is not a CAN interface");
  o.interface = a.ifname;  // classic MTU
  o.fd = true;
  expect_open_error(o, "not in CAN FD mode (MTU 16");
  o.interface = a.down_if;
  o.fd = false;
  expect_open_error(o, "is down");

  // A classic socket refuses FD frames; an FD socket sends both kinds.
  o.interface = a.ifname;
  std::string err;
  auto c = SocketCanTransport::open(o, err);
  if (!c) {
    fail("open(%s): %s", a.ifname.c_str(), err.c_str());
    return 1;
  }
  CanFrame f;
  f.id = 0x123;
  f.len = 12;
  f.flags = CanFrame::kFd;
  if (c->send(f) != SendResult::Error) fail("classic socket accepted an FD frame");
  if (c->stats().tx_errors != 1) fail("tx_errors %" PRIu64 " after refused FD frame", c->stats().tx_errors);
  o.interface = a.fd_if;
  o.fd = true;
  auto d = SocketCanTransport::open(o, err);
  if (!d) {
    fail("open(%s, fd): %s", a.fd_if.c_str(), err.c_str());
    return 1;
  }
  if (d->send(f) != SendResult::Ok) fail("FD socket refused an FD frame (errno %d)", d->last_errno());
  f.flags = 0;
  f.len = 8;
  if (d->send(f) != SendResult::Ok) fail("FD socket refused a classic frame (errno %d)", d->last_errno());
  std::printf("errors: %d failed checks\n", failures);
  return failures ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  if (a.cmd == "echo") return cmd_echo(a);
  if (a.cmd == "ping") return cmd_ping(a);
  if (a.cmd == "recv") return cmd_recv(a);
  if (a.cmd == "flood") return cmd_flood(a);
  if (a.cmd == "count") return cmd_count(a);
  if (a.cmd == "errors") return cmd_errors(a);
  std::fprintf(stderr, "unknown command %s\n", a.cmd.c_str());
  return 2;
}
