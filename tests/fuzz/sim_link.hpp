#pragma once
// A tiny fixed-capacity frame collector for the simulated drives' FrameSink, used by
// the fuzz targets that drive SimDrive directly (no transport, no threads).
#include <array>
#include <cstddef>

#include "delta/sim/drives/sim_drive.hpp"
#include "fuzz_input.hpp"

namespace delta::fuzz {

class Collector final : public sim::drives::FrameSink {
 public:
  static constexpr std::size_t kCapacity = 256;
  void emit(const canopen::CanFrame& f) noexcept override {
    FUZZ_CHECK(sendable(f));  // a drive never puts an impossible frame on the bus
    if (n_ < kCapacity) frames_[n_++] = f;
    else ++dropped_;
  }
  void clear() { n_ = 0; }
  [[nodiscard]] std::size_t size() const { return n_; }
  [[nodiscard]] const canopen::CanFrame& operator[](std::size_t i) const { return frames_[i]; }
  [[nodiscard]] std::size_t dropped() const { return dropped_; }

 private:
  std::array<canopen::CanFrame, kCapacity> frames_{};
  std::size_t n_ = 0;
  std::size_t dropped_ = 0;
};

}  // namespace delta::fuzz
