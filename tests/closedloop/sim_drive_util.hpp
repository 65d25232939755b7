#pragma once
// Helpers for tests that drive one simulated CiA 402 drive by hand (object writes and
// SYNCs, no master): a frame sink, CSP operation enabled, 0x60B1 mapped.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "delta/canopen/cia402.hpp"
#include "delta/sim/drives/sim_drive.hpp"

namespace delta::sim::drives::test {

struct Sink final : FrameSink {
  std::vector<canopen::CanFrame> frames;
  void emit(const canopen::CanFrame& f) noexcept override { frames.push_back(f); }
};

/// The drive in CSP operation enabled at joint angle q0, at rest.
inline void enable_csp(SimDrive& d, Sink& s, double q0 = 0.0) {
  d.start(0, s);
  d.sense({q0, 0.0});
  ASSERT_EQ(d.write_object(0x6060, 0, 8, 1, 0, s), 0u);
  for (std::uint32_t cw : {0x06u, 0x07u, 0x0Fu}) ASSERT_EQ(d.write_object(0x6040, 0, cw, 2, 0, s), 0u);
  ASSERT_EQ(d.state(), canopen::cia402::State::OperationEnabled);
}

/// Maps 0x60B1 into RPDO1 beside the controlword, as a layout with velocity offsets has it
/// (a cubic drive takes its knots' slopes from 0x60B1 only when it is mapped).
inline void map_velocity_offset(SimDrive& d, Sink& s) {
  const std::uint32_t cob = 0x200u + d.node_id();
  EXPECT_EQ(d.write_object(0x1400, 1, cob | 0x80000000u, 4, 0, s), 0u);
  EXPECT_EQ(d.write_object(0x1600, 0, 0, 1, 0, s), 0u);
  EXPECT_EQ(d.write_object(0x1600, 2, 0x60B10020u, 4, 0, s), 0u);
  EXPECT_EQ(d.write_object(0x1600, 0, 2, 1, 0, s), 0u);
  EXPECT_EQ(d.write_object(0x1400, 1, cob, 4, 0, s), 0u);
}

}  // namespace delta::sim::drives::test
