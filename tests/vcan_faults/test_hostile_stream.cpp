// delta-replay's --inf-at: the set carries x = +inf, z = -inf, and on the bus both are
// the "not available" code, which the node's decoder turns into NaN (its NaN guard).
#include <gtest/gtest.h>

#include <cmath>

#include "delta/control/pose_frames.hpp"
#include "stream.hpp"

namespace {

namespace rp = delta::replay;
namespace ctl = delta::control;

rp::TrajectorySource line_source() {
  rp::TrajectorySource src;
  src.test_trajectory = false;
  src.has_derivatives = false;
  for (int i = 0; i <= 10; ++i) {
    delta::model::CartesianSample s;
    s.t = 0.01 * i;
    s.p = delta::model::Vec3(0.001 * i, 0.0, -0.7556);
    src.samples.push_back(s);
  }
  return src;
}

TEST(HostileStream, InfinityAtKIsSentAsNotAvailable) {
  rp::StreamOptions o;
  o.rate_hz = 100.0;
  o.inf_at = {3};
  rp::PoseStream s(line_source(), o);
  ctl::PoseFrameLayout L;
  ctl::PoseMessage m;
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(s.next(m), rp::PoseStream::Answer::Send);
    std::array<delta::canopen::CanFrame, 5> frames{};
    ctl::PoseEncodeStatus st{};
    const std::size_t n = ctl::encode_pose(L, m, frames, st);
    ASSERT_GT(n, 0u);
    // POSE_X bytes 1-4: x: the most negative int32 means "not available"
    const std::int32_t x = delta::canopen::get_i32(frames[ctl::kFrameX].data.data() + 1);
    if (k == 3) {
      EXPECT_TRUE(std::isinf(m.sample.p.x()) && m.sample.p.x() > 0);
      EXPECT_TRUE(std::isinf(m.sample.p.z()) && m.sample.p.z() < 0);
      EXPECT_EQ(x, INT32_MIN);
    } else {
      EXPECT_TRUE(std::isfinite(m.sample.p.x()));
      EXPECT_NE(x, INT32_MIN);
    }
  }
}

}  // namespace
