#include "delta/canopen/sdo_segmented.hpp"

#include <algorithm>
#include <cstring>

#include "delta/canopen/cia301.hpp"

namespace delta::canopen {

namespace {

CanFrame sdo8(std::uint32_t id, std::uint8_t cmd) {
  CanFrame f;
  f.id = id;
  f.len = 8;
  f.data[0] = cmd;
  return f;
}

CanFrame initiate(std::uint32_t id, std::uint8_t cmd, std::uint16_t index, std::uint8_t sub, std::uint32_t size) {
  CanFrame f = sdo8(id, cmd);
  put_u16(&f.data[1], index);
  f.data[3] = sub;
  put_u32(&f.data[4], size);
  return f;
}

CanFrame segment(std::uint32_t id, std::uint8_t cs, bool toggle, const std::uint8_t* data, std::size_t n, bool last) {
  n = std::min<std::size_t>(n, 7);
  const auto cmd = static_cast<std::uint8_t>((cs << 5) | (toggle ? 0x10 : 0) | ((7 - n) << 1) | (last ? 1 : 0));
  CanFrame f = sdo8(id, cmd);
  if (n > 0 && data != nullptr) std::memcpy(&f.data[1], data, n);
  return f;
}

}  // namespace

CanFrame make_sdo_download_init_segmented(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                          std::uint32_t size) {
  return initiate(kSdoRxBase + node, 0x21, index, sub, size);
}

CanFrame make_sdo_download_segment(std::uint8_t node, bool toggle, const std::uint8_t* data, std::size_t n,
                                   bool last) {
  return segment(kSdoRxBase + node, 0, toggle, data, n, last);
}

CanFrame make_sdo_download_segment_response(std::uint8_t node, bool toggle) {
  return sdo8(kSdoTxBase + node, static_cast<std::uint8_t>(0x20 | (toggle ? 0x10 : 0)));
}

CanFrame make_sdo_upload_init_segmented(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                        std::uint32_t size) {
  return initiate(kSdoTxBase + node, 0x41, index, sub, size);
}

CanFrame make_sdo_upload_segment_request(std::uint8_t node, bool toggle) {
  return sdo8(kSdoRxBase + node, static_cast<std::uint8_t>(0x60 | (toggle ? 0x10 : 0)));
}

CanFrame make_sdo_upload_segment(std::uint8_t node, bool toggle, const std::uint8_t* data, std::size_t n,
                                 bool last) {
  return segment(kSdoTxBase + node, 0, toggle, data, n, last);
}

std::optional<SdoFrame> parse_sdo_frame(const CanFrame& f, bool request) {
  if ((f.flags & (CanFrame::kRtr | CanFrame::kErr | CanFrame::kExt | CanFrame::kFd)) != 0 || f.len != 8)
    return std::nullopt;
  const std::uint32_t base = request ? kSdoRxBase : kSdoTxBase;
  if (f.id <= base || f.id > base + 127) return std::nullopt;
  const std::uint8_t cmd = f.data[0];
  const unsigned cs = cmd >> 5;
  SdoFrame m;
  auto mux = [&] {
    m.index = get_u16(&f.data[1]);
    m.sub = f.data[3];
  };
  auto init = [&](SdoFrame::Kind k) {
    m.kind = k;
    mux();
    m.expedited = (cmd & 0x02) != 0;
    m.size_indicated = (cmd & 0x01) != 0;
    if ((cmd & 0x10) != 0) return false;  // x: reserved
    if (m.expedited) {
      const unsigned n = (cmd >> 2) & 0x03;
      m.len = static_cast<std::uint8_t>(m.size_indicated ? 4 - n : 4);
      m.size = m.len;
      std::memcpy(m.data.data(), &f.data[4], 4);
    } else {
      if ((cmd & 0x0C) != 0) return false;  // n only with e = 1
      m.size = m.size_indicated ? get_u32(&f.data[4]) : 0;
    }
    return true;
  };
  auto seg = [&](SdoFrame::Kind k) {
    m.kind = k;
    m.toggle = (cmd & 0x10) != 0;
    m.last = (cmd & 0x01) != 0;
    m.len = static_cast<std::uint8_t>(7 - ((cmd >> 1) & 0x07));
    std::memcpy(m.data.data(), &f.data[1], 7);
  };
  if (cs == 4) {
    if (cmd != 0x80) return std::nullopt;
    m.kind = SdoFrame::Kind::Abort;
    mux();
    m.abort_code = get_u32(&f.data[4]);
    return m;
  }
  if (request) {
    switch (cs) {
      case 0: seg(SdoFrame::Kind::DownloadSegment); return m;
      case 1: return init(SdoFrame::Kind::DownloadInit) ? std::optional<SdoFrame>(m) : std::nullopt;
      case 2:
        if (cmd != 0x40) return std::nullopt;
        m.kind = SdoFrame::Kind::UploadInit;
        mux();
        return m;
      case 3:
        if ((cmd & 0x0F) != 0) return std::nullopt;
        m.kind = SdoFrame::Kind::UploadSegmentRequest;
        m.toggle = (cmd & 0x10) != 0;
        return m;
      default: return std::nullopt;  // 5, 6: block transfers
    }
  }
  switch (cs) {
    case 0: seg(SdoFrame::Kind::UploadSegment); return m;
    case 1:
      if ((cmd & 0x0F) != 0) return std::nullopt;
      m.kind = SdoFrame::Kind::DownloadSegmentAck;
      m.toggle = (cmd & 0x10) != 0;
      return m;
    case 2: return init(SdoFrame::Kind::UploadInitResponse) ? std::optional<SdoFrame>(m) : std::nullopt;
    case 3:
      if (cmd != 0x60) return std::nullopt;
      m.kind = SdoFrame::Kind::DownloadInitAck;
      mux();
      return m;
    default: return std::nullopt;
  }
}

// ---- server ---------------------------------------------------------------------------

void SdoServer::reset(std::uint8_t node) {
  node_ = node;
  state_ = State::Idle;
  pos_ = size_ = 0;
}

CanFrame SdoServer::abort(std::uint32_t code) noexcept {
  state_ = State::Idle;
  return make_sdo_abort(node_, index_, sub_, code, true);
}

std::optional<CanFrame> SdoServer::on_request(const CanFrame& f, SdoObjectAccess& od) noexcept {
  const auto m = parse_sdo_frame(f, true);
  if (!m) {
    // An unknown command: abort it (never answer an abort with one).
    if (f.len == 8 && (f.data[0] >> 5) != kSdoAbort) {
      index_ = get_u16(&f.data[1]);
      sub_ = f.data[3];
      return abort(kAbortCommandSpecifier);
    }
    return std::nullopt;
  }
  switch (m->kind) {
    case SdoFrame::Kind::Abort:
      state_ = State::Idle;
      return std::nullopt;
    case SdoFrame::Kind::DownloadInit: {
      index_ = m->index;
      sub_ = m->sub;
      state_ = State::Idle;
      if (m->expedited) {
        if (const std::uint32_t ac = od.sdo_write(index_, sub_, m->data.data(), m->len, m->size_indicated))
          return abort(ac);
        return make_sdo_download_response(node_, index_, sub_);
      }
      if (m->size_indicated && m->size > kCapacity) return abort(kAbortOutOfMemory);
      state_ = State::Download;
      size_known_ = m->size_indicated;
      size_ = m->size;
      pos_ = 0;
      toggle_ = false;
      return make_sdo_download_response(node_, index_, sub_);
    }
    case SdoFrame::Kind::DownloadSegment: {
      if (state_ != State::Download) return abort(kAbortCommandSpecifier);
      if (m->toggle != toggle_) return abort(kAbortToggle);
      if (pos_ + m->len > kCapacity) return abort(kAbortOutOfMemory);
      if (size_known_ && pos_ + m->len > size_) return abort(kAbortLengthMismatch);
      std::memcpy(buf_.data() + pos_, m->data.data(), m->len);
      pos_ += m->len;
      const bool t = toggle_;
      toggle_ = !toggle_;
      if (m->last) {
        state_ = State::Idle;
        if (size_known_ && pos_ != size_) return abort(kAbortLengthMismatch);
        if (const std::uint32_t ac = od.sdo_write(index_, sub_, buf_.data(), pos_, true)) return abort(ac);
      }
      return make_sdo_download_segment_response(node_, t);
    }
    case SdoFrame::Kind::UploadInit: {
      index_ = m->index;
      sub_ = m->sub;
      state_ = State::Idle;
      std::size_t len = 0;
      if (const std::uint32_t ac = od.sdo_read(index_, sub_, buf_.data(), buf_.size(), len)) return abort(ac);
      if (len > buf_.size()) return abort(kAbortOutOfMemory);
      if (len > 0 && len <= 4) {
        std::uint32_t v = 0;
        for (std::size_t i = 0; i < len; ++i) v |= static_cast<std::uint32_t>(buf_[i]) << (8 * i);
        return make_sdo_upload_response(node_, index_, sub_, v, static_cast<std::uint8_t>(len));
      }
      state_ = State::Upload;
      size_ = len;
      pos_ = 0;
      toggle_ = false;
      return make_sdo_upload_init_segmented(node_, index_, sub_, static_cast<std::uint32_t>(len));
    }
    case SdoFrame::Kind::UploadSegmentRequest: {
      if (state_ != State::Upload) return abort(kAbortCommandSpecifier);
      if (m->toggle != toggle_) return abort(kAbortToggle);
      const std::size_t n = std::min<std::size_t>(7, size_ - pos_);
      const bool last = pos_ + n >= size_;
      const CanFrame r = make_sdo_upload_segment(node_, toggle_, buf_.data() + pos_, n, last);
      pos_ += n;
      toggle_ = !toggle_;
      if (last) state_ = State::Idle;
      return r;
    }
    default: break;
  }
  return abort(kAbortCommandSpecifier);
}

}  // namespace delta::canopen
