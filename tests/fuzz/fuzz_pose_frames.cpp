// Fuzz target: the interpolator's pose frames (control/pose_frames.hpp) and the pose
// stream monitor behind them (control/pose_monitor.hpp).
//
// Input: the layout (classic or FD, base identifier), then frame records pushed into
// the assembler (identifiers steered onto the layout's frames most of the time), with
// take() and the monitor's check once per "cycle". Properties:
//  - push() consumes exactly the data frames with one of the layout's 11-bit identifiers;
//  - a decoded pose holds, per value, either NaN ("not available") or a finite number
//    within the field's range, velocities/accelerations zero unless flagged;
//  - encoding a decoded pose and decoding the result gives the same pose (the wire
//    format is a fixed point of decode -> encode);
//  - the monitor never calls a non-finite or out-of-workspace pose usable.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "delta/control/pose_frames.hpp"
#include "delta/control/pose_monitor.hpp"
#include "fuzz_input.hpp"

namespace {

using namespace delta::control;

bool in_range(double v, double lim) { return std::isnan(v) || (std::isfinite(v) && std::fabs(v) <= lim); }

// Same value, NaN equal to NaN.
bool same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

bool same(const PoseMessage& a, const PoseMessage& b) {
  const auto& s = a.sample;
  const auto& t = b.sample;
  bool ok = a.counter == b.counter && a.has_velocity == b.has_velocity &&
            a.has_acceleration == b.has_acceleration && same(s.phi, t.phi) &&
            same(s.phid, t.phid) && same(s.phidd, t.phidd);
  for (int i = 0; i < 3; ++i) ok = ok && same(s.p[i], t.p[i]) && same(s.pd[i], t.pd[i]) && same(s.pdd[i], t.pdd[i]);
  return ok;
}

void check_decoded(const PoseFrameLayout& L, const PoseMessage& m) {
  const auto& s = m.sample;
  for (int i = 0; i < 3; ++i) {
    FUZZ_CHECK(in_range(s.p[i], 2.15));
    FUZZ_CHECK(in_range(s.pd[i], L.format == PoseFrameFormat::Classic ? 16.4 : 2147.5));
    FUZZ_CHECK(in_range(s.pdd[i], 2147.5));
    if (!m.has_velocity) FUZZ_CHECK(s.pd[i] == 0.0);
    if (!m.has_acceleration) FUZZ_CHECK(s.pdd[i] == 0.0);
  }
  FUZZ_CHECK(in_range(s.phi, 2147.5) && in_range(s.phid, 2147.5) && in_range(s.phidd, 2147.5));
  if (!m.has_velocity) FUZZ_CHECK(s.phid == 0.0);
  if (!m.has_acceleration) FUZZ_CHECK(s.phidd == 0.0);
  if (L.format == PoseFrameFormat::Classic) FUZZ_CHECK(m.counter < 256);

  // decode -> encode -> decode.
  std::array<CanFrame, 5> enc{};
  PoseEncodeStatus st = PoseEncodeStatus::Ok;
  const std::size_t n = encode_pose(L, m, enc, st);
  FUZZ_CHECK(st == PoseEncodeStatus::Ok && n >= 1 && n <= 5);
  std::array<CanFrame, kPoseFrameCount> frames{};
  std::uint8_t have = 0;
  for (std::size_t k = 0; k < n; ++k) {
    FUZZ_CHECK(delta::fuzz::sendable(enc[k]));
    std::uint8_t idx = 0;
    FUZZ_CHECK(pose_frame_index(L, enc[k].id, idx));
    frames[idx] = enc[k];
    have = static_cast<std::uint8_t>(have | (1u << idx));
  }
  PoseMessage back;
  FUZZ_CHECK(decode_pose(L, frames, have, back));
  FUZZ_CHECK(same(back, m));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  delta::fuzz::Input in(data, size);
  PoseFrameLayout L;
  const std::uint8_t head = in.u8();
  L.format = (head & 1) ? PoseFrameFormat::Fd : PoseFrameFormat::Classic;
  if (head & 2) L.base_id = in.u16() & 0x7FF;
  PoseFrameAssembler a(L);
  PoseMonitorConfig mc;
  mc.counter_modulus = counter_modulus(L.format);
  PoseMonitor mon(mc);
  std::uint64_t sync = 1'000'000;

  for (int k = 0; k < 128 && !in.empty(); ++k) {
    const std::uint8_t op = in.u8();
    if (op % 4 != 3) {  // a frame
      CanFrame f = in.frame();
      if (op & 0x80) f.id = L.base_id + (op >> 4) % kPoseFrameCount;
      f.timestamp_ns = sync + in.u16();
      std::uint8_t idx = 0;
      // Controller error frames and 29-bit identifiers are never pose frames.
      const bool mine = !f.error() && (f.flags & CanFrame::kExt) == 0 && pose_frame_index(L, f.id, idx);
      FUZZ_CHECK(a.push(f) == mine);
      continue;
    }
    PoseMessage m;
    std::uint64_t rx = 0;
    const PoseAssembleStatus st = a.take(m, rx);
    const PoseMessage* got = nullptr;
    if (st == PoseAssembleStatus::Complete) {
      check_decoded(L, m);
      got = &m;
    }
    const PoseCheck c = mon.check(got, rx, sync);
    if (got && !delta::control::in_workspace(mc.workspace, m.sample.p, m.sample.phi))
      FUZZ_CHECK(!c.usable());
    if (!got) FUZZ_CHECK(!c.usable());
    sync += mc.period > 0 ? static_cast<std::uint64_t>(mc.period * 1e9) : 1;
  }
  return 0;
}
