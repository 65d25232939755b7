#pragma once
// Bus-load budget: exact bit counts of CAN frames with worst-case bit stuffing, and the
// load fraction of one control cycle.
//
// Classic CAN, 11-bit identifier, n data bytes:
//   SOF 1 + ID 11 + RTR 1 + IDE 1 + r0 1 + DLC 4 + data 8n + CRC 15     (stuffed region, 34+8n)
//   + CRC delimiter 1 + ACK slot 1 + ACK delimiter 1 + EOF 7 + IFS 3     (fixed form, 13)
//   worst-case stuff bits = floor((34 + 8n - 1) / 4)
//   -> n = 8: 111 bits unstuffed, 135 worst case.
//
// CAN FD, 11-bit identifier (FBFF), n data bytes (n one of 0..8,12,16,20,24,32,48,64):
//   nominal rate:  SOF 1 + ID 11 + RRS 1 + IDE 1 + FDF 1 + res 1 + BRS 1 (17, stuffed)
//                  + CRC delimiter 1 + ACK 1 + ACK delimiter 1 + EOF 7 + IFS 3 (13)
//   data rate:     ESI 1 + DLC 4 + data 8n (stuffed) + stuff count 4 + CRC 17 (n <= 16) or
//                  21 (n > 16) + fixed stuff bits ceil((4 + CRC) / 4) (6 or 7)
//   worst-case dynamic stuff bits over SOF..data = floor((22 + 8n - 1) / 4), of which
//   floor((17 - 1) / 4) = 4 are counted at the nominal rate, the rest at the data rate.
//   The CRC delimiter, where the rate switches back, is counted at the nominal rate
//   (conservative). Without BRS the whole frame runs at the nominal rate.
#include <array>
#include <cstddef>
#include <cstdint>

namespace delta::canopen {

struct BusTiming {
  std::uint32_t nominal_bps = 1'000'000;  ///< arbitration (classic) bit rate
  std::uint32_t data_bps = 0;             ///< CAN FD data-phase rate; 0 = nominal
};

/// Bits of one frame at the nominal and at the data rate.
struct FrameBits {
  unsigned nominal = 0;
  unsigned data = 0;
};

/// Classic base frame with n (0..8) data bytes; `worst_case_stuffing` adds the maximum
/// number of stuff bits.
FrameBits classic_frame_bits(unsigned n, bool worst_case_stuffing = true);
/// CAN FD base frame with n data bytes (rounded up to a valid FD length); `brs` = bit-rate
/// switch (data bits at the data rate), else every bit at the nominal rate.
FrameBits fd_frame_bits(unsigned n, bool brs, bool worst_case_stuffing = true);
/// Duration of a frame in seconds.
double frame_time_s(const FrameBits& b, const BusTiming& t);

/// A kind of frame sent `per_cycle` times each cycle.
struct CycleFrame {
  std::uint8_t len = 8;  ///< data bytes
  bool fd = false;
  bool brs = false;
  double per_cycle = 1.0;  ///< may be fractional (e.g. heartbeats: cycle / heartbeat period)
};

inline constexpr std::size_t kMaxCycleFrameKinds = 48;

/// The frames of one cycle, for the budget.
struct CycleTraffic {
  std::array<CycleFrame, kMaxCycleFrameKinds> frames{};
  std::size_t count = 0;
  bool add(const CycleFrame& f) {
    if (count >= frames.size()) return false;
    frames[count++] = f;
    return true;
  }
};

struct BusLoad {
  double bits_nominal = 0.0;   ///< per cycle, at the nominal rate
  double bits_data = 0.0;      ///< per cycle, at the data rate
  double busy_s = 0.0;         ///< bus time per cycle
  double cycle_s = 0.0;
  double load = 0.0;           ///< busy_s / cycle_s (1.0 = 100 %)
  double frames = 0.0;         ///< frames per cycle
};

BusLoad compute_bus_load(const CycleTraffic& traffic, const BusTiming& t, double cycle_s);

/// Checks `load.load <= ceiling`; on excess writes e.g.
/// "bus load 129.6 % (1296 us of the 1000 us cycle) exceeds the ceiling of 80.0 %" to `msg`.
bool check_bus_load(const BusLoad& load, double ceiling, char* msg, std::size_t msg_size);

}  // namespace delta::canopen
