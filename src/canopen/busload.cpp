#include "delta/canopen/busload.hpp"

#include <cstdio>

#include "delta/canopen/frame.hpp"

namespace delta::canopen {

namespace {
constexpr unsigned kClassicStuffed = 34;  // SOF..CRC without data
constexpr unsigned kClassicTail = 13;     // CRC delim, ACK, ACK delim, EOF, IFS
constexpr unsigned kFdArbitration = 17;   // SOF..BRS
constexpr unsigned kFdTail = 13;          // CRC delim, ACK, ACK delim, EOF, IFS
constexpr unsigned kFdControlData = 5;    // ESI + DLC
}  // namespace

FrameBits classic_frame_bits(unsigned n, bool worst) {
  if (n > 8) n = 8;
  const unsigned stuffed = kClassicStuffed + 8 * n;
  const unsigned stuff = worst ? (stuffed - 1) / 4 : 0;
  return FrameBits{stuffed + kClassicTail + stuff, 0};
}

FrameBits fd_frame_bits(unsigned n, bool brs, bool worst) {
  n = fd_padded_length(n);
  const unsigned crc = n <= 16 ? 17 : 21;
  const unsigned crc_field = 4 + crc;                // stuff count + CRC sequence
  const unsigned fixed_stuff = (crc_field + 3) / 4;  // one before, then one every 4 bits
  const unsigned dynamic_region = kFdArbitration + kFdControlData + 8 * n;
  const unsigned stuff_total = worst ? (dynamic_region - 1) / 4 : 0;
  const unsigned stuff_arb = worst ? (kFdArbitration - 1) / 4 : 0;
  const unsigned stuff_data = stuff_total - stuff_arb;
  FrameBits b;
  b.nominal = kFdArbitration + stuff_arb + kFdTail;
  b.data = kFdControlData + 8 * n + stuff_data + crc_field + fixed_stuff;
  if (!brs) {
    b.nominal += b.data;
    b.data = 0;
  }
  return b;
}

double frame_time_s(const FrameBits& b, const BusTiming& t) {
  const double nom = static_cast<double>(t.nominal_bps);
  const double dat = t.data_bps ? static_cast<double>(t.data_bps) : nom;
  return static_cast<double>(b.nominal) / nom + static_cast<double>(b.data) / dat;
}

BusLoad compute_bus_load(const CycleTraffic& traffic, const BusTiming& t, double cycle_s) {
  BusLoad r;
  r.cycle_s = cycle_s;
  for (std::size_t i = 0; i < traffic.count && i < traffic.frames.size(); ++i) {
    const CycleFrame& f = traffic.frames[i];
    const FrameBits b = f.fd ? fd_frame_bits(f.len, f.brs) : classic_frame_bits(f.len);
    r.bits_nominal += f.per_cycle * b.nominal;
    r.bits_data += f.per_cycle * b.data;
    r.busy_s += f.per_cycle * frame_time_s(b, t);
    r.frames += f.per_cycle;
  }
  r.load = cycle_s > 0.0 ? r.busy_s / cycle_s : 0.0;
  return r;
}

bool check_bus_load(const BusLoad& load, double ceiling, char* msg, std::size_t msg_size) {
  if (load.load <= ceiling) {
    if (msg && msg_size) msg[0] = '\0';
    return true;
  }
  if (msg && msg_size)
    std::snprintf(msg, msg_size,
                  "bus load %.1f %% (%.1f us of the %.1f us cycle) exceeds the ceiling of %.1f %%",
                  100.0 * load.load, 1e6 * load.busy_s, 1e6 * load.cycle_s, 100.0 * ceiling);
  return false;
}

}  // namespace delta::canopen
