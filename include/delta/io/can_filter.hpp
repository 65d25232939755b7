#pragma once
// Receive acceptance filters with the semantics of SocketCAN's CAN_RAW_FILTER, shared by
// the SocketCAN transport (which also hands them to the kernel) and the loopback bus.
//
// Identifiers and masks use the kernel's can_id encoding: bits 0..28 the identifier
// (11 bits for standard frames), bit 31 "extended frame", bit 30 "remote request". A frame
// matches a filter when (frame_id & mask) == (filter.id & mask); an inverted filter matches
// when that is false. A frame is accepted when it matches at least one filter. A mask that
// does not include kEffFlag matches standard and extended frames alike, exactly as in the
// kernel. Error frames are not subject to these filters (see the error mask instead).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "delta/canopen/frame.hpp"

namespace delta::io {

inline constexpr std::uint32_t kEffFlag = 0x80000000U;  ///< CAN_EFF_FLAG
inline constexpr std::uint32_t kRtrFlag = 0x40000000U;  ///< CAN_RTR_FLAG
inline constexpr std::uint32_t kErrFlag = 0x20000000U;  ///< CAN_ERR_FLAG
inline constexpr std::uint32_t kSffMask = 0x000007FFU;  ///< CAN_SFF_MASK
inline constexpr std::uint32_t kEffMask = 0x1FFFFFFFU;  ///< CAN_EFF_MASK

struct CanFilter {
  std::uint32_t id = 0;    ///< identifier (+ kEffFlag / kRtrFlag), kernel encoding
  std::uint32_t mask = 0;  ///< bits that must match; 0 accepts everything
  bool invert = false;     ///< CAN_INV_FILTER: accept frames that do NOT match

  /// Exactly one standard (11-bit) identifier, data frames only.
  static constexpr CanFilter exact(std::uint32_t sff_id) {
    return {sff_id & kSffMask, kSffMask | kEffFlag | kRtrFlag, false};
  }
  /// A range of standard identifiers sharing the bits in `mask` (e.g. 0x180 / 0x780 with
  /// the node bits free), data frames only.
  static constexpr CanFilter masked(std::uint32_t sff_id, std::uint32_t sff_mask) {
    return {sff_id & sff_mask & kSffMask, (sff_mask & kSffMask) | kEffFlag | kRtrFlag, false};
  }
  /// Everything (the default of a new raw socket).
  static constexpr CanFilter all() { return {0, 0, false}; }
};

/// The frame's identifier in kernel encoding (identifier plus EFF/RTR flag bits).
constexpr std::uint32_t kernel_can_id(const canopen::CanFrame& f) {
  std::uint32_t id = (f.flags & canopen::CanFrame::kExt) ? ((f.id & kEffMask) | kEffFlag)
                                                          : (f.id & kSffMask);
  if (f.flags & canopen::CanFrame::kRtr) id |= kRtrFlag;
  return id;
}

constexpr bool matches(const CanFilter& flt, std::uint32_t kernel_id) {
  const bool eq = (kernel_id & flt.mask) == (flt.id & flt.mask);
  return flt.invert ? !eq : eq;
}

/// A small fixed-capacity filter list (no heap). An empty list accepts nothing, as in the
/// kernel when CAN_RAW_FILTER is set with length 0; a new list holds one accept-all filter.
class FilterSet {
 public:
  static constexpr std::size_t kMax = 32;

  FilterSet() { filters_[0] = CanFilter::all(); }

  /// Replace the list. Returns false (and leaves the list unchanged) if there are more
  /// than kMax filters.
  bool assign(std::span<const CanFilter> filters) noexcept {
    if (filters.size() > kMax) return false;
    for (std::size_t i = 0; i < filters.size(); ++i) filters_[i] = filters[i];
    count_ = filters.size();
    return true;
  }
  [[nodiscard]] std::span<const CanFilter> filters() const noexcept { return {filters_.data(), count_}; }

  /// True if a data/remote frame passes. Error frames (kErr) always pass here.
  [[nodiscard]] bool accepts(const canopen::CanFrame& f) const noexcept {
    if (f.flags & canopen::CanFrame::kErr) return true;
    const std::uint32_t id = kernel_can_id(f);
    for (std::size_t i = 0; i < count_; ++i) {
      if (matches(filters_[i], id)) return true;
    }
    return false;
  }

 private:
  std::array<CanFilter, kMax> filters_{};
  std::size_t count_ = 1;
};

}  // namespace delta::io
