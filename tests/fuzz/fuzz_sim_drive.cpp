// Fuzz target: the simulated CiA 402 drive's frame handling (sim/drives/sim_drive.hpp):
// NMT slave, SDO server over the object dictionary, PDO mapping and RPDO decoding,
// SYNC, heartbeat consumer, the state machine and the motion loops behind them.
//
// Input: operations — a raw frame, an SDO write or read of an object from a table of
// the dictionary (or a raw index), an NMT command, SYNC, an RPDO with fuzzed data,
// time passing (tick) and motion substeps on a one-axis inertia plant. Properties:
//  - every frame the drive sends is sendable (fuzz_input.hpp); its SDO responses,
//    heartbeats and EMCYs are well formed (frames on an identifier the master gave one
//    of its TPDOs excepted);
//  - an SDO request gets exactly one response while the drive is not stopped;
//  - the joint torque and the plant state stay finite; the statusword decodes to a
//    CiA 402 state.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/sim/drives/plant.hpp"
#include "delta/sim/drives/sim_drive.hpp"
#include "fuzz_input.hpp"
#include "sim_link.hpp"

namespace {

using namespace delta::canopen;
namespace sd = delta::sim::drives;

constexpr std::uint8_t kNode = 3;

// Objects of the simulated drive's dictionary (sim_drive.cpp) and a few that are not.
constexpr std::uint16_t kObjects[] = {
    0x1000, 0x1001, 0x1006, 0x1016, 0x1017, 0x1018, 0x1029, 0x1400, 0x1401, 0x1402, 0x1403,
    0x1600, 0x1601, 0x1602, 0x1603, 0x1800, 0x1801, 0x1802, 0x1803, 0x1A00, 0x1A01, 0x1A02,
    0x1A03, 0x603F, 0x6040, 0x6041, 0x605A, 0x6060, 0x6061, 0x6062, 0x6064, 0x6065, 0x606C,
    0x6071, 0x6072, 0x6076, 0x6077, 0x607A, 0x6085, 0x60B1, 0x60B2, 0x60F4, 0x6502, 0x2000,
};

// True if `id` is the COB-ID of one of the drive's TPDOs: a master may put a TPDO on
// any identifier CiA 301 does not reserve, the EMCY range of the predefined set too.
bool tpdo_id(const sd::SimDrive& d, std::uint32_t id) {
  for (std::uint32_t cob : d.objects().tpdo_cob)
    if ((cob & 0x7FFu) == id) return true;
  return false;
}

// Checks the drive's answers and counts its SDO responses.
std::size_t check_out(const sd::SimDrive& d, const delta::fuzz::Collector& out) {
  std::size_t responses = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const CanFrame& f = out[i];
    if (tpdo_id(d, f.id)) continue;
    if (f.id == kSdoTxBase + kNode) {
      FUZZ_CHECK(parse_sdo(f, false).has_value());
      ++responses;
    }
    if (f.id == kHeartbeatBase + kNode) FUZZ_CHECK(parse_heartbeat(f).has_value());
    if (f.id == kEmcyBase + kNode) FUZZ_CHECK(parse_emcy(f).has_value());
  }
  return responses;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  delta::fuzz::Input in(data, size);
  sd::DriveParams p;
  p.node_id = kNode;
  p.internal_rate_hz = 2000.0;
  p.sync_timeout_periods = (in.u8() & 1) ? 2.0 : 0.0;
  p.interpolation = static_cast<sd::CspInterpolation>(in.u8() % 3);
  const sd::InertiaAxis axis{0.05, 0.01, 2.0, 0.1, 0.0};
  sd::InertiaPlant plant(&axis, 1);
  sd::SimDrive d(p);
  delta::fuzz::Collector out;
  std::int64_t now = 1'000'000;
  d.sense(plant.joint(0));
  d.start(now, out);
  out.clear();

  for (int k = 0; k < 200 && !in.empty(); ++k) {
    out.clear();
    bool sdo_request = false;
    switch (in.u8() % 8) {
      case 0: (void)d.handle(in.frame(), now, out); break;
      case 1: {  // SDO download
        const std::uint8_t sel = in.u8();
        const std::uint16_t index = (sel & 0x80) ? in.u16() : kObjects[sel % (sizeof kObjects / 2)];
        const std::uint8_t sub = in.u8() % 10;
        const std::uint32_t value = in.u32();
        const auto n = static_cast<std::uint8_t>(1 + in.u8() % 4);
        (void)d.handle(make_sdo_download(kNode, index, sub, value, n), now, out);
        sdo_request = true;
        break;
      }
      case 2: {  // SDO upload
        const std::uint8_t sel = in.u8();
        const std::uint16_t index = (sel & 0x80) ? in.u16() : kObjects[sel % (sizeof kObjects / 2)];
        (void)d.handle(make_sdo_upload(kNode, index, in.u8() % 10), now, out);
        sdo_request = true;
        break;
      }
      case 3: {  // NMT
        constexpr NmtCommand cmds[] = {NmtCommand::Start, NmtCommand::Stop, NmtCommand::PreOperational,
                                       NmtCommand::ResetNode, NmtCommand::ResetCommunication};
        (void)d.handle(make_nmt(cmds[in.u8() % 5], in.flag() ? kNode : 0), now, out);
        break;
      }
      case 4: (void)d.handle(make_sync(), now, out); break;
      case 5: {  // RPDO n
        CanFrame f = in.frame();
        f.id = kRpdoBase[in.u8() % 4] + kNode;
        f.flags = 0;
        if (f.len > 8) f.len = 8;
        (void)d.handle(f, now, out);
        break;
      }
      case 6:
        now += static_cast<std::int64_t>(in.u16()) * 1000;
        d.tick(now, out);
        break;
      default: {  // motion substeps
        const int n = 1 + in.u8() % 16;
        const double dt = 1.0 / p.internal_rate_hz;
        for (int s = 0; s < n; ++s) {
          const double tau = d.substep(dt, out);
          FUZZ_CHECK(std::isfinite(tau));
          plant.step(dt, &tau);
          const sd::JointState js = plant.joint(0);
          FUZZ_CHECK(std::isfinite(js.q) && std::isfinite(js.qd));
          d.sense(js);
        }
        now += static_cast<std::int64_t>(n * dt * 1e9);
        break;
      }
    }
    const std::size_t responses = check_out(d, out);
    if (sdo_request && d.nmt_state() != NmtState::Stopped && !tpdo_id(d, kSdoTxBase + kNode)) {
      if (responses != 1) {
        std::fprintf(stderr, "%zu SDO responses, %zu frames:", responses, out.size());
        for (std::size_t i = 0; i < out.size(); ++i) std::fprintf(stderr, " 0x%03X/%u", out[i].id, out[i].len);
        std::fprintf(stderr, "\n");
      }
      FUZZ_CHECK(responses == 1);
    }
    FUZZ_CHECK(cia402::decode_state(d.statusword()) != cia402::State::Unknown);
  }
  return 0;
}
