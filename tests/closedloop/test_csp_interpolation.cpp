// The drives' CSP interpolation between SYNC points (sim/drives/csp_interpolator.hpp),
// the simulated drive's 0x60C0 interpolation sub-mode select and 0x60C2 interpolation
// time period, and the node configuration that writes them at boot
// (drives[].interpolation, drives[].interpolation_submode, bus.period_us).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/config/yaml.hpp"
#include "delta/node/config.hpp"
#include "delta/sim/drives/csp_interpolator.hpp"
#include "delta/sim/drives/sim_drive.hpp"
#include "sim_drive_util.hpp"

namespace sd = delta::sim::drives;

namespace {

/// A cubic polynomial c0 + c1 s + c2 s^2 + c3 s^3 and its derivatives.
struct Cubic {
  double c0, c1, c2, c3;
  [[nodiscard]] double p(double s) const { return c0 + s * (c1 + s * (c2 + s * c3)); }
  [[nodiscard]] double v(double s) const { return c1 + s * (2.0 * c2 + 3.0 * s * c3); }
  [[nodiscard]] double a(double s) const { return 2.0 * c2 + 6.0 * s * c3; }
};

}  // namespace

TEST(CspInterpolator, HermiteIsExactForCubicPolynomials) {
  const double T = 0.004;
  const std::vector<Cubic> cs{{1.0, 0.0, 0.0, 0.0},
                              {-3.0, 250.0, 0.0, 0.0},
                              {1000.0, -2.0e4, 3.0e6, 0.0},
                              {123456.0, 5.0e5, -4.0e7, 9.0e9}};
  for (const Cubic& c : cs) {
    const double t0 = 0.010;  // the interval [t0, t0 + T] of the polynomial's time axis
    const double p0 = c.p(t0), v0 = c.v(t0), p1 = c.p(t0 + T), v1 = c.v(t0 + T);
    for (int i = 0; i <= 40; ++i) {
      const double s = T * i / 40.0;
      const sd::CspDemand d = sd::hermite(p0, v0, p1, v1, T, s);
      const double scale = std::abs(c.p(t0 + s)) + 1.0;
      EXPECT_NEAR(d.position, c.p(t0 + s), 1e-12 * scale) << i;
      EXPECT_NEAR(d.velocity, c.v(t0 + s), 1e-9 * (std::abs(c.v(t0 + s)) + 1.0)) << i;
      EXPECT_NEAR(d.acceleration, c.a(t0 + s), 1e-6 * (std::abs(c.a(t0 + s)) + 1.0)) << i;
    }
  }
}

TEST(CspInterpolator, MeetsTheKnotsAndIsC1AcrossThem) {
  // knots of a sine (not a cubic): consecutive intervals share position and slope
  const double T = 0.004, w = 2.0 * std::numbers::pi * 7.0;
  auto p = [&](double t) { return 5000.0 * std::sin(w * t); };
  auto v = [&](double t) { return 5000.0 * w * std::cos(w * t); };
  for (int k = 1; k < 30; ++k) {
    const double ta = (k - 1) * T, tb = k * T, tc = (k + 1) * T;
    const sd::CspDemand end = sd::hermite(p(ta), v(ta), p(tb), v(tb), T, T);
    const sd::CspDemand start = sd::hermite(p(tb), v(tb), p(tc), v(tc), T, 0.0);
    EXPECT_NEAR(end.position, p(tb), 1e-9);
    EXPECT_NEAR(start.position, p(tb), 1e-9);
    EXPECT_NEAR(end.velocity, v(tb), 1e-6);
    EXPECT_NEAR(start.velocity, v(tb), 1e-6);
    // and between the knots within the interpolation bound T^4 max|p''''| / 384
    const double bound = std::pow(T, 4) * 5000.0 * std::pow(w, 4) / 384.0;
    for (int i = 1; i < 8; ++i) {
      const double s = T * i / 8.0;
      EXPECT_LE(std::abs(sd::hermite(p(tb), v(tb), p(tc), v(tc), T, s).position - p(tb + s)), bound * 1.0000001);
    }
  }
}

TEST(CspInterpolator, StepWithZeroSlopesDoesNotOvershoot) {
  // a target step with both velocity offsets zero: a monotone smooth step, never beyond
  // the two targets, its velocity never negative
  const double T = 0.002;
  double last = 0.0;
  for (int i = 0; i <= 100; ++i) {
    const sd::CspDemand d = sd::hermite(0.0, 0.0, 1000.0, 0.0, T, T * i / 100.0);
    EXPECT_GE(d.position, 0.0);
    EXPECT_LE(d.position, 1000.0);
    EXPECT_GE(d.position, last - 1e-12);
    EXPECT_GE(d.velocity, -1e-9);
    last = d.position;
  }
  // ... while a slope that disagrees with the chord (arriving downwards) overshoots (the cubic is not a
  // limiter: the node's offsets must belong to its targets)
  double peak = 0.0;
  for (int i = 0; i <= 100; ++i) peak = std::max(peak, sd::hermite(0.0, 0.0, 1000.0, -2.0e6, T, T * i / 100.0).position);
  EXPECT_GT(peak, 1000.0);
}

TEST(CspInterpolator, ClampsOutsideTheIntervalAndLinearIsTheChord) {
  const double T = 0.004;
  const sd::CspDemand late = sd::hermite(10.0, 1.0, 20.0, 3.0, T, 2.0 * T);
  EXPECT_DOUBLE_EQ(late.position, 20.0);
  EXPECT_NEAR(late.velocity, 3.0, 1e-12);
  const sd::CspDemand early = sd::hermite(10.0, 1.0, 20.0, 3.0, T, -T);
  EXPECT_DOUBLE_EQ(early.position, 10.0);
  EXPECT_NEAR(early.velocity, 1.0, 1e-12);
  const sd::CspDemand half = sd::linear(10.0, 20.0, T, 0.5 * T);
  EXPECT_DOUBLE_EQ(half.position, 15.0);
  EXPECT_DOUBLE_EQ(half.velocity, 10.0 / T);
}

namespace {

using sd::test::enable_csp;
using sd::test::map_velocity_offset;
using sd::test::Sink;

constexpr std::int64_t kT = 4'000'000;  // SYNC period [ns]

/// A drive at a 4 ms SYNC period, its loop at 8 kHz, no following-error fault.
sd::DriveParams csp_params() {
  sd::DriveParams p;
  p.cycle_period_s = 0.004;
  p.internal_rate_hz = 8000.0;
  p.following_error_window = 0xFFFFFFFFu;
  return p;
}

}  // namespace

TEST(SimDriveInterpolation, SubModeSelectAndPeriodObjects) {
  sd::DriveParams p;
  p.cycle_period_s = 0.004;
  sd::SimDrive d(p);
  Sink s;
  d.start(0, s);
  std::uint32_t v = 0;
  std::uint8_t size = 0;
  ASSERT_EQ(d.read_object(0x60C0, 0, v, size), 0u);
  EXPECT_EQ(size, 2u);
  EXPECT_EQ(static_cast<std::int16_t>(v), -2);  // the default: extrapolation
  EXPECT_EQ(d.write_object(0x60C0, 0, 0xFFFF, 2, 0, s), 0u);  // -1 cubic
  ASSERT_EQ(d.read_object(0x60C0, 0, v, size), 0u);
  EXPECT_EQ(static_cast<std::int16_t>(v), -1);
  EXPECT_EQ(d.write_object(0x60C0, 0, 1, 2, 0, s), delta::canopen::kAbortValueRange);
  EXPECT_EQ(d.write_object(0x60C0, 0, 0xFFFC, 2, 0, s), delta::canopen::kAbortValueRange);  // -4
  // 0x60C2 interpolation time period: starts at the SYNC period, sets the interpolation's
  ASSERT_EQ(d.read_object(0x60C2, 1, v, size), 0u);
  EXPECT_EQ(v, 4u);
  EXPECT_EQ(size, 1u);
  ASSERT_EQ(d.read_object(0x60C2, 2, v, size), 0u);
  EXPECT_EQ(static_cast<std::int8_t>(v), -3);
  EXPECT_DOUBLE_EQ(d.interpolation_period_s(), 0.004);
  EXPECT_EQ(d.write_object(0x60C2, 1, 8, 1, 0, s), 0u);
  EXPECT_DOUBLE_EQ(d.interpolation_period_s(), 0.008);
  EXPECT_EQ(d.write_object(0x60C2, 2, 1, 1, 0, s), delta::canopen::kAbortValueRange) << "index above 0";
  EXPECT_EQ(d.write_object(0x60C2, 0, 3, 1, 0, s), delta::canopen::kAbortReadOnly);
  p.interpolation = sd::CspInterpolation::Cubic;
  sd::SimDrive c(p);
  ASSERT_EQ(c.read_object(0x60C0, 0, v, size), 0u);
  EXPECT_EQ(static_cast<std::int16_t>(v), -1);
}

TEST(SimDriveInterpolation, CubicDemandRunsFromTheLastKnotToTheNewOne) {
  sd::SimDrive d(csp_params());
  Sink s;
  map_velocity_offset(d, s);
  enable_csp(d, s);
  ASSERT_EQ(d.write_object(0x60C0, 0, 0xFFFF, 2, 0, s), 0u);
  // knots of a cubic path (counts): the demand must follow it exactly, one period late
  const Cubic path{0.0, 1.0e4, 2.0e6, -1.0e8};
  const double T = 0.004, dt = 1.0 / 8000.0;
  int checked = 0;
  for (int k = 0; k < 6; ++k) {
    const double tk = k * T;  // the knot latched at SYNC k is reached at SYNC k + 1
    ASSERT_EQ(d.write_object(0x607A, 0, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(path.p(tk)))), 4, 0, s), 0u);
    ASSERT_EQ(d.write_object(0x60B1, 0, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(path.v(tk)))), 4, 0, s), 0u);
    d.handle(delta::canopen::make_sync(), k * kT, s);
    for (int i = 0; i < 32; ++i) {
      (void)d.substep(dt, s);
      if (k >= 2) {  // from the second interval on, both knots lie on the path
        const double t = (k - 1) * T + i * dt;
        // knots are rounded to whole counts: allow a count
        EXPECT_NEAR(d.position_demand_counts(), path.p(t), 1.0) << k << " " << i;
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 4 * 32);
}

TEST(SimDriveInterpolation, NodeConfigWritesSubModeAndPeriodAtBoot) {
  // The bench file (every drive interpolation: cubic) with one line changed per case.
  const std::string base = std::string(DELTA_CONFIG_YAML);
  auto load = [&](const std::string& interpolation, const std::string& mode, const std::string& drive1_extra,
                  const std::string& period_us = "4000") {
    std::string text = delta::config::read_file_text(base);
    auto put = [&](const std::string& prefix, const std::string& value) {
      const auto at = text.find("\n" + prefix);
      EXPECT_NE(at, std::string::npos) << prefix;
      const auto eol = text.find('\n', at + 1);
      text.replace(at + 1, eol - at - 1, prefix + " " + value);
    };
    put("  mode:", mode);
    put("  period_us:", period_us);
    const std::string to = "interpolation: " + interpolation;
    for (std::size_t at = 0; (at = text.find("interpolation: cubic", at)) != std::string::npos; at += to.size())
      text.replace(at, 20, to);
    if (!drive1_extra.empty()) text.insert(text.find("node_id: 1,"), drive1_extra + ", ");
    return delta::node::read_node_config(delta::config::parse_string(text, base));
  };
  // The value written to index:sub at boot, if any.
  auto written = [](const delta::node::NodeConfig& c, std::size_t i, std::uint16_t index, std::uint8_t sub,
                    std::uint8_t size, bool& found) {
    found = false;
    const auto& d = c.master.drives[i];
    for (std::size_t k = 0; k < d.extra_write_count; ++k)
      if (d.extra_writes[k].index == index && d.extra_writes[k].sub == sub) {
        found = true;
        EXPECT_EQ(d.extra_writes[k].size, size) << std::hex << index;
        return d.extra_writes[k].value;
      }
    return std::uint32_t{0};
  };
  auto submode = [&](const delta::node::NodeConfig& c, std::size_t i, bool& found) {
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(written(c, i, 0x60C0, 0, 2, found)));
  };
  // 0x60C2 = value * 10^index s: the period, on every CSP drive whatever it interpolates
  auto period = [&](const delta::node::NodeConfig& c, std::size_t i) {
    bool f1 = false, f2 = false;
    const auto v = written(c, i, 0x60C2, 1, 1, f1);
    const auto e = static_cast<std::int8_t>(static_cast<std::uint8_t>(written(c, i, 0x60C2, 2, 1, f2)));
    EXPECT_TRUE(f1 && f2) << "0x60C2 on drive " << i;
    return static_cast<double>(v) * std::pow(10.0, e);
  };
  bool found = false;
  using delta::control::CspInterpolation;
  const auto cubic = load("cubic", "csp_torque", "");
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(cubic.control.interpolation[i], CspInterpolation::Cubic);
    EXPECT_EQ(submode(cubic, i, found), -1);
    EXPECT_TRUE(found);
    EXPECT_DOUBLE_EQ(period(cubic, i), 0.004);
  }
  const auto linear = load("linear", "csp_velocity", "");
  EXPECT_EQ(linear.control.interpolation[2], CspInterpolation::Linear);
  EXPECT_EQ(submode(linear, 2, found), 0);
  EXPECT_TRUE(found);
  const auto hold = load("hold", "csp_torque", "");
  EXPECT_EQ(hold.control.interpolation[0], CspInterpolation::Hold);
  (void)submode(hold, 0, found);
  EXPECT_FALSE(found) << "a drive that does not interpolate gets no 0x60C0";
  EXPECT_DOUBLE_EQ(period(hold, 0), 0.004) << "... but its interpolation period";
  const auto hold_vendor = load("hold", "csp_torque", "interpolation_submode: -3");
  EXPECT_EQ(submode(hold_vendor, 0, found), -3);
  EXPECT_TRUE(found);
  (void)submode(hold_vendor, 1, found);
  EXPECT_FALSE(found);
  const auto none = load("cubic", "csp_none", "");
  EXPECT_EQ(submode(none, 0, found), 0) << "no offsets to use as slopes: linear";
  EXPECT_EQ(none.control.interpolation[0], CspInterpolation::Linear) << "and timed as linear";
  // without 0x60B1 in its RPDOs a cubic drive takes its slopes from the targets: still
  // cubic (timed two periods ahead), in csp_none too
  const auto torque8 = load("cubic", "csp_torque", "pdo: csp_torque8");
  EXPECT_FALSE(torque8.control.velocity_offset_mapped[0]);
  EXPECT_TRUE(torque8.control.velocity_offset_mapped[1]);
  EXPECT_EQ(torque8.control.interpolation[0], CspInterpolation::Cubic);
  EXPECT_EQ(submode(torque8, 0, found), -1);
  EXPECT_EQ(delta::control::knot_lead_cycles(torque8.control, 0), 2u);
  EXPECT_EQ(delta::control::knot_lead_cycles(torque8.control, 1), 1u);
  const auto none8 = load("cubic", "csp_none", "pdo: csp_torque8");
  EXPECT_EQ(none8.control.interpolation[0], CspInterpolation::Cubic);
  EXPECT_EQ(none8.control.interpolation[1], CspInterpolation::Linear);
  const auto vendor = load("cubic", "csp_velocity", "interpolation_submode: -7");
  EXPECT_EQ(submode(vendor, 0, found), -7);
  EXPECT_EQ(submode(vendor, 1, found), -1);
  const auto fast = load("cubic", "csp_torque", "", "2500");  // a classic bus at 400 Hz still fits
  EXPECT_DOUBLE_EQ(period(fast, 3), 0.0025);
  const auto cst = load("cubic", "cst_computed_torque", "");
  (void)submode(cst, 0, found);
  EXPECT_FALSE(found) << "CST drives do not interpolate a position";
  (void)written(cst, 0, 0x60C2, 1, 1, found);
  EXPECT_FALSE(found);
}

TEST(SimDriveInterpolation, NodeConfigRefusesWhatNoDriveCanBeTold) {
  const std::string base = std::string(DELTA_CONFIG_YAML);
  auto error_of = [&](const std::string& from, const std::string& to) {
    std::string text = delta::config::read_file_text(base);
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    try {
      (void)delta::node::read_node_config(delta::config::parse_string(text, base));
    } catch (const delta::config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of("interpolation: cubic}", "interpolation: linear, interpolation_submode: -1}")
                .find("drives[0].interpolation_submode: given with interpolation: linear"),
            std::string::npos);
  EXPECT_NE(error_of("interpolation: cubic}", "interpolation: spline}").find("drives[0].interpolation"),
            std::string::npos);
  EXPECT_NE(error_of("interpolation: cubic}", "interpolation: cubic, interpolation_submode: 2}")
                .find("drives[0].interpolation_submode"),
            std::string::npos)
      << "a vendor's value is negative (0 is linear, positive values are reserved)";
  // 1234 us: no whole number 1..255 times a power of ten seconds (classic CAN fits it)
  EXPECT_NE(error_of("  period_us: 4000", "  period_us: 4321").find("bus.period_us: 4321 us is no whole number"),
            std::string::npos);
  EXPECT_NE(error_of("  feedback_timeout_cycles: 3", "  feedback_timeout_cycles: 3\n  csp_interpolation: cubic")
                .find("control.csp_interpolation: moved to the drives: drives[].interpolation"),
            std::string::npos);
}

TEST(SimDriveInterpolation, InterpolationPeriodEncoding) {
  std::uint8_t v = 0;
  std::int8_t e = 0;
  ASSERT_TRUE(delta::canopen::cia402::interpolation_period(4'000'000, v, e));
  EXPECT_EQ(v, 4);
  EXPECT_EQ(e, -3);
  ASSERT_TRUE(delta::canopen::cia402::interpolation_period(250'000, v, e));
  EXPECT_EQ(v, 25);
  EXPECT_EQ(e, -5);
  ASSERT_TRUE(delta::canopen::cia402::interpolation_period(100'000'000, v, e));
  EXPECT_EQ(v, 1);
  EXPECT_EQ(e, -1);
  EXPECT_FALSE(delta::canopen::cia402::interpolation_period(4'321'000, v, e));
  EXPECT_FALSE(delta::canopen::cia402::interpolation_period(0, v, e));
  EXPECT_EQ(delta::canopen::cia402::interpolation_period_ns(125, -5), 1'250'000);
  EXPECT_EQ(delta::canopen::cia402::interpolation_period_ns(1, 1), 0);
}

TEST(SimDriveInterpolation, LinearDemandRunsOverTheInterpolationPeriod) {
  // A drive told a period twice the SYNC period (a wrong 0x60C2) takes two SYNC periods
  // for each line: what the node's write at boot prevents.
  for (const double period : {0.004, 0.008}) {
    sd::SimDrive d(csp_params());
    Sink s;
    enable_csp(d, s);
    ASSERT_EQ(d.write_object(0x60C0, 0, 0, 2, 0, s), 0u);
    ASSERT_EQ(d.write_object(0x60C2, 1, static_cast<std::uint32_t>(std::lround(period * 1000)), 1, 0, s), 0u);
    ASSERT_EQ(d.write_object(0x607A, 0, 1000, 4, 0, s), 0u);
    d.handle(delta::canopen::make_sync(), 0, s);
    // the 16th substep's demand is that of its start, 15 substeps after the SYNC
    for (int i = 0; i < 16; ++i) (void)d.substep(1.0 / 8000.0, s);
    EXPECT_NEAR(d.position_demand_counts(), 1000.0 * (15.0 / 8000.0) / period, 1e-9) << period;
  }
}
