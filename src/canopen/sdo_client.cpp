#include "delta/canopen/sdo_client.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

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
  phase_ = Phase::Idle;
  sent_ = false;
  out_.reset();
}

bool SdoClient::submit(const SdoRequest& r) {
  if (queued_ >= kQueueCapacity) return false;
  if (r.write && (r.size < 1 || r.size > kSdoMaxData)) return false;
  queue_[(head_ + queued_) % kQueueCapacity] = r;
  ++queued_;
  return true;
}

bool SdoClient::write_bytes(std::uint16_t index, std::uint8_t sub, const std::uint8_t* bytes, std::size_t n,
                            std::uint32_t tag) {
  if (n < 1 || n > kSdoMaxData || bytes == nullptr) return false;
  SdoRequest r;
  r.index = index;
  r.sub = sub;
  r.write = true;
  r.size = static_cast<std::uint8_t>(n);
  r.tag = tag;
  std::memcpy(r.data.data(), bytes, n);
  for (std::size_t i = 0; i < n && i < 4; ++i) r.value |= static_cast<std::uint32_t>(bytes[i]) << (8 * i);
  return submit(r);
}

SdoResult SdoClient::result_base() const {
  SdoResult r;
  r.node = node_;
  r.index = current_.index;
  r.sub = current_.sub;
  r.write = current_.write;
  r.tag = current_.tag;
  return r;
}

void SdoClient::finish(SdoResult r) {
  phase_ = Phase::Idle;
  sent_ = false;
  if (rcount_ >= kResultCapacity) {
    ++results_dropped_;
    return;
  }
  results_[(rhead_ + rcount_) % kResultCapacity] = r;
  ++rcount_;
}

void SdoClient::fail(SdoStatus st, std::uint32_t code, bool send_abort) {
  SdoResult r = result_base();
  r.status = st;
  r.abort_code = code;
  r.segmented = phase_ == Phase::DownloadSegment || phase_ == Phase::UploadSegment;
  if (send_abort) out_ = make_sdo_abort(node_, current_.index, current_.sub, code, false);
  finish(r);
}

CanFrame SdoClient::next_download_segment() const {
  const std::size_t n = std::min<std::size_t>(7, current_.size - pos_);
  return make_sdo_download_segment(node_, toggle_, current_.data.data() + pos_, n, pos_ + n >= current_.size);
}

std::optional<SdoResult> SdoClient::take_result() {
  if (rcount_ == 0) return std::nullopt;
  const SdoResult r = results_[rhead_];
  rhead_ = (rhead_ + 1) % kResultCapacity;
  --rcount_;
  return r;
}

void SdoClient::on_initiate_response(const SdoFrame& m) {
  const bool segmented_write = current_.write && current_.size > 4;
  if (current_.write) {
    if (m.kind != SdoFrame::Kind::DownloadInitAck) {
      fail(SdoStatus::Protocol, kAbortCommandSpecifier, true);
      return;
    }
    if (!segmented_write) {
      finish(result_base());
      return;
    }
    phase_ = Phase::DownloadSegment;
    pos_ = 0;
    toggle_ = false;
    sent_ = false;
    out_ = next_download_segment();
    return;
  }
  if (m.kind != SdoFrame::Kind::UploadInitResponse) {
    fail(SdoStatus::Protocol, kAbortCommandSpecifier, true);
    return;
  }
  if (m.expedited) {
    SdoResult r = result_base();
    r.size = m.size_indicated ? m.len : 0;
    r.length = m.len;
    std::memcpy(r.data.data(), m.data.data(), 4);
    for (std::size_t i = 0; i < m.len; ++i) r.value |= static_cast<std::uint32_t>(m.data[i]) << (8 * i);
    finish(r);
    return;
  }
  upload_ = result_base();
  upload_.segmented = true;
  size_known_ = m.size_indicated;
  size_ = m.size;
  pos_ = 0;
  toggle_ = false;
  phase_ = Phase::UploadSegment;
  sent_ = false;
  out_ = make_sdo_upload_segment_request(node_, toggle_);
}

bool SdoClient::on_frame(const CanFrame& f, std::uint64_t /*now_ns*/) {
  if (f.id != kSdoTxBase + node_ || (f.flags & CanFrame::kExt)) return false;
  if (phase_ == Phase::Idle || !sent_) {
    ++unexpected_;
    return true;
  }
  const auto m = parse_sdo_frame(f, false);
  if (!m) {
    ++unexpected_;
    fail(SdoStatus::Protocol, kAbortCommandSpecifier, true);
    return true;
  }
  const bool mux_ok = m->index == current_.index && m->sub == current_.sub;
  if (m->kind == SdoFrame::Kind::Abort) {
    if (!mux_ok) {  // a stale abort of another transfer: ignore
      ++unexpected_;
      return true;
    }
    SdoResult r = result_base();
    r.status = SdoStatus::Abort;
    r.abort_code = m->abort_code;
    r.segmented = phase_ != Phase::Initiate;
    finish(r);
    return true;
  }
  switch (phase_) {
    case Phase::Initiate:
      if ((m->kind == SdoFrame::Kind::DownloadInitAck || m->kind == SdoFrame::Kind::UploadInitResponse) && !mux_ok) {
        // A response to something else: per CiA 301 the multiplexer must match.
        ++unexpected_;
        fail(SdoStatus::Protocol, kAbortGeneral, true);
        return true;
      }
      on_initiate_response(*m);
      return true;
    case Phase::DownloadSegment: {
      if (m->kind != SdoFrame::Kind::DownloadSegmentAck) {
        fail(SdoStatus::Protocol, kAbortCommandSpecifier, true);
        return true;
      }
      if (m->toggle != toggle_) {
        fail(SdoStatus::Protocol, kAbortToggle, true);
        return true;
      }
      pos_ += std::min<std::size_t>(7, current_.size - pos_);
      if (pos_ >= current_.size) {
        SdoResult r = result_base();
        r.segmented = true;
        finish(r);
        return true;
      }
      toggle_ = !toggle_;
      sent_ = false;
      out_ = next_download_segment();
      return true;
    }
    case Phase::UploadSegment: {
      if (m->kind != SdoFrame::Kind::UploadSegment) {
        fail(SdoStatus::Protocol, kAbortCommandSpecifier, true);
        return true;
      }
      if (m->toggle != toggle_) {
        fail(SdoStatus::Protocol, kAbortToggle, true);
        return true;
      }
      for (std::size_t i = 0; i < m->len; ++i, ++pos_)
        if (pos_ < upload_.data.size()) upload_.data[pos_] = m->data[i];
      if (size_known_ && pos_ > size_) {
        fail(SdoStatus::Protocol, kAbortLengthMismatch, true);
        return true;
      }
      if (!m->last) {
        toggle_ = !toggle_;
        sent_ = false;
        out_ = make_sdo_upload_segment_request(node_, toggle_);
        return true;
      }
      if (size_known_ && pos_ != size_) {
        fail(SdoStatus::Protocol, kAbortLengthMismatch, true);
        return true;
      }
      upload_.length = static_cast<std::uint32_t>(pos_);
      for (std::size_t i = 0; i < 4 && i < pos_; ++i) upload_.value |= static_cast<std::uint32_t>(upload_.data[i]) << (8 * i);
      finish(upload_);
      return true;
    }
    case Phase::Idle: break;
  }
  return true;
}

std::optional<CanFrame> SdoClient::poll(std::uint64_t now_ns) {
  if (out_) {
    const CanFrame f = *out_;
    out_.reset();
    if (phase_ != Phase::Idle) {  // the next frame of the transfer: its own time-out
      sent_ = true;
      deadline_ns_ = now_ns + static_cast<std::uint64_t>(timeout_ns_);
    }
    return f;
  }
  if (phase_ != Phase::Idle && sent_ && now_ns >= deadline_ns_) {
    fail(SdoStatus::Timeout, kAbortTimeout, false);
    return make_sdo_abort(node_, current_.index, current_.sub, kAbortTimeout, false);
  }
  if (phase_ == Phase::Idle && queued_ > 0) {
    current_ = queue_[head_];
    head_ = (head_ + 1) % kQueueCapacity;
    --queued_;
    phase_ = Phase::Initiate;
    sent_ = true;
    deadline_ns_ = now_ns + static_cast<std::uint64_t>(timeout_ns_);
    if (!current_.write) return make_sdo_upload(node_, current_.index, current_.sub);
    if (current_.size <= 4) return make_sdo_download(node_, current_.index, current_.sub, current_.value, current_.size);
    return make_sdo_download_init_segmented(node_, current_.index, current_.sub, current_.size);
  }
  return std::nullopt;
}

}  // namespace delta::canopen
