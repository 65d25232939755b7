#pragma once
// A minimal CiA 402 device for the master's tests: NMT slave, expedited SDO server over an
// object dictionary, PDOs built from the mapping the master writes over SDO (so the
// configuration sequence is checked end to end), heartbeat producer, CiA 402 state machine
// on the controlword, EMCY. Test code: allocation and std::map are fine here.
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/canopen/pdo.hpp"

namespace delta::canopen::test {

class FakeDrive {
 public:
  explicit FakeDrive(std::uint8_t node) : node_(node) {
    using namespace cia402;
    od_[{0x1018, 1}] = 0x0000029A;
    od_[{0x1018, 2}] = 0x00001234;
    od_[{0x1018, 3}] = 0x00010002;
    od_[{0x1018, 4}] = 0x00C0FFEE;
    od_[{0x1000, 0}] = 0x00020192;  // CiA 402, servo drive
    od_[{0x1006, 0}] = 0;
    od_[{0x6007, 0}] = 1;           // the CiA 402 default: fault signal
    od_[{0x605A, 0}] = 2;
    od_[{0x6072, 0}] = 1000;
    od_[{kSupportedModes, 0}] = supported_bit(kModeCsp) | supported_bit(kModeCst) | supported_bit(kModeCsv);
    od_[{kModesOfOperation, 0}] = 0;
    od_[{kRatedTorque, 0}] = 1270;
    od_[{0x1017, 0}] = 0;
    od_[{0x1016, 1}] = 0;
    for (std::uint16_t k = 0; k < 4; ++k) {
      od_[{static_cast<std::uint16_t>(0x1400 + k), 1}] = 0x80000000u | (kRpdoBase[k] + node);
      od_[{static_cast<std::uint16_t>(0x1400 + k), 2}] = 255;
      od_[{static_cast<std::uint16_t>(0x1800 + k), 1}] = 0x80000000u | (kTpdoBase[k] + node);
      od_[{static_cast<std::uint16_t>(0x1800 + k), 2}] = 255;
      for (std::uint8_t s = 0; s <= 8; ++s) {
        od_[{static_cast<std::uint16_t>(0x1600 + k), s}] = 0;
        od_[{static_cast<std::uint16_t>(0x1A00 + k), s}] = 0;
      }
    }
  }

  // Test knobs.
  std::uint32_t abort_index = 0;     ///< abort any access to this index with abort_code
  std::uint32_t abort_code = kAbortNoObject;
  std::uint32_t silent_index = 0;    ///< never answer SDOs for this index
  bool heartbeat_enabled = true;     ///< false: stop producing heartbeats
  bool answer_nmt = true;            ///< false: ignore NMT (a dead node)
  bool never_enable = false;         ///< stays in ready to switch on
  std::map<std::pair<std::uint16_t, std::uint8_t>, std::uint32_t> od_;
  std::vector<std::pair<std::uint16_t, std::uint8_t>> writes;  ///< SDO writes in order

  [[nodiscard]] std::uint8_t node() const { return node_; }
  [[nodiscard]] NmtState nmt() const { return nmt_; }
  [[nodiscard]] cia402::State state() const { return state_; }
  [[nodiscard]] const ProcessValues& pv() const { return pv_; }
  void set_position(std::int32_t c) { pv_.position_actual = c; }

  /// Raise a fault with an EMCY (e.g. 0x8611 following error, register 0x20).
  template <typename Send>
  void fault(std::uint16_t code, std::uint8_t reg, Send&& send) {
    state_ = cia402::State::Fault;
    send(make_emcy(node_, code, reg));
  }

  /// Handle one frame from the bus; `send` transmits a reply.
  template <typename Send>
  void on_frame(const CanFrame& f, Send&& send) {
    if (auto n = parse_nmt(f)) {
      if (!answer_nmt || (n->node != 0 && n->node != node_)) return;
      switch (n->cmd) {
        case NmtCommand::ResetCommunication:
        case NmtCommand::ResetNode:
          nmt_ = NmtState::PreOperational;
          send(make_heartbeat(node_, NmtState::BootUp));
          break;
        case NmtCommand::Start: nmt_ = NmtState::Operational; break;
        case NmtCommand::Stop: nmt_ = NmtState::Stopped; break;
        case NmtCommand::PreOperational: nmt_ = NmtState::PreOperational; break;
      }
      return;
    }
    if (f.id == kSyncId && f.len <= 1) {
      if (nmt_ == NmtState::Operational) on_sync(send);
      return;
    }
    if (f.id == kSdoRxBase + node_) {
      on_sdo(f, send);
      return;
    }
    if (nmt_ != NmtState::Operational) return;
    for (unsigned k = 0; k < 4; ++k) {
      const std::uint32_t cob = od_[{static_cast<std::uint16_t>(0x1400 + k), 1}];
      if ((cob & 0x80000000u) == 0 && f.id == (cob & 0x7FF)) {
        if (decode_pdo(mapping(0x1600 + k), f, rx_) == PdoStatus::Ok) ++rpdos;
      }
    }
  }

  /// Heartbeat producer; call with the current time.
  template <typename Send>
  void tick(std::uint64_t now_ns, Send&& send) {
    const std::uint32_t period_ms = od_[{0x1017, 0}];
    if (!heartbeat_enabled || period_ms == 0 || !answer_nmt) return;
    if (now_ns >= next_hb_ns_) {
      send(make_heartbeat(node_, nmt_));
      next_hb_ns_ = now_ns + 1'000'000ull * period_ms;
    }
  }

  unsigned rpdos = 0;
  unsigned syncs = 0;

 private:
  PdoMapping mapping(unsigned index) {
    PdoMapping m;
    const auto idx = static_cast<std::uint16_t>(index);
    const std::uint32_t n = od_[{idx, 0}];
    for (std::uint8_t s = 1; s <= n && s <= 8; ++s) {
      const std::uint32_t e = od_[{idx, s}];
      m.add(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>(e >> 8), static_cast<std::uint8_t>(e));
    }
    return m;
  }

  template <typename Send>
  void on_sdo(const CanFrame& f, Send&& send) {
    const auto m = parse_sdo(f, true);
    if (!m || m->kind == SdoMsg::Kind::Abort) return;
    if (m->index == silent_index) return;
    if (m->index == abort_index) {
      send(make_sdo_abort(node_, m->index, m->subindex, abort_code, true));
      return;
    }
    auto it = od_.find({m->index, m->subindex});
    if (it == od_.end()) {
      send(make_sdo_abort(node_, m->index, m->subindex, kAbortNoObject, true));
      return;
    }
    if (m->kind == SdoMsg::Kind::UploadRequest) {
      send(make_sdo_upload_response(node_, m->index, m->subindex, it->second, 4));
      return;
    }
    // CiA 301: a mapping may only change while the PDO is disabled and its count is 0.
    const std::uint16_t i = m->index;
    if ((i >= 0x1600 && i <= 0x1603) || (i >= 0x1A00 && i <= 0x1A03)) {
      const std::uint16_t comm = static_cast<std::uint16_t>(i >= 0x1A00 ? 0x1800 + (i - 0x1A00) : 0x1400 + (i - 0x1600));
      const bool disabled = (od_[{comm, 1}] & 0x80000000u) != 0;
      const bool count_zero = od_[{i, 0}] == 0;
      if (!disabled || (m->subindex != 0 && !count_zero)) {
        send(make_sdo_abort(node_, i, m->subindex, kAbortDeviceState, true));
        return;
      }
    }
    it->second = m->value;
    writes.emplace_back(m->index, m->subindex);
    send(make_sdo_download_response(node_, m->index, m->subindex));
  }

  template <typename Send>
  void on_sync(Send&& send) {
    using namespace cia402;
    ++syncs;
    // Apply the RPDO data received since the last SYNC (synchronous RPDOs).
    const std::uint16_t cw = rx_.controlword;
    const bool edge = (cw & 0x80) && !prev_reset_;
    prev_reset_ = (cw & 0x80) != 0;
    const std::uint16_t c = cw & 0x0F;
    switch (state_) {
      case State::SwitchOnDisabled:
        if ((c & 0x07) == 0x06) state_ = State::ReadyToSwitchOn;
        break;
      case State::ReadyToSwitchOn:
        if (!never_enable && (c == 0x07 || c == 0x0F)) state_ = State::SwitchedOn;
        else if ((c & 0x02) == 0) state_ = State::SwitchOnDisabled;
        break;
      case State::SwitchedOn:
        if (c == 0x0F) state_ = State::OperationEnabled;
        else if ((c & 0x07) == 0x06) state_ = State::ReadyToSwitchOn;
        break;
      case State::OperationEnabled:
        if ((c & 0x06) == 0x02) state_ = State::QuickStopActive;
        else if ((c & 0x07) == 0x06) state_ = State::ReadyToSwitchOn;
        else if ((c & 0x02) == 0) state_ = State::SwitchOnDisabled;
        break;
      case State::QuickStopActive: state_ = State::SwitchOnDisabled; break;
      case State::Fault:
        if (edge) state_ = State::SwitchOnDisabled;
        break;
      default: break;
    }
    if (state_ == State::OperationEnabled) {
      // An ideal drive: the position follows the target, torque actual = command.
      pv_.position_actual = rx_.target_position;
      pv_.velocity_actual = rx_.velocity_offset;
      pv_.torque_actual = static_cast<std::int16_t>(rx_.target_torque + rx_.torque_offset);
    }
    pv_.statusword = static_cast<std::uint16_t>(state_bits(state_) | kSwRemote);
    last_rx = rx_;
    for (unsigned k = 0; k < 4; ++k) {
      const std::uint32_t cob = od_[{static_cast<std::uint16_t>(0x1800 + k), 1}];
      if (cob & 0x80000000u) continue;
      CanFrame f;
      f.id = cob & 0x7FF;
      if (encode_pdo(mapping(0x1A00 + k), pv_, f) == PdoStatus::Ok) send(f);
    }
  }

 public:
  ProcessValues last_rx{};  ///< RPDO data applied at the last SYNC

 private:
  std::uint8_t node_;
  NmtState nmt_ = NmtState::PreOperational;
  cia402::State state_ = cia402::State::SwitchOnDisabled;
  ProcessValues pv_{};
  ProcessValues rx_{};
  bool prev_reset_ = false;
  std::uint64_t next_hb_ns_ = 0;
};

}  // namespace delta::canopen::test
