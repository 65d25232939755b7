// delta-replay: the interpolator's stand-in. Streams a trajectory as pose frames
// (control/pose_frames.hpp, config/pose_frames.dbc), one set per SYNC received, for the
// time of the next cycle (or `--lead N` cycles ahead), with the cycle counter.
//
//   delta-replay --iface vcan0 [--fd] [--base-id 0x1F0] (--csv TRAJ.csv | --test-trajectory)
//                [--rate HZ] [--with-derivatives] [--lead N] [--ramp-in S] [--hold S]
//                [--produce-sync] [--nan-at K] [--inf-at K] [--stop-at K] [--drop-at K] [--jump-at K:METRES]
//                [--repeat-at K] [--skip-at K] [--time-backwards-at K]
//
// `--rate` is the SYNC rate: set k answers SYNC k (k = 0, 1, ... counted from start) and is
// the pose at (k + lead) / rate seconds into the stream (see stream.hpp for the ramps and
// the faults). `--produce-sync` makes the tool its own SYNC source at `--rate` (absolute
// CLOCK_MONOTONIC sleeps): each SYNC it sends is answered like a received one.
// The test trajectory starts at (0, 0, -0.6556) m at 7.85 m/s: with --ramp-in the stream
// starts at rest there, so start the simulated robot at that pose
// (delta-simdrive --plant delta --initial-pose 0,0,-0.6556). With --ramp-in 0.5 on the
// test trajectory the ramps stay within the trajectory's own speed and acceleration
// (at most 7.65 m/s and 233 m/s^2 while ramping, sampled at 1 kHz).
// Exit status 0 at the end of the stream (and on SIGTERM / SIGINT), 1 on a bus error at
// start, 2 on bad arguments. A one-line summary goes to stderr at the end.
#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <ctime>
#include <string>
#include <vector>

#include "delta/config/parse_number.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/control/pose_frames.hpp"
#include "delta/io/socketcan.hpp"
#include "stream.hpp"

namespace {

namespace ctl = delta::control;
namespace rp = delta::replay;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

constexpr std::uint32_t kSyncId = 0x080;

struct Counts {
  std::uint64_t syncs = 0, sets = 0, frames = 0, dropped = 0, silent = 0;
};

/// Answers one SYNC: the stream's set, encoded and sent frame after frame.
void answer(rp::PoseStream& stream, const ctl::PoseFrameLayout& layout, delta::io::Transport& bus,
            Counts& n) {
  ++n.syncs;
  ctl::PoseMessage m;
  const rp::PoseStream::Answer a = stream.next(m);
  if (a != rp::PoseStream::Answer::Send) {
    if (a == rp::PoseStream::Answer::Silent) ++n.silent;
    return;
  }
  std::array<delta::canopen::CanFrame, 5> frames{};
  ctl::PoseEncodeStatus st{};
  const std::size_t k = ctl::encode_pose(layout, m, frames, st);
  for (std::size_t i = 0; i < k; ++i) {
    if (bus.send(frames[i]) == delta::io::SendResult::Ok) ++n.frames;
    else ++n.dropped;
  }
  ++n.sets;
}

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until(std::int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !g_stop.load()) {
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Pose frames of a trajectory, one set per SYNC (the interpolator's stand-in)"};
  std::string iface, csv, base_s = "0x1F0";
  bool fd = false, test_traj = false, produce_sync = false;
  double t0 = 0.0, duration = delta::model::kTestTrajectoryDuration;
  double hold = -1.0;
  rp::StreamOptions so;
  std::vector<std::string> jumps;
  app.add_option("--iface", iface, "CAN interface (vcan0, can0)")->required();
  app.add_flag("--fd", fd, "CAN FD: one 64-byte POSE_FD frame per set instead of 4-5 classic frames");
  app.add_option("--base-id", base_s, "identifier of POSE_X (the set uses base..base+5)")->capture_default_str();
  auto* o_csv = app.add_option("--csv", csv, "trajectory CSV (t, x, y, z, phi [, derivatives])");
  auto* o_tt = app.add_flag("--test-trajectory", test_traj, "the report's test trajectory (50)-(52)");
  o_csv->excludes(o_tt);
  app.add_option("--t0", t0, "test trajectory: start time [s]")->capture_default_str();
  app.add_option("--duration", duration, "test trajectory: length [s]")->capture_default_str();
  app.add_option("--rate", so.rate_hz, "SYNC rate [Hz]: set k is for (k + lead) / rate")->capture_default_str();
  app.add_flag("--with-derivatives", so.with_derivatives, "send velocities and accelerations (flags 0x03)");
  app.add_option("--lead", so.lead, "cycles ahead of the SYNC the set is for")->capture_default_str();
  app.add_option("--ramp-in", so.ramp_in, "start from rest along the path over S s (and stop the same way)")
      ->capture_default_str();
  app.add_option("--hold", hold, "hold the last pose S s at the end (default 0.5 with --ramp-in, else 0)");
  app.add_flag("--produce-sync", produce_sync, "send SYNC (0x080) at --rate and answer it");
  app.add_option("--nan-at", so.nan_at, "K: set K has x = NaN");
  app.add_option("--inf-at", so.inf_at, "K: set K has x = +inf, z = -inf (sent as \"not available\")");
  app.add_option("--stop-at", so.stop_at, "K: no sets from SYNC K on");
  app.add_option("--drop-at", so.drop_at, "K: SYNC K is not answered");
  app.add_option("--jump-at", jumps, "K:METRES: x offset by METRES from set K on");
  app.add_option("--repeat-at", so.repeat_at, "K: SYNC K gets the previous set again");
  app.add_option("--skip-at", so.skip_at, "K: the stream jumps one set ahead at SYNC K");
  app.add_option("--time-backwards-at", so.backwards_at, "K: SYNC K gets the set of SYNC K-2");

  rp::TrajectorySource src;
  ctl::PoseFrameLayout layout;
  std::unique_ptr<rp::PoseStream> stream;
  try {
    app.parse(argc, argv);
    if (!test_traj && csv.empty()) throw CLI::ValidationError("source", "give --csv FILE or --test-trajectory");
    unsigned long base = 0;
    if (!delta::config::parse_unsigned(base_s, base) || base > 0x7FA)
      throw CLI::ValidationError("--base-id", "an 11-bit identifier with room for 6 frames: '" + base_s + "'");
    layout.base_id = static_cast<std::uint32_t>(base);
    layout.format = fd ? ctl::PoseFrameFormat::Fd : ctl::PoseFrameFormat::Classic;
    std::uint32_t bad = 0;
    if (!ctl::pose_ids_valid(layout, nullptr, 0, bad))
      throw CLI::ValidationError("--base-id", "identifier " + std::to_string(bad) +
                                                  " is reserved by CiA 301 or is SYNC");
    so.format = layout.format;
    so.hold = hold >= 0.0 ? hold : (so.ramp_in > 0.0 ? 0.5 : 0.0);
    for (const auto& j : jumps) {
      const auto c = j.find(':');
      if (c == std::string::npos) throw CLI::ValidationError("--jump-at", "K:METRES, not '" + j + "'");
      rp::JumpFault f;
      try {
        f.at = std::stoull(j.substr(0, c));
        f.metres = std::stod(j.substr(c + 1));
      } catch (const std::exception&) {
        throw CLI::ValidationError("--jump-at", "K:METRES, not '" + j + "'");
      }
      so.jump_at.push_back(f);
    }
    if (test_traj) {
      src.test_trajectory = true;
      src.t0 = t0;
      src.duration = duration;
    } else {
      delta::config::TrajectoryFile tf = delta::config::read_trajectory_csv(csv);
      src.test_trajectory = false;
      src.samples = std::move(tf.samples);
      src.has_derivatives = tf.has_derivatives;
    }
    stream = std::make_unique<rp::PoseStream>(std::move(src), so);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "delta-replay: %s\n", e.what());
    return 2;
  }

  auto logger = spdlog::stderr_color_mt("replay");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%H:%M:%S.%e delta-replay %^%l%$: %v");

  delta::io::SocketCanOptions opt;
  opt.interface = iface;
  opt.fd = fd;
  opt.filters = {delta::io::CanFilter::exact(kSyncId)};
  opt.error_mask = 0;
  std::string err;
  auto bus = delta::io::SocketCanTransport::open(opt, err);
  if (!bus) {
    spdlog::error("{}", err);
    return 1;
  }
  spdlog::info("{}: {} sets ({:.3f} s of stream at {} Hz, lead {}), base 0x{:03X} {}{}{}", iface, stream->size(),
               stream->duration(), so.rate_hz, so.lead, layout.base_id, fd ? "FD" : "classic",
               so.with_derivatives ? ", with derivatives" : "", produce_sync ? ", producing SYNC" : "");

  std::signal(SIGTERM, on_signal);
  std::signal(SIGINT, on_signal);
  Counts n;
  std::array<delta::canopen::CanFrame, 64> rx{};
  if (produce_sync) {
    const auto period = static_cast<std::int64_t>(1e9 / so.rate_hz);
    std::int64_t next = now_ns() + period;
    delta::canopen::CanFrame sync;
    sync.id = kSyncId;
    while (!g_stop.load() && !stream->finished()) {
      sleep_until(next);
      next += period;
      if (g_stop.load()) break;
      if (bus->send(sync) != delta::io::SendResult::Ok) ++n.dropped;
      answer(*stream, layout, *bus, n);
      while (bus->receive(rx.data(), rx.size()) > 0) {
      }  // SYNCs of another producer are not ours to answer
    }
  } else {
    while (!g_stop.load() && !stream->finished()) {
      if (!bus->wait_readable(100'000'000)) continue;
      const std::size_t got = bus->receive(rx.data(), rx.size());
      for (std::size_t i = 0; i < got && !stream->finished(); ++i) {
        const auto& f = rx[i];
        if (f.id == kSyncId && (f.flags & (delta::canopen::CanFrame::kErr | delta::canopen::CanFrame::kExt |
                                           delta::canopen::CanFrame::kRtr)) == 0 && f.len <= 1)
          answer(*stream, layout, *bus, n);
      }
    }
  }
  spdlog::info("{}: {} SYNCs, {} pose sets ({} frames) sent, {} SYNCs unanswered by request, {} frames not sent{}",
               stream->finished() ? "end of stream" : "stopped", n.syncs, n.sets, n.frames, n.silent, n.dropped,
               stream->finished() ? "" : " (before the end)");
  return 0;
}
