// Pose frames: encoder/decoder round trips, "not available" markers, the assembler,
// identifier checks, and config/pose_frames.dbc against the layout table (parsed by a
// small DBC reader here, then used to decode what the encoder produced).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "delta/control/pose_frames.hpp"

using namespace delta::control;
using delta::model::Vec3;

namespace {

PoseMessage sample_message(std::uint16_t counter) {
  PoseMessage m;
  m.counter = counter;
  m.has_velocity = true;
  m.has_acceleration = true;
  m.sample.p = Vec3(0.123456789, -0.2468013579, -0.7556);
  m.sample.phi = 1.234567;
  m.sample.pd = Vec3(7.8541, -3.21, 0.5);
  m.sample.phid = -12.345;
  m.sample.pdd = Vec3(243.99, -100.01, 12.34);
  m.sample.phidd = 530.0;
  return m;
}

// Half a unit of the last place of each field, classic and FD.
struct Lsb {
  double pos, phi, vel, phid, acc, phidd;
};
constexpr Lsb kClassicLsb{1e-9, 1e-6, 5e-4, 1e-3, 1e-2, 10.0};
constexpr Lsb kFdLsb{1e-9, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6};

void expect_close(const PoseMessage& a, const PoseMessage& b, const Lsb& l) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.sample.p[i], b.sample.p[i], 0.5 * l.pos * (1 + 1e-9));
    EXPECT_NEAR(a.sample.pd[i], b.sample.pd[i], 0.5 * l.vel * (1 + 1e-9));
    EXPECT_NEAR(a.sample.pdd[i], b.sample.pdd[i], 0.5 * l.acc * (1 + 1e-9));
  }
  EXPECT_NEAR(a.sample.phi, b.sample.phi, 0.5 * l.phi * (1 + 1e-9));
  EXPECT_NEAR(a.sample.phid, b.sample.phid, 0.5 * l.phid * (1 + 1e-9));
  EXPECT_NEAR(a.sample.phidd, b.sample.phidd, 0.5 * l.phidd * (1 + 1e-9));
}

std::array<CanFrame, kPoseFrameCount> by_index(const PoseFrameLayout& L, const std::array<CanFrame, 5>& f,
                                               std::size_t n, std::uint8_t& have) {
  std::array<CanFrame, kPoseFrameCount> out{};
  have = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t idx = 0;
    EXPECT_TRUE(pose_frame_index(L, f[i].id, idx));
    out[idx] = f[i];
    have = static_cast<std::uint8_t>(have | (1u << idx));
  }
  return out;
}

}  // namespace

TEST(PoseFrames, ClassicRoundTripWithinHalfLsb) {
  const PoseFrameLayout L{0x1F0, PoseFrameFormat::Classic};
  const PoseMessage m = sample_message(201);
  std::array<CanFrame, 5> f{};
  PoseEncodeStatus st{};
  const std::size_t n = encode_pose(L, m, f, st);
  ASSERT_EQ(st, PoseEncodeStatus::Ok);
  ASSERT_EQ(n, 5u);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(f[i].id, 0x1F0u + i);
    EXPECT_EQ(f[i].len, 8);
    EXPECT_FALSE(f[i].fd());
    EXPECT_EQ(f[i].data[0], 201);  // counter in byte 0 of every frame
  }
  // x = 123456789 nm little-endian in bytes 1..4
  EXPECT_EQ(delta::canopen::get_i32(&f[0].data[1]), 123456789);
  EXPECT_EQ(f[0].data[7], kFlagVelocity | kFlagAcceleration);
  std::uint8_t have = 0;
  const auto frames = by_index(L, f, n, have);
  PoseMessage d;
  ASSERT_TRUE(decode_pose(L, frames, have, d));
  EXPECT_EQ(d.counter, 201);
  EXPECT_TRUE(d.has_velocity);
  EXPECT_TRUE(d.has_acceleration);
  expect_close(m, d, kClassicLsb);
}

TEST(PoseFrames, FdRoundTripWithinHalfLsb) {
  const PoseFrameLayout L{0x300, PoseFrameFormat::Fd};
  PoseMessage m = sample_message(54321);
  std::array<CanFrame, 5> f{};
  PoseEncodeStatus st{};
  ASSERT_EQ(encode_pose(L, m, f, st), 1u);
  EXPECT_EQ(f[0].id, 0x305u);
  EXPECT_EQ(f[0].len, 64);
  EXPECT_TRUE(f[0].fd());
  EXPECT_EQ(delta::canopen::get_u16(f[0].data.data()), 54321);
  std::uint8_t have = 0;
  const auto frames = by_index(L, f, 1, have);
  PoseMessage d;
  ASSERT_TRUE(decode_pose(L, frames, have, d));
  EXPECT_EQ(d.counter, 54321);
  expect_close(m, d, kFdLsb);
}

TEST(PoseFrames, RandomRoundTrips) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-2.0, 2.0), vel(-16.0, 16.0), acc(-320.0, 320.0),
      phid(-32.0, 32.0), phidd(-1200.0, 1200.0);
  for (PoseFrameFormat fmt : {PoseFrameFormat::Classic, PoseFrameFormat::Fd}) {
    const PoseFrameLayout L{0x1F0, fmt};
    for (int k = 0; k < 2000; ++k) {
      PoseMessage m;
      m.counter = static_cast<std::uint16_t>(k * 37);
      m.has_velocity = (k % 3) != 0;
      m.has_acceleration = (k % 4) != 0;
      m.sample.p = Vec3(pos(rng), pos(rng), pos(rng));
      m.sample.phi = pos(rng);
      if (m.has_velocity) {
        m.sample.pd = Vec3(vel(rng), vel(rng), vel(rng));
        m.sample.phid = phid(rng);
      }
      if (m.has_acceleration) {
        m.sample.pdd = Vec3(acc(rng), acc(rng), acc(rng));
        m.sample.phidd = phidd(rng);
      }
      std::array<CanFrame, 5> f{};
      PoseEncodeStatus st{};
      const std::size_t n = encode_pose(L, m, f, st);
      ASSERT_EQ(st, PoseEncodeStatus::Ok);
      ASSERT_EQ(n, fmt == PoseFrameFormat::Fd ? 1u : (m.has_acceleration ? 5u : 4u));
      std::uint8_t have = 0;
      const auto frames = by_index(L, f, n, have);
      PoseMessage d;
      ASSERT_TRUE(decode_pose(L, frames, have, d));
      const std::uint16_t mod_counter =
          fmt == PoseFrameFormat::Fd ? m.counter : static_cast<std::uint16_t>(m.counter & 0xFF);
      EXPECT_EQ(d.counter, mod_counter);
      EXPECT_EQ(d.has_velocity, m.has_velocity);
      EXPECT_EQ(d.has_acceleration, m.has_acceleration);
      expect_close(m, d, fmt == PoseFrameFormat::Fd ? kFdLsb : kClassicLsb);
    }
  }
}

TEST(PoseFrames, NonFiniteBecomesNotAvailableAndDecodesToNaN) {
  const PoseFrameLayout L{};
  PoseMessage m = sample_message(3);
  m.sample.p.y() = std::nan("");
  m.sample.pdd.z() = INFINITY;
  std::array<CanFrame, 5> f{};
  PoseEncodeStatus st{};
  const std::size_t n = encode_pose(L, m, f, st);
  ASSERT_EQ(st, PoseEncodeStatus::Ok);
  EXPECT_EQ(delta::canopen::get_u32(&f[1].data[1]), 0x80000000u);
  std::uint8_t have = 0;
  const auto frames = by_index(L, f, n, have);
  PoseMessage d;
  ASSERT_TRUE(decode_pose(L, frames, have, d));
  EXPECT_TRUE(std::isnan(d.sample.p.y()));
  EXPECT_TRUE(std::isnan(d.sample.pdd.z()));
  EXPECT_TRUE(std::isfinite(d.sample.p.x()));
}

TEST(PoseFrames, OutOfRangeRefused) {
  const PoseFrameLayout L{};
  for (int which = 0; which < 4; ++which) {
    PoseMessage m = sample_message(1);
    if (which == 0) m.sample.p.x() = 2.2;        // > 2.147 m
    if (which == 1) m.sample.pd.y() = -16.5;     // > 16.38 m/s
    if (which == 2) m.sample.pdd.z() = 330.0;    // > 327.67 m/s^2
    if (which == 3) m.sample.phidd = 1280.0;     // > 1270 rad/s^2
    std::array<CanFrame, 5> f{};
    PoseEncodeStatus st{};
    EXPECT_EQ(encode_pose(L, m, f, st), 0u) << which;
    EXPECT_EQ(st, PoseEncodeStatus::OutOfRange) << which;
  }
  // The required coverage: 10 m/s and 300 m/s^2 fit the classic layout.
  PoseMessage m = sample_message(1);
  m.sample.pd = Vec3(10.0, -10.0, 10.0);
  m.sample.pdd = Vec3(300.0, -300.0, 300.0);
  std::array<CanFrame, 5> f{};
  PoseEncodeStatus st{};
  EXPECT_EQ(encode_pose(L, m, f, st), 5u);
}

TEST(PoseFrames, WithoutVelocityOrAcceleration) {
  const PoseFrameLayout L{};
  PoseMessage m = sample_message(9);
  m.has_velocity = false;
  m.has_acceleration = false;
  std::array<CanFrame, 5> f{};
  PoseEncodeStatus st{};
  const std::size_t n = encode_pose(L, m, f, st);
  ASSERT_EQ(n, 4u);  // no POSE_ACC
  EXPECT_EQ(f[0].data[7], 0);
  std::uint8_t have = 0;
  const auto frames = by_index(L, f, n, have);
  PoseMessage d;
  ASSERT_TRUE(decode_pose(L, frames, have, d));
  EXPECT_FALSE(d.has_velocity);
  EXPECT_FALSE(d.has_acceleration);
  EXPECT_EQ(d.sample.pd, Vec3::Zero());
  EXPECT_EQ(d.sample.phidd, 0.0);
}

TEST(PoseFrames, AssemblerCollectsSetsAndDropsPartials) {
  const PoseFrameLayout L{0x1F0, PoseFrameFormat::Classic};
  PoseFrameAssembler as(L);
  std::array<CanFrame, 5> a{}, b{};
  PoseEncodeStatus st{};
  const std::size_t na = encode_pose(L, sample_message(10), a, st);
  const std::size_t nb = encode_pose(L, sample_message(11), b, st);
  PoseMessage d;
  std::uint64_t rx = 0;
  EXPECT_EQ(as.take(d, rx), PoseAssembleStatus::None);

  // A foreign frame is ignored.
  CanFrame other;
  other.id = 0x181;
  other.len = 8;
  EXPECT_FALSE(as.push(other));

  // Part of set 10 in this cycle, the rest in the next: Incomplete, then Complete.
  for (std::size_t i = 0; i < 3; ++i) {
    a[i].timestamp_ns = 1000 + i;
    EXPECT_TRUE(as.push(a[i]));
  }
  EXPECT_EQ(as.take(d, rx), PoseAssembleStatus::Incomplete);
  for (std::size_t i = 3; i < na; ++i) {
    a[i].timestamp_ns = 5000 + i;
    as.push(a[i]);
  }
  ASSERT_EQ(as.take(d, rx), PoseAssembleStatus::Complete);
  EXPECT_EQ(d.counter, 10);
  EXPECT_EQ(rx, 5000u + na - 1);
  EXPECT_EQ(as.take(d, rx), PoseAssembleStatus::None);

  // A partial set 10 overtaken by set 11: the partial one is dropped.
  as.push(a[0]);
  as.push(a[1]);
  for (std::size_t i = 0; i < nb; ++i) as.push(b[i]);
  ASSERT_EQ(as.take(d, rx), PoseAssembleStatus::Complete);
  EXPECT_EQ(d.counter, 11);
  EXPECT_EQ(as.dropped_partial(), 1u);

  // A short frame is consumed and counted, never decoded.
  CanFrame shortf = b[0];
  shortf.len = 4;
  EXPECT_TRUE(as.push(shortf));
  EXPECT_EQ(as.malformed(), 1u);
}

TEST(PoseFrames, IdentifierChecks) {
  const std::uint8_t nodes[] = {1, 2, 3, 4};
  std::uint32_t bad = 0;
  EXPECT_TRUE(pose_ids_valid(PoseFrameLayout{0x1F0, PoseFrameFormat::Classic}, nodes, 4, bad));
  // RPDO1 of node 1 is 0x201 (base + 3).
  EXPECT_FALSE(pose_ids_valid(PoseFrameLayout{0x1FE, PoseFrameFormat::Classic}, nodes, 4, bad));
  EXPECT_EQ(bad, 0x201u);
  // 0x17E lies in the range CiA 301 restricts (0x101-0x180).
  EXPECT_FALSE(pose_ids_valid(PoseFrameLayout{0x17E, PoseFrameFormat::Classic}, nodes, 4, bad));
  EXPECT_EQ(bad, 0x17Eu);
  // restricted by CiA 301 (0x701..)
  EXPECT_FALSE(pose_ids_valid(PoseFrameLayout{0x6FE, PoseFrameFormat::Classic}, nodes, 4, bad));
  EXPECT_FALSE(pose_ids_valid(PoseFrameLayout{0x040, PoseFrameFormat::Classic}, nodes, 4, bad));
  // FD uses base + 5 only
  EXPECT_TRUE(pose_ids_valid(PoseFrameLayout{0x27B, PoseFrameFormat::Fd}, nodes, 4, bad));
  EXPECT_FALSE(pose_ids_valid(PoseFrameLayout{0x27E, PoseFrameFormat::Fd}, nodes, 4, bad));
  EXPECT_EQ(bad, 0x283u);
}

// ---- DBC -------------------------------------------------------------------------
namespace {

struct DbcSignal {
  std::string name;
  unsigned start = 0, bits = 0;
  bool intel = false, is_signed = false;
  double factor = 0, offset = 0, min = 0, max = 0;
  std::string unit;
};
struct DbcFrame {
  std::uint32_t id = 0;
  std::string name;
  unsigned dlc = 0;
  bool fd = false;
  std::vector<DbcSignal> signals;
};

// Reads BO_, SG_ and BA_ "VFrameFormat" lines; enough of the Vector DBC syntax for this file.
std::map<std::uint32_t, DbcFrame> parse_dbc(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::map<std::uint32_t, DbcFrame> frames;
  DbcFrame* cur = nullptr;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "BO_") {
      DbcFrame f;
      std::string name;
      ls >> f.id >> name >> f.dlc;
      f.name = name.substr(0, name.size() - 1);  // drop ':'
      cur = &(frames[f.id] = f);
    } else if (tag == "SG_" && cur != nullptr) {
      // SG_ name : start|bits@order sign (factor,offset) [min|max] "unit" receivers
      DbcSignal s;
      std::string colon, layout, scale, range;
      ls >> s.name >> colon >> layout >> scale >> range;
      EXPECT_EQ(colon, ":");
      unsigned start = 0, bits = 0;
      char order = 0, sign = 0;
      EXPECT_EQ(std::sscanf(layout.c_str(), "%u|%u@%c%c", &start, &bits, &order, &sign), 4) << layout;
      s.start = start;
      s.bits = bits;
      s.intel = order == '1';
      s.is_signed = sign == '-';
      EXPECT_EQ(std::sscanf(scale.c_str(), "(%lf,%lf)", &s.factor, &s.offset), 2) << scale;
      EXPECT_EQ(std::sscanf(range.c_str(), "[%lf|%lf]", &s.min, &s.max), 2) << range;
      const auto q1 = line.find('"'), q2 = line.find('"', q1 + 1);
      s.unit = line.substr(q1 + 1, q2 - q1 - 1);
      cur->signals.push_back(s);
    } else if (tag == "BA_") {
      std::string attr, obj;
      std::uint32_t id = 0;
      int value = 0;
      ls >> attr >> obj >> id >> value;
      if (attr == "\"VFrameFormat\"" && obj == "BO_" && frames.count(id)) frames[id].fd = value == 14;
    } else if (!tag.empty()) {
      cur = nullptr;
    }
  }
  return frames;
}

double dbc_decode(const DbcSignal& s, const std::uint8_t* d) {
  std::uint64_t u = 0;
  for (unsigned i = 0; i < s.bits; ++i) {
    const unsigned b = s.start + i;
    if ((d[b / 8] >> (b % 8)) & 1u) u |= std::uint64_t{1} << i;
  }
  std::int64_t raw = static_cast<std::int64_t>(u);
  if (s.is_signed && ((u >> (s.bits - 1)) & 1u)) raw -= std::int64_t{1} << s.bits;
  return static_cast<double>(raw) * s.factor + s.offset;
}

}  // namespace

TEST(PoseFramesDbc, MatchesTheLayoutTable) {
  const auto dbc = parse_dbc(DELTA_POSE_DBC);
  const std::uint32_t base = PoseFrameLayout{}.base_id;  // the DBC shows the default base
  ASSERT_EQ(dbc.size(), kPoseFrames.size());
  std::size_t signals = 0;
  for (const auto& fs : kPoseFrames) {
    const auto it = dbc.find(base + fs.offset);
    ASSERT_NE(it, dbc.end()) << fs.name;
    const DbcFrame& f = it->second;
    EXPECT_EQ(f.name, fs.name);
    EXPECT_EQ(f.dlc, fs.length) << fs.name;
    EXPECT_EQ(f.fd, fs.fd) << fs.name;
    for (const auto& s : f.signals) {
      const PoseSignalSpec* spec = nullptr;
      for (const auto& k : kPoseSignals)
        if (s.name == k.name) spec = &k;
      ASSERT_NE(spec, nullptr) << "DBC signal not in the layout: " << s.name;
      EXPECT_EQ(spec->frame, fs.offset) << s.name;
      EXPECT_EQ(s.start, spec->start_bit) << s.name;
      EXPECT_EQ(s.bits, spec->bits) << s.name;
      EXPECT_TRUE(s.intel) << s.name;
      EXPECT_EQ(s.is_signed, spec->is_signed) << s.name;
      EXPECT_NEAR(s.factor, spec->factor, 1e-12 * spec->factor) << s.name;
      EXPECT_EQ(s.offset, 0.0) << s.name;
      EXPECT_EQ(s.unit, spec->unit) << s.name;
      // The range is the representable one without the reserved most negative value.
      const double top = spec->is_signed ? (std::ldexp(1.0, spec->bits - 1) - 1.0) * spec->factor
                                         : (std::ldexp(1.0, spec->bits) - 1.0) * spec->factor;
      EXPECT_NEAR(s.max, top, 1e-9 * top) << s.name;
      EXPECT_NEAR(s.min, spec->is_signed ? -top : 0.0, 1e-9 * top) << s.name;
      EXPECT_LE(s.start + s.bits, 8u * f.dlc) << s.name;
      ++signals;
    }
  }
  EXPECT_EQ(signals, kPoseSignals.size());
}

TEST(PoseFramesDbc, DecodesWhatTheEncoderWrites) {
  const auto dbc = parse_dbc(DELTA_POSE_DBC);
  const PoseMessage m = sample_message(77);
  for (PoseFrameFormat fmt : {PoseFrameFormat::Classic, PoseFrameFormat::Fd}) {
    const PoseFrameLayout L{0x1F0, fmt};
    std::array<CanFrame, 5> f{};
    PoseEncodeStatus st{};
    const std::size_t n = encode_pose(L, m, f, st);
    ASSERT_GT(n, 0u);
    std::map<std::string, double> v;
    for (std::size_t i = 0; i < n; ++i) {
      const auto it = dbc.find(f[i].id);
      ASSERT_NE(it, dbc.end());
      EXPECT_EQ(it->second.dlc, f[i].len);
      for (const auto& s : it->second.signals) v[s.name] = dbc_decode(s, f[i].data.data());
    }
    const std::string pre = fmt == PoseFrameFormat::Fd ? "Fd_" : "";
    const double tol_v = fmt == PoseFrameFormat::Fd ? 1e-6 : 5e-4;
    const double tol_a = fmt == PoseFrameFormat::Fd ? 1e-6 : 1e-2;
    if (fmt == PoseFrameFormat::Classic) {
      EXPECT_NEAR(v["X_Pos"], m.sample.p.x(), 1e-9);
      EXPECT_NEAR(v["Y_Pos"], m.sample.p.y(), 1e-9);
      EXPECT_NEAR(v["Z_Pos"], m.sample.p.z(), 1e-9);
      EXPECT_NEAR(v["Phi_Pos"], m.sample.phi, 1e-6);
      EXPECT_NEAR(v["X_Vel"], m.sample.pd.x(), tol_v);
      EXPECT_NEAR(v["Phi_Vel"], m.sample.phid, 1e-3);
      EXPECT_NEAR(v["Acc_Y"], m.sample.pdd.y(), tol_a);
      EXPECT_NEAR(v["Acc_Phi"], m.sample.phidd, 10.0);
      for (const char* c : {"X_Counter", "Y_Counter", "Z_Counter", "Phi_Counter", "Acc_Counter"})
        EXPECT_EQ(v[c], 77.0) << c;
      EXPECT_EQ(v["X_Flags"], 3.0);
    } else {
      EXPECT_NEAR(v["Fd_X"], m.sample.p.x(), 1e-9);
      EXPECT_NEAR(v["Fd_Z"], m.sample.p.z(), 1e-9);
      EXPECT_NEAR(v["Fd_Vy"], m.sample.pd.y(), tol_v);
      EXPECT_NEAR(v["Fd_Az"], m.sample.pdd.z(), tol_a);
      EXPECT_NEAR(v["Fd_Phidd"], m.sample.phidd, 1e-6);
      EXPECT_EQ(v["Fd_Counter"], 77.0);
      EXPECT_EQ(v[pre + "Flags"], 3.0);
    }
  }
}
