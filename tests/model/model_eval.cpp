// model_eval: prints the model's outputs for states read from stdin, one per line,
// for checks by external tools (tools/derive/check_cpp.py). Default parameters.
//
// Input line:  level payload x y z xd yd zd xdd ydd zdd      (SI: -, kg, m, m/s, m/s^2)
// Output line: code q1 q2 q3 qd1 qd2 qd3 qdd1 qdd2 qdd3 tau1 tau2 tau3
//              M11 M12 M13 M21 M22 M23 M31 M32 M33 h1 h2 h3 E
// with code 0 for success (then every number is printed with %.17g), or the status code
// (1 non-finite, 2 unreachable, 3 singular) and nothing else on the line.
#include <cstdio>

#include "delta/model/dynamics.hpp"

int main() {
  namespace dm = delta::model;
  const dm::Params P = dm::default_params();
  int level = 0;
  double payload = 0.0;
  double v[9];
  while (std::scanf("%d %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &level, &payload, &v[0], &v[1],
                    &v[2], &v[3], &v[4], &v[5], &v[6], &v[7], &v[8]) == 11) {
    const dm::Vec3 p(v[0], v[1], v[2]), pd(v[3], v[4], v[5]), pdd(v[6], v[7], v[8]);
    dm::KinData kd;
    dm::Status st = dm::inverse_kinematics(P, p, kd);
    if (st.ok()) st = dm::differential_kinematics(P, pd, pdd, kd);
    const dm::MassModel m = dm::mass_model(P, static_cast<dm::Reduction>(level), payload, p);
    dm::Vec4 tau = dm::Vec4::Zero();
    dm::Mat3 M = dm::Mat3::Zero();
    dm::Vec3 h = dm::Vec3::Zero();
    if (st.ok()) st = dm::inverse_dynamics(P, m, kd, 0.0, 0.0, tau);
    if (st.ok()) st = dm::joint_space_model(P, m, kd, M, h);
    if (!st.ok()) {
      std::printf("%d\n", static_cast<int>(st.code));
      continue;
    }
    std::printf("0");
    for (int i = 0; i < 3; ++i) std::printf(" %.17g", kd.q[i]);
    for (int i = 0; i < 3; ++i) std::printf(" %.17g", kd.qd[i]);
    for (int i = 0; i < 3; ++i) std::printf(" %.17g", kd.qdd[i]);
    for (int i = 0; i < 3; ++i) std::printf(" %.17g", tau[i]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) std::printf(" %.17g", M(r, c));
    for (int i = 0; i < 3; ++i) std::printf(" %.17g", h[i]);
    std::printf(" %.17g\n", dm::energy(P, m, kd));
  }
  return 0;
}
