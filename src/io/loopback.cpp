// The in-process loopback bus (see delta/io/loopback.hpp).
#include "delta/io/loopback.hpp"

#include <time.h>

#include "delta/io/can_error.hpp"

namespace delta::io {

std::uint64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ULL + static_cast<std::uint64_t>(ts.tv_nsec);
}

bool valid_frame(const CanFrame& f) noexcept {
  if (f.flags & CanFrame::kExt) {
    if (f.id > kEffMask) return false;
  } else if (f.id > kSffMask) {
    return false;
  }
  if (f.flags & CanFrame::kFd) {
    if (f.flags & CanFrame::kRtr) return false;
    const unsigned n = f.len;
    return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
  }
  if (f.flags & CanFrame::kBrs) return false;  // bit-rate switch exists only in FD
  return f.len <= 8;
}

namespace {
std::size_t round_up_pow2(std::size_t v) {
  std::size_t p = 2;
  while (p < v) p <<= 1;
  return p;
}
}  // namespace

LoopbackBus::LoopbackBus(std::size_t ports, std::size_t queue_capacity)
    : n_(ports < 1 ? 1 : ports), cap_(round_up_pow2(queue_capacity)) {
  rings_ = std::make_unique<Ring[]>(n_ * n_);
  // Diagonal rings (a port to itself) are never used and get no storage.
  storage_ = std::make_unique<Slot[]>(n_ * (n_ - 1) * cap_ + 1);
  std::size_t k = 0;
  for (std::size_t from = 0; from < n_; ++from) {
    for (std::size_t to = 0; to < n_; ++to) {
      if (from == to) continue;
      ring(from, to).slots = &storage_[k * cap_];
      ++k;
    }
  }
  attached_ = std::make_unique<std::atomic<bool>[]>(n_);
  ports_.reserve(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    attached_[i].store(true, std::memory_order_relaxed);
    ports_.push_back(std::make_unique<LoopbackPort>(*this, i));
  }
}

LoopbackBus::~LoopbackBus() = default;

void LoopbackPort::detach() noexcept { bus_->attached_[index_].store(false, std::memory_order_release); }

SendResult LoopbackPort::send(const CanFrame& f) noexcept {
  LoopbackBus& b = *bus_;
  if (!valid_frame(f)) {
    ++stats_.tx_errors;
    return SendResult::Error;
  }
  // This port is the only producer on its outgoing rings, so free space seen here can
  // only grow until we write: checking all first makes the send all-or-nothing.
  for (std::size_t to = 0; to < b.n_; ++to) {
    if (to == index_ || !b.attached_[to].load(std::memory_order_acquire)) continue;
    LoopbackBus::Ring& r = b.ring(index_, to);
    const std::uint64_t tail = r.tail.load(std::memory_order_relaxed);
    if (tail - r.head.load(std::memory_order_acquire) >= b.cap_) {
      ++stats_.tx_dropped;
      return SendResult::QueueFull;
    }
  }
  const std::uint64_t seq = b.seq_.fetch_add(1, std::memory_order_acq_rel);
  const std::uint64_t now = monotonic_ns();
  for (std::size_t to = 0; to < b.n_; ++to) {
    if (to == index_ || !b.attached_[to].load(std::memory_order_acquire)) continue;
    LoopbackBus::Ring& r = b.ring(index_, to);
    const std::uint64_t tail = r.tail.load(std::memory_order_relaxed);
    LoopbackBus::Slot& s = r.slots[tail & (b.cap_ - 1)];
    s.frame = f;
    s.frame.timestamp_ns = now;
    s.seq = seq;
    r.tail.store(tail + 1, std::memory_order_release);
  }
  ++stats_.tx_frames;
  return SendResult::Ok;
}

std::size_t LoopbackPort::receive(CanFrame* out, std::size_t max) noexcept {
  LoopbackBus& b = *bus_;
  std::size_t taken = 0;
  while (taken < max) {
    // Oldest head among the incoming rings.
    LoopbackBus::Ring* best = nullptr;
    std::uint64_t best_seq = 0;
    for (std::size_t from = 0; from < b.n_; ++from) {
      if (from == index_) continue;
      LoopbackBus::Ring& r = b.ring(from, index_);
      const std::uint64_t head = r.head.load(std::memory_order_relaxed);
      if (head == r.tail.load(std::memory_order_acquire)) continue;
      const std::uint64_t seq = r.slots[head & (b.cap_ - 1)].seq;
      if (best == nullptr || seq < best_seq) {
        best = &r;
        best_seq = seq;
      }
    }
    if (best == nullptr) break;
    const std::uint64_t head = best->head.load(std::memory_order_relaxed);
    const CanFrame& f = best->slots[head & (b.cap_ - 1)].frame;
    if (f.error()) {
      if ((f.id & err_mask_) != 0) {
        CanErrorInfo info;
        decode_error_frame(f, info);
        count_error(info, stats_);
        out[taken++] = f;
        ++stats_.rx_frames;
      }
    } else if (filters_.accepts(f)) {
      out[taken++] = f;
      ++stats_.rx_frames;
    } else {
      ++stats_.rx_filtered;
    }
    best->head.store(head + 1, std::memory_order_release);
  }
  return taken;
}

bool LoopbackPort::wait_readable(std::int64_t timeout_ns) noexcept {
  LoopbackBus& b = *bus_;
  const std::uint64_t start = monotonic_ns();
  for (;;) {
    for (std::size_t from = 0; from < b.n_; ++from) {
      if (from == index_) continue;
      LoopbackBus::Ring& r = b.ring(from, index_);
      if (r.head.load(std::memory_order_relaxed) != r.tail.load(std::memory_order_acquire)) return true;
    }
    if (timeout_ns >= 0 && monotonic_ns() - start >= static_cast<std::uint64_t>(timeout_ns)) return false;
    timespec pause{0, 20000};
    nanosleep(&pause, nullptr);
  }
}

}  // namespace delta::io
