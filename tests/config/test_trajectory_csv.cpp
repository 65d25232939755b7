// Trajectory CSV reader: columns by name, optional derivatives, and one-line errors
// naming FILE:LINE: COLUMN.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <unistd.h>

#include "delta/config/trajectory_csv.hpp"

using delta::config::ConfigError;
using delta::config::parse_trajectory_csv;

namespace {
std::string error_of(const std::string& text) {
  try {
    parse_trajectory_csv(text, "in.csv");
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
    return e.what();
  }
  return "(no error)";
}
}  // namespace

TEST(ConfigTrajectoryCsv, PositionsOnlyAnyOrder) {
  const auto tf = parse_trajectory_csv(
      "phi, t ,z,y,x\r\n0.5,0,-0.7,0.2,0.1\r\n0.25,0.001,-0.75,0.125,-1e-3\r\n\r\n", "in.csv");
  ASSERT_EQ(tf.samples.size(), 2u);
  EXPECT_FALSE(tf.has_derivatives);
  EXPECT_EQ(tf.samples[1].t, 0.001);
  EXPECT_EQ(tf.samples[1].p.x(), -1e-3);
  EXPECT_EQ(tf.samples[1].p.y(), 0.125);
  EXPECT_EQ(tf.samples[1].p.z(), -0.75);
  EXPECT_EQ(tf.samples[1].phi, 0.25);
  EXPECT_EQ(tf.samples[0].pd.norm(), 0.0);
  EXPECT_EQ(tf.lines[0], 2);
  EXPECT_EQ(tf.lines[1], 3);
}

TEST(ConfigTrajectoryCsv, WithDerivatives) {
  const auto tf = parse_trajectory_csv(
      "t,x,y,z,phi,xd,yd,zd,phid,xdd,ydd,zdd,phidd\n"
      "0,1,2,3,4,5,6,7,8,9,10,11,12\n",
      "in.csv");
  ASSERT_TRUE(tf.has_derivatives);
  const auto& s = tf.samples[0];
  EXPECT_EQ(s.pd.x(), 5);
  EXPECT_EQ(s.pd.z(), 7);
  EXPECT_EQ(s.phid, 8);
  EXPECT_EQ(s.pdd.x(), 9);
  EXPECT_EQ(s.pdd.y(), 10);
  EXPECT_EQ(s.phidd, 12);
}

TEST(ConfigTrajectoryCsv, RoundTripFullPrecision) {
  std::vector<delta::model::CartesianSample> v(3);
  for (int i = 0; i < 3; ++i) {
    v[i] = delta::model::test_trajectory(0.1 * i + 0.0123);
  }
  const auto p = std::filesystem::temp_directory_path() /
                 ("delta_csv_rt_" + std::to_string(::getpid()) + ".csv");
  ASSERT_TRUE(delta::config::write_trajectory_csv(p.string(), v, true));
  const auto tf = delta::config::read_trajectory_csv(p.string());
  std::filesystem::remove(p);
  ASSERT_EQ(tf.samples.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(tf.samples[i].t, v[i].t);
    EXPECT_EQ(tf.samples[i].p, v[i].p);
    EXPECT_EQ(tf.samples[i].pd, v[i].pd);
    EXPECT_EQ(tf.samples[i].pdd, v[i].pdd);
  }
}

TEST(ConfigTrajectoryCsv, HeaderErrors) {
  EXPECT_EQ(error_of(""), "in.csv:1: empty file (expected a header line "
                          "t,x,y,z,phi,xd,yd,zd,phid,xdd,ydd,zdd,phidd)");
  EXPECT_EQ(error_of("\n\n"), error_of(""));
  EXPECT_EQ(error_of("t,x,y,z\n0,0,0,0\n"),
            "in.csv:1: phi: missing column (required: t,x,y,z,phi)");
  EXPECT_EQ(error_of("t,x,y,z,phi,w\n").rfind("in.csv:1: w: unknown column", 0), 0u);
  EXPECT_EQ(error_of("t,x,y,z,phi,x\n"), "in.csv:1: x: duplicate column");
  EXPECT_EQ(error_of("t,x,y,z,phi,xd,yd,zd,phid\n0,0,0,0,0,0,0,0,0\n").rfind(
                "in.csv:1: xdd: missing column (derivative columns are all eight or none", 0),
            0u);
  EXPECT_EQ(error_of("t,x,y,z,phi\n"),
            "in.csv:1: no rows after the header (expected at least one sample)");
}

TEST(ConfigTrajectoryCsv, RowErrors) {
  const std::string h = "t,x,y,z,phi\n";
  EXPECT_EQ(error_of(h + "0,0,0,-0.7,0\n0.1,0,0,-0.7\n"),
            "in.csv:3: 4 fields (expected 5 as in the header)");
  EXPECT_EQ(error_of(h + "0,0,0,-0.7,0,1\n"), "in.csv:2: 6 fields (expected 5 as in the header)");
  EXPECT_EQ(error_of(h + "0,0,abc,-0.7,0\n"),
            "in.csv:2: y: malformed number 'abc' (expected a decimal number)");
  EXPECT_EQ(error_of(h + "0,0,1.5x,-0.7,0\n"),
            "in.csv:2: y: malformed number '1.5x' (expected a decimal number)");
  EXPECT_EQ(error_of(h + "0,0,0,,0\n"), "in.csv:2: z: empty field (expected a number)");
  EXPECT_EQ(error_of(h + "0,nan,0,-0.7,0\n"),
            "in.csv:2: x: 'nan' is not finite (expected a finite number)");
  EXPECT_EQ(error_of(h + "0,0,0,-0.7,-inf\n"),
            "in.csv:2: phi: '-inf' is not finite (expected a finite number)");
  EXPECT_EQ(error_of(h + "0,1e999,0,-0.7,0\n"),
            "in.csv:2: x: '1e999' overflows (expected a finite number)");
  EXPECT_EQ(error_of(h + "0,0,0,-0.7,0\n0.1,0,0,-0.7,0\n0.1,0,0,-0.7,0\n"),
            "in.csv:4: t: time 0.10000000000000001 not after 0.10000000000000001 on line 3 "
            "(expected strictly increasing)");
  EXPECT_EQ(error_of(h + "1,0,0,-0.7,0\n0.5,0,0,-0.7,0\n").rfind("in.csv:3: t: time 0.5 not after 1", 0), 0u);
  EXPECT_EQ(error_of(h + "0,0,0,-0.7,0\n\n0.2,0,0,-0.7,0\n"), "in.csv:3: empty line (expected a row)");
}

TEST(ConfigTrajectoryCsv, MissingFile) {
  try {
    delta::config::read_trajectory_csv("/nonexistent/t.csv");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/t.csv: cannot read: No such file or directory");
  }
}
