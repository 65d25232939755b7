#include "delta/control/pose_frames.hpp"

#include <cmath>
#include <limits>

namespace delta::control {
namespace {

void put_bits(std::uint8_t* d, unsigned start, unsigned bits, std::uint64_t v) {
  for (unsigned i = 0; i < bits; ++i) {
    const unsigned b = start + i;
    const auto mask = static_cast<std::uint8_t>(1u << (b % 8));
    if ((v >> i) & 1u)
      d[b / 8] = static_cast<std::uint8_t>(d[b / 8] | mask);
    else
      d[b / 8] = static_cast<std::uint8_t>(d[b / 8] & ~mask);
  }
}

std::uint64_t get_bits(const std::uint8_t* d, unsigned start, unsigned bits) {
  std::uint64_t v = 0;
  for (unsigned i = 0; i < bits; ++i) {
    const unsigned b = start + i;
    if ((d[b / 8] >> (b % 8)) & 1u) v |= (std::uint64_t{1} << i);
  }
  return v;
}

/// The "not available" raw value of a signed field: its most negative value.
std::int64_t na_raw(unsigned bits) { return -(std::int64_t{1} << (bits - 1)); }

double* field_ptr(PoseMessage& m, PoseField f) {
  auto& s = m.sample;
  switch (f) {
    case PoseField::X: return &s.p[0];
    case PoseField::Y: return &s.p[1];
    case PoseField::Z: return &s.p[2];
    case PoseField::Phi: return &s.phi;
    case PoseField::Vx: return &s.pd[0];
    case PoseField::Vy: return &s.pd[1];
    case PoseField::Vz: return &s.pd[2];
    case PoseField::Phid: return &s.phid;
    case PoseField::Ax: return &s.pdd[0];
    case PoseField::Ay: return &s.pdd[1];
    case PoseField::Az: return &s.pdd[2];
    case PoseField::Phidd: return &s.phidd;
    case PoseField::Counter:
    case PoseField::Flags: break;
  }
  return nullptr;
}

bool is_velocity(PoseField f) {
  return f == PoseField::Vx || f == PoseField::Vy || f == PoseField::Vz || f == PoseField::Phid;
}
bool is_acceleration(PoseField f) {
  return f == PoseField::Ax || f == PoseField::Ay || f == PoseField::Az || f == PoseField::Phidd;
}

bool restricted_id(std::uint32_t id) {
  return id <= 0x07F || (id >= 0x101 && id <= 0x180) || (id >= 0x581 && id <= 0x5FF) ||
         (id >= 0x601 && id <= 0x67F) || (id >= 0x6E0 && id <= 0x6FF) || id >= 0x701;
}

}  // namespace

bool pose_frame_index(const PoseFrameLayout& L, std::uint32_t id, std::uint8_t& index) {
  if (id < L.base_id) return false;
  const std::uint32_t off = id - L.base_id;
  if (L.format == PoseFrameFormat::Fd) {
    if (off != kFrameFd) return false;
  } else if (off > kFrameAcc) {
    return false;
  }
  index = static_cast<std::uint8_t>(off);
  return true;
}

bool pose_ids_valid(const PoseFrameLayout& L, const std::uint8_t* node_ids, std::size_t n,
                    std::uint32_t& bad_id) {
  const std::uint32_t first = L.format == PoseFrameFormat::Fd ? kFrameFd : kFrameX;
  const std::uint32_t last = L.format == PoseFrameFormat::Fd ? kFrameFd : kFrameAcc;
  for (std::uint32_t off = first; off <= last; ++off) {
    const std::uint32_t id = L.base_id + off;
    bad_id = id;
    if (id > 0x7FF || restricted_id(id) || id == 0x080 || id == 0x100) return false;
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t nid = node_ids[k];
      const std::uint32_t bases[] = {0x080, 0x180, 0x200, 0x280, 0x300, 0x380,
                                     0x400, 0x480, 0x500, 0x580, 0x600, 0x700};
      for (std::uint32_t b : bases)
        if (id == b + nid) return false;
    }
  }
  bad_id = 0;
  return true;
}

std::size_t encode_pose(const PoseFrameLayout& L, const PoseMessage& m,
                        std::array<CanFrame, 5>& out, PoseEncodeStatus& status) {
  const bool fd = L.format == PoseFrameFormat::Fd;
  const std::uint8_t flags = static_cast<std::uint8_t>((m.has_velocity ? kFlagVelocity : 0) |
                                                       (m.has_acceleration ? kFlagAcceleration : 0));
  // Frames used, in PoseFrameIndex order, and their slot in `out`.
  std::array<int, kPoseFrameCount> slot{};
  slot.fill(-1);
  std::size_t n = 0;
  if (fd) {
    slot[kFrameFd] = static_cast<int>(n++);
  } else {
    for (std::uint8_t f = kFrameX; f <= kFramePhi; ++f) slot[f] = static_cast<int>(n++);
    if (m.has_acceleration) slot[kFrameAcc] = static_cast<int>(n++);
  }
  for (std::size_t i = 0; i < n; ++i) out[i] = CanFrame{};
  for (const auto& fs : kPoseFrames) {
    if (slot[fs.offset] < 0) continue;
    CanFrame& f = out[static_cast<std::size_t>(slot[fs.offset])];
    f.id = L.base_id + fs.offset;
    f.len = fs.length;
    f.flags = fs.fd ? static_cast<std::uint8_t>(CanFrame::kFd | CanFrame::kBrs) : 0;
  }
  PoseMessage copy = m;  // field_ptr needs a mutable message; values are only read
  for (const auto& sg : kPoseSignals) {
    if (slot[sg.frame] < 0) continue;
    std::uint8_t* d = out[static_cast<std::size_t>(slot[sg.frame])].data.data();
    std::int64_t raw = 0;
    if (sg.field == PoseField::Counter) {
      raw = m.counter & ((std::int64_t{1} << sg.bits) - 1);
    } else if (sg.field == PoseField::Flags) {
      raw = flags;
    } else {
      const double v = *field_ptr(copy, sg.field);
      const bool absent = (is_velocity(sg.field) && !m.has_velocity) ||
                          (is_acceleration(sg.field) && !m.has_acceleration);
      if (absent || !std::isfinite(v)) {
        raw = na_raw(sg.bits);
      } else {
        const double r = std::nearbyint(v / sg.factor);
        const double hi = std::ldexp(1.0, sg.bits - 1) - 1.0;
        if (!(r >= -hi && r <= hi)) {  // the most negative value is reserved
          status = PoseEncodeStatus::OutOfRange;
          return 0;
        }
        raw = static_cast<std::int64_t>(r);
      }
    }
    put_bits(d, sg.start_bit, sg.bits, static_cast<std::uint64_t>(raw));
  }
  status = PoseEncodeStatus::Ok;
  return n;
}

bool decode_pose(const PoseFrameLayout& L, const std::array<CanFrame, kPoseFrameCount>& frames,
                 std::uint8_t have, PoseMessage& out) {
  const bool fd = L.format == PoseFrameFormat::Fd;
  const std::uint8_t need_base = fd ? static_cast<std::uint8_t>(1u << kFrameFd)
                                    : static_cast<std::uint8_t>(0x0F);  // X, Y, Z, Phi
  if ((have & need_base) != need_base) return false;
  // Flags first: they decide whether the acceleration frame is needed.
  const std::uint8_t flags_frame = fd ? kFrameFd : kFrameX;
  std::uint8_t flags = 0;
  for (const auto& sg : kPoseSignals)
    if (sg.frame == flags_frame && sg.field == PoseField::Flags)
      flags = static_cast<std::uint8_t>(get_bits(frames[sg.frame].data.data(), sg.start_bit, sg.bits));
  std::uint8_t need = need_base;
  if (!fd && (flags & kFlagAcceleration)) need = static_cast<std::uint8_t>(need | (1u << kFrameAcc));
  if ((have & need) != need) return false;
  for (std::uint8_t f = 0; f < kPoseFrameCount; ++f)
    if ((need >> f) & 1u)
      if (frames[f].len < kPoseFrames[f].length) return false;

  PoseMessage m;
  m.has_velocity = (flags & kFlagVelocity) != 0;
  m.has_acceleration = (flags & kFlagAcceleration) != 0;
  bool counter_set = false;
  for (const auto& sg : kPoseSignals) {
    if (!((need >> sg.frame) & 1u)) continue;
    const std::uint64_t u = get_bits(frames[sg.frame].data.data(), sg.start_bit, sg.bits);
    if (sg.field == PoseField::Counter) {
      const auto c = static_cast<std::uint16_t>(u);
      if (counter_set && c != m.counter) return false;
      m.counter = c;
      counter_set = true;
      continue;
    }
    if (sg.field == PoseField::Flags) continue;
    std::int64_t raw = static_cast<std::int64_t>(u);
    if (sg.is_signed && sg.bits < 64 && ((u >> (sg.bits - 1)) & 1u))
      raw -= (std::int64_t{1} << sg.bits);
    double* dst = field_ptr(m, sg.field);
    if ((is_velocity(sg.field) && !m.has_velocity) ||
        (is_acceleration(sg.field) && !m.has_acceleration)) {
      *dst = 0.0;
    } else if (sg.is_signed && raw == na_raw(sg.bits)) {
      *dst = std::numeric_limits<double>::quiet_NaN();
    } else {
      *dst = static_cast<double>(raw) * sg.factor;
    }
  }
  out = m;
  return true;
}

bool PoseFrameAssembler::push(const CanFrame& f) {
  std::uint8_t idx = 0;
  if (f.error() || (f.flags & CanFrame::kExt) || !pose_frame_index(layout_, f.id, idx)) return false;
  if (f.len < kPoseFrames[idx].length || f.fd() != kPoseFrames[idx].fd) {
    ++malformed_;
    return true;
  }
  const std::uint16_t c = idx == kFrameFd ? canopen::get_u16(f.data.data()) : f.data[0];
  if (have_ != 0 && c != counter_) {
    ++dropped_partial_;
    have_ = 0;
  }
  counter_ = c;
  frames_[idx] = f;
  have_ = static_cast<std::uint8_t>(have_ | (1u << idx));
  return true;
}

PoseAssembleStatus PoseFrameAssembler::take(PoseMessage& out, std::uint64_t& rx_time_ns) {
  if (have_ == 0) return PoseAssembleStatus::None;
  if (!decode_pose(layout_, frames_, have_, out)) return PoseAssembleStatus::Incomplete;
  rx_time_ns = 0;
  for (std::uint8_t f = 0; f < kPoseFrameCount; ++f)
    if ((have_ >> f) & 1u)
      if (frames_[f].timestamp_ns > rx_time_ns) rx_time_ns = frames_[f].timestamp_ns;
  have_ = 0;
  return PoseAssembleStatus::Complete;
}

void PoseFrameAssembler::clear() { have_ = 0; }

}  // namespace delta::control
