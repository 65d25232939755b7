#pragma once
// Helpers shared by the libFuzzer targets: a reader over the fuzzer's bytes and the
// frame record format the seed corpus (tools/fuzz/make_corpus.py) is written in.
//
// Frame record (little-endian, as on the CAN wire):
//   id u32 | flags u8 (CanFrame::Flags bits) | len u8 | len data bytes
// `len` is reduced modulo 65: the transports never hand out more than 64 data bytes,
// so that is the precondition every decoder may rely on. Missing bytes at the end of
// the input read as zero, so every byte string is a valid input.
//
// FUZZ_CHECK(cond) aborts (a crash for libFuzzer, with the input saved) when a
// property that must hold for every input fails.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "delta/canopen/frame.hpp"

#define FUZZ_CHECK(cond)                                                               \
  do {                                                                                 \
    if (!(cond)) {                                                                     \
      std::fprintf(stderr, "%s:%d: property failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                    \
    }                                                                                  \
  } while (0)

namespace delta::fuzz {

class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}

  [[nodiscard]] bool empty() const { return i_ >= n_; }
  [[nodiscard]] std::size_t remaining() const { return i_ < n_ ? n_ - i_ : 0; }

  std::uint8_t u8() { return i_ < n_ ? p_[i_++] : std::uint8_t{0}; }
  std::uint16_t u16() {
    const std::uint16_t lo = u8();
    return static_cast<std::uint16_t>(lo | (u8() << 8));
  }
  std::uint32_t u32() {
    const std::uint32_t lo = u16();
    return lo | (static_cast<std::uint32_t>(u16()) << 16);
  }
  bool flag() { return (u8() & 1u) != 0; }

  /// One frame record (see the top of this file).
  canopen::CanFrame frame() {
    canopen::CanFrame f;
    f.id = u32();
    f.flags = u8();
    f.len = static_cast<std::uint8_t>(u8() % 65);
    for (std::size_t k = 0; k < f.len; ++k) f.data[k] = u8();
    return f;
  }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t i_ = 0;
};

/// True if the frame is one a transport could send: at most 8 bytes classic, an FD
/// length step (fd_padded_length) for FD, an 11-bit id unless extended.
inline bool sendable(const canopen::CanFrame& f) {
  if (f.fd()) {
    if (f.len > 64 || canopen::fd_padded_length(f.len) != f.len) return false;
  } else if (f.len > 8) {
    return false;
  }
  const std::uint32_t id_max = (f.flags & canopen::CanFrame::kExt) ? 0x1FFFFFFFu : 0x7FFu;
  return f.id <= id_max;
}

}  // namespace delta::fuzz
