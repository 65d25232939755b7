#include "closedloop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "delta/config/robot.hpp"
#include "delta/config/trajectory_csv.hpp"
#include "delta/control/ramp_in.hpp"

namespace delta::closedloop {
namespace {

using model::CartesianSample;
using model::Vec3;

template <typename F>
std::vector<CartesianSample> sampled(double period, double ramp, double duration, F f) {
  if (!(period > 0.0) || !(duration >= 0.0) || !(ramp >= 0.0))
    throw std::runtime_error("trajectory: period > 0, ramp >= 0 and duration >= 0 needed");
  const auto n = static_cast<std::size_t>(std::floor(duration / period + 1e-9)) + 1;
  std::vector<CartesianSample> v;
  v.reserve(n);
  const CartesianSample f0 = f(0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * period;
    v.push_back(control::ramp_in(f(t), f0, t, ramp));
  }
  return v;
}

CartesianSample lissajous(double t) {
  constexpr double tau = 2.0 * std::numbers::pi;
  constexpr double w1 = tau * 2.5, w2 = tau * 1.7, w3 = tau * 5.0;
  CartesianSample s;
  s.t = t;
  s.p = Vec3(0.25 * std::sin(w1 * t), 0.25 * std::sin(w2 * t), 0.1 * std::sin(w3 * t + std::numbers::pi / 2) - 0.7556);
  s.pd = Vec3(0.25 * w1 * std::cos(w1 * t), 0.25 * w2 * std::cos(w2 * t), 0.1 * w3 * std::cos(w3 * t + std::numbers::pi / 2));
  s.pdd = Vec3(-0.25 * w1 * w1 * std::sin(w1 * t), -0.25 * w2 * w2 * std::sin(w2 * t),
               -0.1 * w3 * w3 * std::sin(w3 * t + std::numbers::pi / 2));
  return s;
}

/// "250 Hz", "1 kHz".
std::string fmt_rate(double hz) {
  char b[32];
  if (hz >= 1000.0 && std::fmod(hz, 1000.0) == 0.0)
    std::snprintf(b, sizeof b, "%.0f kHz", hz / 1000.0);
  else
    std::snprintf(b, sizeof b, "%.0f Hz", hz);
  return b;
}

double to_double(const std::string& s, const std::string& where) {
  if (s == "nan" || s == "-nan" || s == "NaN") return std::numeric_limits<double>::quiet_NaN();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0') throw std::runtime_error(where + ": not a number: '" + s + "'");
  return v;
}

}  // namespace

std::vector<CartesianSample> ramped_test_trajectory(double period, double ramp, double duration) {
  return sampled(period, ramp, duration, [](double t) { return model::test_trajectory(t); });
}

std::vector<CartesianSample> pick_place_trajectory(double period, const model::PickPlaceShape& shape,
                                                   double duration) {
  if (const char* why = model::validate(shape)) throw std::runtime_error(std::string("pick_place: ") + why);
  return sampled(period, 0.0, duration, [&](double t) { return model::pick_place(shape, t); });
}

std::vector<CartesianSample> ramped_lissajous(double period, double ramp, double duration) {
  return sampled(period, ramp, duration, lissajous);
}

config::TrajectoryFile read_run_trajectory(const std::string& path, double period) {
  config::TrajectoryFile f;
  try {
    f = config::read_trajectory_csv(path);
  } catch (const config::ConfigError& e) {
    throw std::runtime_error(e.what());
  }
  if (f.samples.empty()) throw std::runtime_error(path + ": no samples");
  for (std::size_t j = 1; j < f.samples.size(); ++j) {
    const double dt = f.samples[j].t - f.samples[j - 1].t;
    if (std::abs(dt - period) > 1e-6 * period + 1e-9)
      throw std::runtime_error(path + ":" + std::to_string(f.lines[j]) + ": t: step " + std::to_string(dt) +
                               " s, expected the control period " + std::to_string(period) + " s");
  }
  return f;
}

std::vector<PayloadChange> parse_payload_schedule(const std::string& text) {
  std::vector<PayloadChange> out;
  if (text.empty()) return out;
  for (const std::string& item : config::split_fields(text, ',')) {
    const std::vector<std::string> tk = config::split_fields(item, ':');
    auto number = [&](const std::string& f, const char* what) {
      char* end = nullptr;
      const double v = std::strtod(f.c_str(), &end);
      if (f.empty() || end != f.c_str() + f.size() || !std::isfinite(v) || v < 0.0)
        throw std::runtime_error("--payload-schedule: '" + item + "': " + what + " must be a finite number >= 0");
      return v;
    };
    if (tk.size() != 2) throw std::runtime_error("--payload-schedule: '" + item + "': expected T:KG");
    PayloadChange c{number(tk[0], "the time T [s]"), number(tk[1], "the payload KG [kg]")};
    if (!out.empty() && !(c.t > out.back().t))
      throw std::runtime_error("--payload-schedule: '" + item + "': times must increase");
    out.push_back(c);
  }
  return out;
}

model::Params load_plant_params(const std::string& path) {
  try {
    return config::load_robot_config(path).params;
  } catch (const config::ConfigError& e) {
    throw std::runtime_error(std::string("--plant-config: ") + e.what());
  }
}

// ---------------------------------------------------------------- telemetry

std::vector<Row> read_telemetry(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::string line;
  if (!std::getline(f, line)) throw std::runtime_error(path + ": empty");
  std::erase(line, '\r');  // '\r\n' line ends (a '\r' is never part of a field)
  const std::vector<std::string> head = config::split_fields(line, ',');
  auto col = [&](const std::string& name) -> std::size_t {
    const auto it = std::find(head.begin(), head.end(), name);
    if (it == head.end()) throw std::runtime_error(path + ": no column '" + name + "'");
    return static_cast<std::size_t>(it - head.begin());
  };
  const std::size_t c_cycle = col("cycle"), c_t = col("t_s"), c_state = col("state");
  const std::array<std::size_t, 4> c_pd{col("x_d"), col("y_d"), col("z_d"), col("phi_d")};
  const std::array<std::size_t, 3> c_p{col("x"), col("y"), col("z")};
  const auto it_est = std::find(head.begin(), head.end(), "payload_est");
  const auto it_bel = std::find(head.begin(), head.end(), "payload_belief");
  const bool has_est = it_est != head.end() && it_bel != head.end();
  const auto c_est = static_cast<std::size_t>(it_est - head.begin()), c_bel = static_cast<std::size_t>(it_bel - head.begin());
  std::array<std::size_t, 4> c_qd{}, c_q{}, c_ff{}, c_cmd{}, c_tau{};
  for (std::size_t i = 0; i < 4; ++i) {
    const std::string k = std::to_string(i + 1);
    c_qd[i] = col("q_d" + k);
    c_q[i] = col("q" + k);
    c_ff[i] = col("tau_ff" + k);
    c_cmd[i] = col("tau_cmd" + k);
    c_tau[i] = col("tau" + k);
  }
  std::vector<Row> rows;
  int ln = 1;
  while (std::getline(f, line)) {
    ++ln;
    if (line.empty()) continue;
    std::erase(line, '\r');
    const std::vector<std::string> v = config::split_fields(line, ',');
    if (v.size() != head.size()) throw std::runtime_error(path + ":" + std::to_string(ln) + ": wrong number of fields");
    const std::string where = path + ":" + std::to_string(ln);
    Row r;
    r.cycle = static_cast<std::uint64_t>(to_double(v[c_cycle], where));
    r.t = to_double(v[c_t], where);
    r.state = static_cast<int>(to_double(v[c_state], where));
    for (std::size_t i = 0; i < 4; ++i) {
      r.p_d[i] = to_double(v[c_pd[i]], where);
      r.q_d[i] = to_double(v[c_qd[i]], where);
      r.q[i] = to_double(v[c_q[i]], where);
      r.tau_ff[i] = to_double(v[c_ff[i]], where);
      r.tau_cmd[i] = to_double(v[c_cmd[i]], where);
      r.tau[i] = to_double(v[c_tau[i]], where);
    }
    for (std::size_t i = 0; i < 3; ++i) r.p[i] = to_double(v[c_p[i]], where);
    r.payload_est = has_est ? to_double(v[c_est], where) : std::numeric_limits<double>::quiet_NaN();
    r.payload_belief = has_est ? to_double(v[c_bel], where) : std::numeric_limits<double>::quiet_NaN();
    rows.push_back(r);
  }
  return rows;
}

std::vector<double> row_times(const std::vector<Row>& rows, const std::vector<CartesianSample>& traj) {
  constexpr int kRunning = 3;  // control::SupervisorState::Running
  constexpr double kMatch = 1e-9;
  std::vector<double> t_row(rows.size(), std::numeric_limits<double>::quiet_NaN());
  std::size_t j = 0;
  std::size_t matched = 0;
  for (std::size_t n = 0; n < rows.size() && j < traj.size(); ++n) {
    if (rows[n].state != kRunning) continue;
    for (std::size_t k = j; k < std::min(traj.size(), j + 8); ++k) {
      const CartesianSample& s = traj[k];
      if (std::abs(rows[n].p_d[0] - s.p.x()) < kMatch && std::abs(rows[n].p_d[1] - s.p.y()) < kMatch &&
          std::abs(rows[n].p_d[2] - s.p.z()) < kMatch && std::abs(rows[n].p_d[3] - s.phi) < kMatch) {
        t_row[n] = s.t;
        j = k + 1;
        ++matched;
        break;
      }
    }
  }
  if (matched == 0) throw std::runtime_error("evaluate: no telemetry row follows the trajectory");
  return t_row;
}

std::vector<PayloadFollow> payload_follow(const std::vector<Row>& rows, const std::vector<double>& t_row,
                                          const std::vector<CartesianSample>& traj,
                                          const std::vector<PayloadChange>& schedule) {
  std::vector<PayloadFollow> out;
  for (std::size_t i = 0; i < schedule.size(); ++i) {
    PayloadFollow f;
    f.t = schedule[i].t;
    f.kg = schedule[i].kg;
    f.tol = f.kg > 0.0 ? 0.05 * f.kg : 0.025;
    const double t_end = i + 1 < schedule.size() ? schedule[i + 1].t : std::numeric_limits<double>::infinity();
    f.motion_s = std::numeric_limits<double>::quiet_NaN();
    for (const CartesianSample& s : traj)
      if (s.t >= f.t && s.t < t_end && s.pd.norm() > 0.01) {
        f.motion_s = s.t;
        break;
      }
    // The last row of the interval outside the tolerance: the estimate settles after it.
    double last_out = -std::numeric_limits<double>::infinity(), first_in = std::numeric_limits<double>::quiet_NaN();
    bool any = false;
    for (std::size_t n = 0; n < rows.size(); ++n) {
      if (!(t_row[n] >= f.t && t_row[n] < t_end)) continue;
      any = true;
      const double e = std::abs(rows[n].payload_est - f.kg);
      f.end_err_kg = e;
      if (!(e <= f.tol)) {
        last_out = t_row[n];
        first_in = std::numeric_limits<double>::quiet_NaN();
      } else if (std::isnan(first_in)) {
        first_in = t_row[n];
      }
    }
    if (!any || std::isnan(first_in)) f.settle_s = std::numeric_limits<double>::quiet_NaN();
    else if (std::isnan(f.motion_s)) f.settle_s = last_out < f.t ? 0.0 : std::numeric_limits<double>::quiet_NaN();
    else f.settle_s = std::max(0.0, first_in - f.motion_s);
    out.push_back(f);
  }
  return out;
}

Metrics evaluate(const std::vector<Row>& rows, const std::vector<CartesianSample>& traj, double t_from, int lag, int q_lead) {
  const std::vector<double> t_row = row_times(rows, traj);
  Metrics m;
  m.t_first = std::numeric_limits<double>::infinity();
  m.t_last = -m.t_first;
  auto err = [&](std::size_t n, int L) -> double {
    const std::size_t a = n + static_cast<std::size_t>(L);
    if (a >= rows.size()) return std::numeric_limits<double>::quiet_NaN();
    const Row& d = rows[n];
    const Row& r = rows[a];
    const double dx = d.p_d[0] - r.p[0], dy = d.p_d[1] - r.p[1], dz = d.p_d[2] - r.p[2];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
  };
  for (int L = 0; L < 5; ++L) {
    double s2 = 0.0;
    std::size_t c = 0;
    for (std::size_t n = 0; n < rows.size(); ++n) {
      if (!(t_row[n] >= t_from)) continue;
      const double e = err(n, L);
      if (!std::isfinite(e)) continue;
      s2 += e * e;
      ++c;
    }
    m.rms_by_lag[static_cast<std::size_t>(L)] = c > 0 ? std::sqrt(s2 / static_cast<double>(c))
                                                      : std::numeric_limits<double>::quiet_NaN();
  }
  double s2 = 0.0, q2 = 0.0;
  for (std::size_t n = 0; n < rows.size(); ++n) {
    if (!(t_row[n] >= t_from)) continue;
    const double e = err(n, lag);
    const std::size_t a = n + static_cast<std::size_t>(lag);
    if (!std::isfinite(e)) {
      // FK of the measured angles failed or the run ended: a missing sample counts as
      // a failure of the run, not as a small error.
      if (a < rows.size()) throw std::runtime_error("evaluate: measured pose not finite at cycle " +
                                                    std::to_string(rows[a].cycle));
      continue;
    }
    ++m.samples;
    s2 += e * e;
    m.max_m = std::max(m.max_m, e);
    const std::size_t nq = n >= static_cast<std::size_t>(q_lead) ? n - static_cast<std::size_t>(q_lead) : 0;
    for (std::size_t i = 0; i < 3; ++i) {
      const double dq = rows[nq].q_d[i] - rows[a].q[i];
      q2 += dq * dq;
      m.peak_tau = std::max(m.peak_tau, std::abs(rows[n].tau[i]));
      m.peak_cmd = std::max(m.peak_cmd, std::abs(rows[n].tau_cmd[i]));
    }
    m.t_first = std::min(m.t_first, t_row[n]);
    m.t_last = std::max(m.t_last, t_row[n]);
  }
  if (m.samples == 0) throw std::runtime_error("evaluate: no sample in the window");
  m.rms_m = std::sqrt(s2 / static_cast<double>(m.samples));
  m.rms_q = std::sqrt(q2 / (3.0 * static_cast<double>(m.samples)));
  return m;
}

ContinuousMetrics evaluate_continuous(const model::Params& P, const std::vector<Row>& rows,
                                      const std::vector<std::size_t>& row_iteration,
                                      const std::vector<PlantSample>& plant,
                                      const std::vector<CartesianSample>& traj, double period, double t_from) {
  if (row_iteration.size() != rows.size()) throw std::runtime_error("evaluate_continuous: one iteration per row needed");
  if (traj.size() < 2) throw std::runtime_error("evaluate_continuous: no trajectory");
  const std::vector<double> t_row = row_times(rows, traj);
  // the trajectory time of each iteration's SYNC: that of the row of the iteration before
  std::vector<double> t_sync(row_iteration.empty() ? 0 : row_iteration.back() + 2,
                             std::numeric_limits<double>::quiet_NaN());
  for (std::size_t n = 0; n < rows.size(); ++n)
    if (row_iteration[n] + 1 < t_sync.size()) t_sync[row_iteration[n] + 1] = t_row[n];
  ContinuousMetrics m;
  double s2 = 0.0;
  const double t0 = traj.front().t;
  for (const PlantSample& x : plant) {
    if (x.iteration >= t_sync.size() || !(t_sync[x.iteration] >= t_from)) continue;
    const double t = t_sync[x.iteration] + x.since_sync;
    const auto j = static_cast<std::size_t>(std::floor((t - t0) / period + 1e-9));
    if (j + 1 >= traj.size()) continue;
    const CartesianSample d = model::hermite5(traj[j], traj[j + 1], period, (t - traj[j].t) / period);
    model::Vec3 p;
    if (!model::forward_kinematics(P, model::Vec3(x.q[0], x.q[1], x.q[2]), p).ok())
      throw std::runtime_error("evaluate_continuous: forward kinematics failed between SYNCs");
    const double e = (p - d.p).norm();
    s2 += e * e;
    m.max_m = std::max(m.max_m, e);
    ++m.samples;
  }
  if (m.samples == 0) throw std::runtime_error("evaluate_continuous: no substep in the window");
  m.rms_m = std::sqrt(s2 / static_cast<double>(m.samples));
  return m;
}

// ---------------------------------------------------------------- capture

namespace {

struct Frame {
  std::uint32_t id = 0;
  bool err = false, ext = false, fd = false;
  std::vector<std::uint8_t> data;
};

bool parse_candump_line(const std::string& line, Frame& f) {
  // "(1702490000.123456) vcan0 181#2702A0860100"   (FD: "ID##<flags><data>")
  std::istringstream in(line);
  std::string ts, iface, body;
  if (!(in >> ts >> iface >> body)) return false;
  const auto hash = body.find('#');
  if (hash == std::string::npos) return false;
  const std::string id = body.substr(0, hash);
  f.id = static_cast<std::uint32_t>(std::stoul(id, nullptr, 16));
  f.ext = id.size() > 3;
  f.err = f.ext && (f.id & 0x20000000U) != 0;
  std::string hex = body.substr(hash + 1);
  f.fd = !hex.empty() && hex[0] == '#';
  if (f.fd) hex = hex.substr(2);  // "#" and the flags nibble
  if (!hex.empty() && hex[0] == 'R') hex.clear();
  f.data.clear();
  for (std::size_t k = 0; k + 1 < hex.size(); k += 2)
    f.data.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(k, 2), nullptr, 16)));
  return true;
}

std::int64_t le(const std::vector<std::uint8_t>& d, std::size_t at, std::size_t n, bool is_signed) {
  std::uint64_t v = 0;
  for (std::size_t k = 0; k < n; ++k) v |= static_cast<std::uint64_t>(d[at + k]) << (8 * k);
  if (is_signed && n < 8 && (v >> (8 * n - 1)) != 0) v |= ~0ULL << (8 * n);
  return static_cast<std::int64_t>(v);
}

}  // namespace

CaptureCheck check_capture(const std::string& candump_log, const CaptureLimits& lim) {
  std::ifstream in(candump_log);
  if (!in) throw std::runtime_error(candump_log + ": cannot open");
  CaptureCheck c;
  struct Drive {
    bool enabled = false, was_enabled = false, left = false;
    bool have_pos = false;
    std::int64_t pos = 0;
  };
  std::array<Drive, 4> d{};
  const double counts_per_rad = lim.counts_per_rev * lim.gear / (2.0 * std::numbers::pi);
  const double nm_per_permille = lim.rated_mNm * 1e-6 * lim.gear;  // joint side
  auto problem = [&](const std::string& s) {
    if (c.problems.size() < 8) c.problems.push_back(s);
  };
  std::string line;
  Frame f;
  while (std::getline(in, line)) {
    if (!parse_candump_line(line, f)) continue;
    ++c.frames;
    if (f.err) {
      ++c.error_frames;
      continue;
    }
    if (f.ext) continue;
    if (f.id == 0x080) {
      ++c.syncs;
      continue;
    }
    const std::uint32_t fn = f.id & 0x780U, node = f.id & 0x7FU;
    if (node < 1 || node > 4) continue;
    Drive& dr = d[node - 1];
    const std::size_t i = node - 1;
    if (fn == 0x180 && f.data.size() >= 6) {  // TPDO1: statusword, position actual
      ++c.tpdos;
      const auto sw = static_cast<std::uint16_t>(le(f.data, 0, 2, false));
      dr.enabled = (sw & 0x6F) == 0x27;
      if (dr.enabled) dr.was_enabled = true;
      if (dr.was_enabled && !dr.enabled) dr.left = true;
      if (dr.enabled) dr.left = false;
      dr.pos = le(f.data, 2, 4, true);
      dr.have_pos = true;
    } else if (fn == 0x280) {
      ++c.tpdos;
    } else if (fn == 0x200) {  // RPDO1
      ++c.rpdos;
      const auto cw = static_cast<std::uint16_t>(le(f.data, 0, 2, false));
      const bool enable_op = (cw & 0x0F) == 0x0F;
      if (!lim.cst && f.data.size() >= 6) {
        const std::int64_t target = le(f.data, 2, 4, true);
        const double q = static_cast<double>(target) / counts_per_rad;
        if (!(q >= lim.q_min[i] && q <= lim.q_max[i])) {
          ++c.out_of_limits;
          problem("node " + std::to_string(node) + ": target position " + std::to_string(q) + " rad outside the joint limits");
        }
        if (dr.left && dr.have_pos && std::llabs(target - dr.pos) > 64) {
          ++c.setpoints_after_stop;
          problem("node " + std::to_string(node) + ": target position moves after the drive left operation enabled");
        }
      } else if (lim.cst && f.data.size() >= 4) {
        const double tau = static_cast<double>(le(f.data, 2, 2, true)) * nm_per_permille;
        if (std::abs(tau) > lim.tau_max[i] + nm_per_permille) {
          ++c.out_of_limits;
          problem("node " + std::to_string(node) + ": target torque " + std::to_string(tau) + " N m above the limit");
        }
        if (dr.left && tau != 0.0) {
          ++c.setpoints_after_stop;
          problem("node " + std::to_string(node) + ": target torque after the drive left operation enabled");
        }
      } else {
        problem("node " + std::to_string(node) + ": short RPDO1");
        ++c.out_of_limits;
      }
      if (dr.left && enable_op) {
        ++c.setpoints_after_stop;
        problem("node " + std::to_string(node) + ": enable operation sent again after the stop");
      }
    } else if (fn == 0x300 && !lim.cst && f.data.size() >= 6) {  // RPDO2: velocity and torque offsets
      ++c.rpdos;
      const std::int64_t v = le(f.data, 0, 4, true);
      const double tau = static_cast<double>(le(f.data, 4, 2, true)) * nm_per_permille;
      if (std::abs(tau) > lim.tau_max[i] + nm_per_permille) {
        ++c.out_of_limits;
        problem("node " + std::to_string(node) + ": torque offset " + std::to_string(tau) + " N m above the limit");
      }
      if (dr.left && (v != 0 || tau != 0.0)) {
        ++c.setpoints_after_stop;
        problem("node " + std::to_string(node) + ": offsets after the drive left operation enabled");
      }
    }
  }
  c.enabled_seen = std::all_of(d.begin(), d.end(), [](const Drive& x) { return x.was_enabled; });
  c.disabled_at_end = std::all_of(d.begin(), d.end(), [](const Drive& x) { return x.was_enabled && !x.enabled; });
  return c;
}

// ---------------------------------------------------------------- results

std::string format_result(const Result& r) {
  std::string s;
  for (const auto& [k, v] : r) {
    s += k;
    s += '=';
    s += v;
    s += '\n';
  }
  return s;
}

Result parse_result(const std::string& text) {
  Result r;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto eq = line.find('=');
    if (eq == std::string::npos || eq == 0) continue;
    std::string v = line.substr(eq + 1);
    if (!v.empty() && v.back() == '\r') v.pop_back();
    r[line.substr(0, eq)] = v;
  }
  return r;
}

Table make_table(const std::vector<Result>& runs) {
  Table t;
  std::map<std::string, const Result*> by;
  for (const Result& r : runs)
    if (r.count("name")) by[r.at("name")] = &r;
  auto num = [](const Result& r, const char* k) {
    const auto it = r.find(k);
    return it == r.end() ? std::numeric_limits<double>::quiet_NaN() : std::strtod(it->second.c_str(), nullptr);
  };
  auto get = [&](const char* k) -> const Result* {
    const auto it = by.find(k);
    return it == by.end() ? nullptr : it->second;
  };
  char buf[512];
  t.text += "| run | mode | model level | payload belief [kg] | RMS path error [mm] | max path error [mm] | "
            "RMS crank error [mrad] | peak torque [N m] |\n|---|---|---|---|---|---|---|---|\n";
  static const char* const order[] = {"none", "velocity", "ct_r0", "ct_r1", "ct_r2", "ct_r3", "cst_ct", "ct_belief"};
  for (const char* n : order) {
    const Result* r = get(n);
    if (r == nullptr) {
      t.text += std::string("| ") + n + " | (missing) | | | | | | |\n";
      t.ok = false;
      continue;
    }
    std::snprintf(buf, sizeof buf, "| %s | %s | %s | %s | %.4f | %.4f | %.4f | %.2f |\n", n, r->at("mode").c_str(),
                  r->count("reduction") ? r->at("reduction").c_str() : "-", r->count("belief") ? r->at("belief").c_str() : "-",
                  1e3 * num(*r, "rms_m"), 1e3 * num(*r, "max_m"), 1e3 * num(*r, "rms_q"), num(*r, "peak_tau"));
    t.text += buf;
  }
  struct Ratio {
    const char* what;
    const char* a;
    const char* b;
    double target;
    bool at_least;
  };
  static const Ratio ratios[] = {
      {"no feedforward / computed-torque feedforward (RMS)", "none", "ct_r0", 20.0, true},
      {"velocity feedforward / computed-torque feedforward (RMS)", "velocity", "ct_r0", 5.0, true},
      {"payload belief -10 % / nominal (RMS)", "ct_belief", "ct_r0", 2.0, false},
  };
  t.text += "\n| ratio | measured | target | met |\n|---|---|---|---|\n";
  for (const Ratio& q : ratios) {
    const Result* a = get(q.a);
    const Result* b = get(q.b);
    if (a == nullptr || b == nullptr) {
      std::snprintf(buf, sizeof buf, "| %s | (run missing) | %s %.0f | no |\n", q.what, q.at_least ? ">=" : "<=", q.target);
      t.text += buf;
      t.ok = false;
      continue;
    }
    const double v = num(*a, "rms_m") / num(*b, "rms_m");
    const bool met = q.at_least ? v >= q.target : v <= q.target;
    if (!met) t.ok = false;
    std::snprintf(buf, sizeof buf, "| %s | %.2f | %s %.0f | %s |\n", q.what, v, q.at_least ? ">=" : "<=", q.target,
                  met ? "yes" : "NO");
    t.text += buf;
  }
  return t;
}

Table make_grid(const std::vector<Result>& runs) {
  Table t;
  auto text = [](const Result& r, const char* k, const char* dflt) {
    const auto it = r.find(k);
    return it == r.end() ? std::string(dflt) : it->second;
  };
  auto num = [](const Result& r, const char* k) {
    const auto it = r.find(k);
    return it == r.end() ? std::numeric_limits<double>::quiet_NaN() : std::strtod(it->second.c_str(), nullptr);
  };
  // (motion, rate, interpolation) -> the three runs
  struct Cell {
    const Result* none = nullptr;
    const Result* velocity = nullptr;
    const Result* ct = nullptr;
    std::string bus, pdo_ct, pdo_velocity;
  };
  struct Key {
    int motion;  // report first
    double rate;
    int interpolation;  // linear, cubic, hold
    bool operator<(const Key& o) const {
      return std::tie(motion, rate, interpolation) < std::tie(o.motion, o.rate, o.interpolation);
    }
  };
  static const char* const kInterp[] = {"linear", "cubic", "hold"};
  std::map<Key, Cell> cells;
  for (const Result& r : runs) {
    // the drives' kind as configured (csp_none runs cubic drives linearly: the row's "none")
    const std::string mode = text(r, "mode", ""), motion = text(r, "motion", "report"),
                      ip = text(r, "drives", text(r, "interpolation", "").c_str());
    const double period = num(r, "period_s");
    int k = -1;
    for (int i = 0; i < 3; ++i)
      if (ip == kInterp[i]) k = i;
    if (k < 0 || !(period > 0.0)) continue;
    Cell& c = cells[Key{motion == "report" ? 0 : 1, std::round(1.0 / period), k}];
    c.bus = text(r, "bus", "?");
    if (mode == "csp_none") c.none = &r;
    if (mode == "csp_velocity") {
      c.velocity = &r;
      c.pdo_velocity = text(r, "pdo", "");
    }
    if (mode == "csp_torque" && text(r, "reduction", "0") == "0") {
      c.ct = &r;
      c.pdo_ct = text(r, "pdo", "");
    }
  }
  char buf[640];
  t.text +=
      "| trajectory | rate, bus (PDO layout) | drive interpolation | none [mm] | velocity FF [mm] | CT-FF [mm] | "
      "none / CT-FF | velocity FF / CT-FF | between SYNCs: velocity FF / CT-FF [mm] | target |\n"
      "|---|---|---|---:|---:|---:|---:|---:|---:|---|\n";
  std::string misses;
  for (const auto& [key, c] : cells) {
    const std::string motion = key.motion == 0 ? "report (50)-(52)" : "pick-and-place";
    std::string bus = fmt_rate(key.rate) + " " + (c.bus == "fd" ? "CAN FD" : "classic");
    if (!c.pdo_ct.empty() || !c.pdo_velocity.empty())
      bus += " (" + (c.pdo_ct == c.pdo_velocity ? c.pdo_ct : c.pdo_velocity + " / " + c.pdo_ct) + ")";
    auto mm = [&](const Result* r, const char* k) {
      if (r == nullptr) return std::string("(missing)");
      char b[32];
      std::snprintf(b, sizeof b, "%.4f", 1e3 * num(*r, k));
      return std::string(b);
    };
    auto ratio = [&](const Result* a, const Result* b) {
      if (a == nullptr || b == nullptr) return std::numeric_limits<double>::quiet_NaN();
      return num(*a, "rms_m") / num(*b, "rms_m");
    };
    const double rn = ratio(c.none, c.ct), rv = ratio(c.velocity, c.ct);
    if (c.none == nullptr || c.velocity == nullptr || c.ct == nullptr) t.ok = false;
    // the target: pick-and-place, cubic drives, 500 Hz classic and 1 kHz FD
    std::string target = "-";
    const bool targeted = key.motion == 1 && key.interpolation == 1 &&
                          ((key.rate == 500.0 && c.bus == "classic") || (key.rate == 1000.0 && c.bus == "fd"));
    if (targeted) {
      const bool met = rv >= 5.0;
      target = met ? ">= 5: met" : ">= 5: MISSED";
      if (!met) {
        t.ok = false;
        misses += " " + fmt_rate(key.rate);
      }
    }
    std::snprintf(buf, sizeof buf, "| %s | %s | %s | %s | %s | %s | %.1f | %.2f | %s / %s | %s |\n", motion.c_str(),
                  bus.c_str(), kInterp[key.interpolation], mm(c.none, "rms_m").c_str(), mm(c.velocity, "rms_m").c_str(),
                  mm(c.ct, "rms_m").c_str(), rn, rv, mm(c.velocity, "rms_cont_m").c_str(), mm(c.ct, "rms_cont_m").c_str(),
                  target.c_str());
    t.text += buf;
  }
  if (cells.empty()) {
    t.text += "(no runs)\n";
    t.ok = false;
  }
  if (!misses.empty()) t.text += "\nTarget missed (pick-and-place, cubic drives) at" + misses + ".\n";
  return t;
}

}  // namespace delta::closedloop
