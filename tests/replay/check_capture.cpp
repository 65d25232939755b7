// replay_check_capture: checks a candump -L capture of delta-replay answering SYNCs,
// decoding the pose frames with the layout read from the DBC file (not the project's
// codec):
//   - every SYNC is followed by exactly one complete pose set before the next SYNC
//     (POSE_X..POSE_PHI, and POSE_ACC when flagged; or one POSE_FD frame),
//   - all frames of a set carry the same counter, and counters increase by one per SYNC,
//   - the values decode to the test trajectory at (k + lead) / rate to within one LSB of
//     each signal (velocities and accelerations too, when flagged).
//
//   replay_check_capture LOG DBC RATE_HZ LEAD T0 EXPECTED_SETS [BASE_ID]
// Exit 0 if all holds, else 1 with one line per problem (at most 20).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "delta/model/trajectory.hpp"

namespace {

struct Signal {
  std::string name;
  unsigned start = 0, bits = 0;
  bool is_signed = false;
  double factor = 1.0;
};
struct Message {
  std::string name;
  unsigned len = 0;
  std::vector<Signal> signals;
};

std::map<unsigned, Message> read_dbc(const std::string& path) {
  std::ifstream in(path);
  std::map<unsigned, Message> out;
  std::string line;
  unsigned cur = 0;
  bool have = false;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string tok;
    ss >> tok;
    if (tok == "BO_") {
      unsigned id = 0, len = 0;
      std::string name;
      ss >> id >> name >> len;
      if (!name.empty() && name.back() == ':') name.pop_back();
      out[id] = Message{name, len, {}};
      cur = id;
      have = true;
    } else if (tok == "SG_" && have) {
      // SG_ NAME : START|BITS@1+ (FACTOR,OFFSET) ...
      Signal s;
      std::string colon, spec, scale;
      ss >> s.name >> colon >> spec >> scale;
      unsigned start = 0, bits = 0;
      char order = 0, sign = 0;
      if (std::sscanf(spec.c_str(), "%u|%u@%c%c", &start, &bits, &order, &sign) != 4 || order != '1') continue;
      s.start = start;
      s.bits = bits;
      s.is_signed = sign == '-';
      s.factor = std::atof(scale.c_str() + 1);
      out[cur].signals.push_back(s);
    }
  }
  return out;
}

struct Frame {
  unsigned id = 0;
  std::vector<std::uint8_t> data;
};

bool parse_line(const std::string& line, Frame& f) {
  // "(ts) iface ID#HEX" or "(ts) iface ID##FHEX"
  std::istringstream ss(line);
  std::string ts, iface, body;
  ss >> ts >> iface >> body;
  const auto h = body.find('#');
  if (h == std::string::npos) return false;
  f.id = static_cast<unsigned>(std::strtoul(body.substr(0, h).c_str(), nullptr, 16));
  std::string hex = body.substr(h + 1);
  if (!hex.empty() && hex[0] == '#') hex = hex.substr(2);  // FD: '#', flags nibble
  f.data.clear();
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    f.data.push_back(static_cast<std::uint8_t>(std::strtoul(hex.substr(i, 2).c_str(), nullptr, 16)));
  return true;
}

/// Intel byte order: the LSB at `start`, raw value as signed or unsigned.
std::int64_t raw_value(const std::vector<std::uint8_t>& d, const Signal& s) {
  std::uint64_t v = 0;
  for (unsigned b = 0; b < s.bits; ++b) {
    const unsigned bit = s.start + b;
    if (bit / 8 < d.size() && ((d[bit / 8] >> (bit % 8)) & 1u)) v |= std::uint64_t{1} << b;
  }
  if (s.is_signed && s.bits < 64 && (v >> (s.bits - 1)) & 1u) v |= ~std::uint64_t{0} << s.bits;
  return static_cast<std::int64_t>(v);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 7) {
    std::fprintf(stderr, "usage: %s LOG DBC RATE_HZ LEAD T0 EXPECTED_SETS [BASE_ID]\n", argv[0]);
    return 2;
  }
  const auto dbc = read_dbc(argv[2]);
  const double rate = std::atof(argv[3]);
  const int lead = std::atoi(argv[4]);
  const double t0 = std::atof(argv[5]);
  const int expected = std::atoi(argv[6]);
  const unsigned base = argc > 7 ? static_cast<unsigned>(std::strtoul(argv[7], nullptr, 0)) : 0x1F0;
  const unsigned dbc_base = 0x1F0;  // the DBC shows the default base
  if (dbc.size() < 6) {
    std::printf("FAIL: %s: expected 6 frames, found %zu\n", argv[2], dbc.size());
    return 1;
  }
  std::ifstream in(argv[1]);
  std::string line;
  int problems = 0;
  auto fail = [&](const std::string& m) {
    if (++problems <= 20) std::printf("FAIL: %s\n", m.c_str());
  };

  int syncs = 0, sets = 0;
  long last_counter = -1;
  // signals of the set being collected, by name; frames seen since the SYNC
  std::map<std::string, double> val;
  std::map<std::string, std::int64_t> raw;
  std::map<std::string, double> lsb;
  std::vector<unsigned> seen;
  auto close_set = [&]() {
    if (syncs == 0) {
      if (!seen.empty()) fail("pose frames before the first SYNC");
      return;
    }
    const int k = syncs - 1;
    if (seen.empty()) {
      fail("SYNC " + std::to_string(k) + " not answered");
      return;
    }
    const bool fd = seen.size() == 1 && seen[0] == dbc_base + 5;
    const std::string P = fd ? "Fd_" : "";
    auto get = [&](const std::string& n) { return val.count(n) ? val[n] : NAN; };
    const double flags = fd ? get("Fd_Flags") : get("X_Flags");
    const bool with_vel = (static_cast<int>(flags) & 1) != 0;
    const bool with_acc = (static_cast<int>(flags) & 2) != 0;
    std::vector<unsigned> want;
    if (fd) want = {dbc_base + 5};
    else {
      want = {dbc_base, dbc_base + 1, dbc_base + 2, dbc_base + 3};
      if (with_acc) want.push_back(dbc_base + 4);
    }
    if (seen != want) fail("SYNC " + std::to_string(k) + ": " + std::to_string(seen.size()) + " frames, not one set in order");
    // counters: all equal, one more than the previous set
    long c = -1;
    for (const auto& [n, v] : raw) {
      if (n.find("Counter") == std::string::npos) continue;
      if (c >= 0 && v != c) fail("SYNC " + std::to_string(k) + ": counters differ within the set");
      c = static_cast<long>(v);
    }
    const long mod = fd ? 65536 : 256;
    if (c != (k + lead) % mod) fail("SYNC " + std::to_string(k) + ": counter " + std::to_string(c));
    if (last_counter >= 0 && c != (last_counter + 1) % mod) fail("SYNC " + std::to_string(k) + ": counter not +1");
    last_counter = c;
    const delta::model::CartesianSample s = delta::model::test_trajectory(t0 + (k + lead) / rate);
    auto check = [&](const std::string& n, double expect) {
      const double v = get(n);
      if (!(std::fabs(v - expect) <= lsb[n] * 1.0000001))
        fail("SYNC " + std::to_string(k) + ": " + n + " = " + std::to_string(v) + ", trajectory " +
             std::to_string(expect) + " (LSB " + std::to_string(lsb[n]) + ")");
    };
    check(fd ? "Fd_X" : "X_Pos", s.p.x());
    check(fd ? "Fd_Y" : "Y_Pos", s.p.y());
    check(fd ? "Fd_Z" : "Z_Pos", s.p.z());
    check(fd ? "Fd_Phi" : "Phi_Pos", s.phi);
    if (with_vel) {
      check(fd ? "Fd_Vx" : "X_Vel", s.pd.x());
      check(fd ? "Fd_Vy" : "Y_Vel", s.pd.y());
      check(fd ? "Fd_Vz" : "Z_Vel", s.pd.z());
    }
    if (with_acc) {
      check(fd ? "Fd_Ax" : "Acc_X", s.pdd.x());
      check(fd ? "Fd_Ay" : "Acc_Y", s.pdd.y());
      check(fd ? "Fd_Az" : "Acc_Z", s.pdd.z());
    }
    ++sets;
    (void)P;
  };

  Frame f;
  while (std::getline(in, line)) {
    if (!parse_line(line, f)) continue;
    if (f.id == 0x080) {
      close_set();
      ++syncs;
      val.clear();
      raw.clear();
      seen.clear();
      continue;
    }
    if (f.id < base || f.id > base + 5) continue;
    const unsigned id = f.id - base + dbc_base;
    const auto it = dbc.find(id);
    if (it == dbc.end()) continue;
    if (f.data.size() != it->second.len) fail(it->second.name + ": " + std::to_string(f.data.size()) + " bytes");
    seen.push_back(id);
    for (const Signal& s : it->second.signals) {
      raw[s.name] = raw_value(f.data, s);
      val[s.name] = static_cast<double>(raw[s.name]) * s.factor;
      lsb[s.name] = s.factor;
    }
  }
  close_set();
  std::printf("capture: %d SYNCs, %d pose sets checked against the test trajectory\n", syncs, sets);
  if (syncs != expected) fail("expected " + std::to_string(expected) + " SYNCs in the capture");
  if (sets != expected) fail("expected " + std::to_string(expected) + " answered SYNCs");
  return problems == 0 ? 0 : 1;
}
