#include "delta/canopen/sdo_client.hpp"

#include <cstdio>

#include "delta/canopen/cia301.hpp"

namespace delta::canopen {

int format_sdo_result(const SdoResult& r, char* buf, std::size_t size) {
  const char* op = r.write ? "write" : "read";
  switch (r.status) {
    case SdoStatus::Ok:
      return std::snprintf(buf, size, "node %u: SDO %s 0x%04X:%02X ok (0x%08X)", r.node, op,
                           r.index, r.sub, r.value);
    case SdoStatus::Abort:
      return std::snprintf(buf, size, "node %u: SDO %s 0x%04X:%02X aborted: 0x%08X %s", r.node,
                           op, r.index, r.sub, r.abort_code, sdo_abort_text(r.abort_code));
    case SdoStatus::Timeout:
      return std::snprintf(buf, size, "node %u: SDO %s 0x%04X:%02X timed out (0x%08X %s)", r.node,
                           op, r.index, r.sub, r.abort_code, sdo_abort_text(r.abort_code));
    case SdoStatus::Protocol:
      return std::snprintf(buf, size, "node %u: SDO %s 0x%04X:%02X protocol error (0x%08X %s)",
                           r.node, op, r.index, r.sub, r.abort_code, sdo_abort_text(r.abort_code));
  }
  return 0;
}

void SdoClient::reset(std::uint8_t node, std::int64_t timeout_ns) {
  node_ = node;
  timeout_ns_ = timeout_ns > 0 ? timeout_ns : 100'000'000;
  clear();
  results_dropped_ = 0;
  unexpected_ = 0;
}

void SdoClient::clear() {
  head_ = queued_ = 0;
  rhead_ = rcount_ = 0;
  active_ = sent_ = false;
  pending_abort_.reset();
}

bool SdoClient::submit(const SdoRequest& r) {
  if (queued_ >= kQueueCapacity) return false;
  queue_[(head_ + queued_) % kQueueCapacity] = r;
  ++queued_;
  return true;
}

void SdoClient::finish(const SdoResult& r) {
  active_ = sent_ = false;
  if (rcount_ >= kResultCapacity) {
    ++results_dropped_;
    return;
  }
  results_[(rhead_ + rcount_) % kResultCapacity] = r;
  ++rcount_;
}

std::optional<SdoResult> SdoClient::take_result() {
  if (rcount_ == 0) return std::nullopt;
  const SdoResult r = results_[rhead_];
  rhead_ = (rhead_ + 1) % kResultCapacity;
  --rcount_;
  return r;
}

bool SdoClient::on_frame(const CanFrame& f, std::uint64_t /*now_ns*/) {
  if (f.id != kSdoTxBase + node_ || (f.flags & CanFrame::kExt)) return false;
  if (!active_ || !sent_) {
    ++unexpected_;
    return true;
  }
  SdoResult r;
  r.node = node_;
  r.index = current_.index;
  r.sub = current_.sub;
  r.write = current_.write;
  r.tag = current_.tag;
  const auto m = parse_sdo(f, false);
  if (!m) {
    ++unexpected_;
    r.status = SdoStatus::Protocol;
    r.abort_code = kAbortCommandSpecifier;
    pending_abort_ = make_sdo_abort(node_, current_.index, current_.sub, r.abort_code, false);
    finish(r);
    return true;
  }
  if (m->index != current_.index || m->subindex != current_.sub) {
    // A response to something else: per CiA 301 the multiplexer must match.
    ++unexpected_;
    if (m->kind == SdoMsg::Kind::Abort) return true;  // a stale abort: ignore
    r.status = SdoStatus::Protocol;
    r.abort_code = kAbortGeneral;
    pending_abort_ = make_sdo_abort(node_, current_.index, current_.sub, r.abort_code, false);
    finish(r);
    return true;
  }
  switch (m->kind) {
    case SdoMsg::Kind::Abort:
      r.status = SdoStatus::Abort;
      r.abort_code = m->value;
      break;
    case SdoMsg::Kind::DownloadResponse:
      r.status = current_.write ? SdoStatus::Ok : SdoStatus::Protocol;
      break;
    case SdoMsg::Kind::UploadResponse:
      if (current_.write) {
        r.status = SdoStatus::Protocol;
      } else {
        r.status = SdoStatus::Ok;
        r.value = m->value;
        r.size = m->size;
      }
      break;
    default: r.status = SdoStatus::Protocol; break;
  }
  if (r.status == SdoStatus::Protocol) {
    r.abort_code = kAbortCommandSpecifier;
    pending_abort_ = make_sdo_abort(node_, current_.index, current_.sub, r.abort_code, false);
  }
  finish(r);
  return true;
}

std::optional<CanFrame> SdoClient::poll(std::uint64_t now_ns) {
  if (pending_abort_) {
    const CanFrame f = *pending_abort_;
    pending_abort_.reset();
    return f;
  }
  if (active_ && sent_ && now_ns >= deadline_ns_) {
    SdoResult r;
    r.node = node_;
    r.index = current_.index;
    r.sub = current_.sub;
    r.write = current_.write;
    r.tag = current_.tag;
    r.status = SdoStatus::Timeout;
    r.abort_code = kAbortTimeout;
    finish(r);
    return make_sdo_abort(node_, r.index, r.sub, kAbortTimeout, false);
  }
  if (!active_ && queued_ > 0) {
    current_ = queue_[head_];
    head_ = (head_ + 1) % kQueueCapacity;
    --queued_;
    active_ = sent_ = true;
    deadline_ns_ = now_ns + static_cast<std::uint64_t>(timeout_ns_);
    return current_.write
               ? make_sdo_download(node_, current_.index, current_.sub, current_.value, current_.size)
               : make_sdo_upload(node_, current_.index, current_.sub);
  }
  return std::nullopt;
}

}  // namespace delta::canopen
