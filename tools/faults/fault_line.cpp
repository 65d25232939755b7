// The fault schedule of one bridge direction; see fault_line.hpp.
#include "fault_line.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "delta/config/parse_number.hpp"

namespace delta::faults {

namespace {
constexpr std::uint32_t kSyncId = 0x080;

bool is_sync(const CanFrame& f) {
  return f.id == kSyncId && (f.flags & (CanFrame::kExt | CanFrame::kRtr | CanFrame::kErr)) == 0;
}

void check_p(double p, const char* what) {
  if (!(p >= 0.0 && p <= 1.0)) throw std::invalid_argument(std::string(what) + " must be a probability in [0, 1]");
}
}  // namespace

FaultLine::FaultLine(LineOptions opt, std::int64_t start_ns)
    : opt_(std::move(opt)), start_ns_(start_ns), rng_(opt_.seed), armed_(!opt_.wait_for_arm), q_(kQueue) {
  check_p(opt_.drop_p, "drop probability");
  check_p(opt_.dup_p, "duplicate probability");
  check_p(opt_.reorder_p, "reorder probability");
  if (opt_.burst_every > 0 && (opt_.burst_len == 0 || opt_.burst_len > opt_.burst_every))
    throw std::invalid_argument("burst: K frames out of every M needs 0 < K <= M");
  if (opt_.burst_every == 0 && opt_.burst_len != 0) throw std::invalid_argument("burst: K given without M");
  if (opt_.delay_ns < 0 || opt_.start_after_ns < 0 || opt_.reorder_hold_max_ns <= 0)
    throw std::invalid_argument("times must be >= 0 (reorder hold > 0)");
  for (const auto& r : opt_.ids)
    if (r.lo > r.hi) throw std::invalid_argument("identifier range with lo > hi");
}

bool FaultLine::subject(const CanFrame& f, std::int64_t now_ns) noexcept {
  if (!active_) {
    if (armed_ && now_ns - start_ns_ >= opt_.start_after_ns && n_.syncs >= opt_.start_after_syncs) active_ = true;
    else return false;
  }
  if (opt_.ids.empty()) return true;
  for (const auto& r : opt_.ids)
    if (f.id >= r.lo && f.id <= r.hi) return true;
  return false;
}

void FaultLine::enqueue(const CanFrame& f, std::int64_t due_ns) noexcept {
  if (size_ == q_.size()) {
    ++n_.overflow;
    return;
  }
  q_[(head_ + size_) % q_.size()] = Item{f, due_ns};
  ++size_;
}

void FaultLine::push(const CanFrame& f, std::int64_t now_ns) noexcept {
  ++n_.in;
  const bool subj = subject(f, now_ns);
  // The SYNC count that activates faults counts SYNCs before this frame; this one counts
  // for the frames after it.
  if (is_sync(f)) ++n_.syncs;
  if (!subj) {
    enqueue(f, now_ns + (opt_.delay_all ? opt_.delay_ns : 0));
    return;
  }
  ++n_.subject;
  const std::uint64_t i = index_++;
  const double u_drop = rng_.uniform();
  const double u_dup = rng_.uniform();
  const double u_reorder = rng_.uniform();
  if (opt_.burst_every > 0 && (i % opt_.burst_every) < opt_.burst_len) {
    ++n_.dropped_burst;
    return;
  }
  if (u_drop < opt_.drop_p) {
    ++n_.dropped_random;
    return;
  }
  const std::int64_t due = now_ns + opt_.delay_ns;
  if (opt_.delay_ns > 0) ++n_.delayed;
  const bool dup = u_dup < opt_.dup_p;
  if (held_) {
    enqueue(f, due);
    if (dup) {
      enqueue(f, due);
      ++n_.duplicated;
    }
    enqueue(hold_.f, std::max(hold_.due_ns, due));
    held_ = false;
    ++n_.reordered;
    return;
  }
  if (u_reorder < opt_.reorder_p && !dup) {
    held_ = true;
    hold_ = Item{f, due};
    return;
  }
  enqueue(f, due);
  if (dup) {
    enqueue(f, due);
    ++n_.duplicated;
  }
}

std::size_t FaultLine::pop_due(std::int64_t now_ns, CanFrame* out, std::size_t max) noexcept {
  // A held frame whose neighbour did not come in time leaves alone.
  if (held_ && now_ns - (hold_.due_ns - opt_.delay_ns) >= opt_.reorder_hold_max_ns) {
    enqueue(hold_.f, std::max(hold_.due_ns, now_ns));
    held_ = false;
  }
  std::size_t k = 0;
  while (k < max && size_ > 0 && q_[head_].due_ns <= now_ns) {
    out[k++] = q_[head_].f;
    head_ = (head_ + 1) % q_.size();
    --size_;
  }
  n_.out += k;
  return k;
}

std::int64_t FaultLine::next_due_ns() const noexcept {
  std::int64_t t = -1;
  if (size_ > 0) t = q_[head_].due_ns;
  if (held_) {
    const std::int64_t h = hold_.due_ns - opt_.delay_ns + opt_.reorder_hold_max_ns;
    t = t < 0 ? h : std::min(t, h);
  }
  return t;
}

std::vector<IdRange> parse_id_ranges(const std::string& s) {
  std::vector<IdRange> out;
  std::stringstream ss(s);
  std::string item;
  auto num = [&](const std::string& t) {
    unsigned long v = 0;
    if (!delta::config::parse_unsigned(t, v) || v > 0x1FFFFFFF)
      throw std::invalid_argument("identifier '" + t + "' in '" + s + "'");
    return static_cast<std::uint32_t>(v);
  };
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto d = item.find('-');
    IdRange r;
    if (d == std::string::npos) {
      r.lo = r.hi = num(item);
    } else {
      r.lo = num(item.substr(0, d));
      r.hi = num(item.substr(d + 1));
    }
    if (r.lo > r.hi) throw std::invalid_argument("range '" + item + "' has lo > hi");
    out.push_back(r);
  }
  if (out.empty()) throw std::invalid_argument("no identifiers in '" + s + "'");
  return out;
}

std::string describe(const std::string& name, const LineCounts& c) {
  char b[512];
  std::snprintf(b, sizeof b,
                "%s: in %llu, subject %llu, out %llu, dropped %llu (random %llu, burst %llu, overflow %llu), "
                "duplicated %llu, reordered %llu, delayed %llu, syncs %llu",
                name.c_str(), static_cast<unsigned long long>(c.in), static_cast<unsigned long long>(c.subject),
                static_cast<unsigned long long>(c.out), static_cast<unsigned long long>(c.dropped()),
                static_cast<unsigned long long>(c.dropped_random), static_cast<unsigned long long>(c.dropped_burst),
                static_cast<unsigned long long>(c.overflow), static_cast<unsigned long long>(c.duplicated),
                static_cast<unsigned long long>(c.reordered), static_cast<unsigned long long>(c.delayed),
                static_cast<unsigned long long>(c.syncs));
  return b;
}

}  // namespace delta::faults
