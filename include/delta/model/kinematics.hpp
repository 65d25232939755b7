#pragma once
// Kinematics of the delta robot: closed-form inverse and forward position, the
// Jacobian, joint velocities and accelerations. Free functions over (const Params&,
// KinData&): fixed-size, no heap, no exceptions, no I/O. Failures return a Status.
#include <Eigen/Core>
#include <cstdint>

#include "delta/model/params.hpp"

namespace delta::model {

using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat3 = Eigen::Matrix3d;

enum class Code : std::uint8_t {
  Ok = 0,
  NonFinite,    ///< an input was NaN or infinite
  Unreachable,  ///< the rod cannot reach the platform joint of `chain`
  Singular,     ///< chain `chain` at (or too near) a kinematic singularity
};

struct Status {
  Code code = Code::Ok;
  std::int8_t chain = -1;  ///< 0..2 for the chain concerned, -1 if none
  [[nodiscard]] bool ok() const { return code == Code::Ok; }
};

/// Short, static description of a status code (no allocation).
const char* describe(Code c);

/// Per-cycle kinematic workspace. Filled by inverse_kinematics(), extended by
/// differential_kinematics(); the dynamics reuse it.
struct KinData {
  Vec3 p{Vec3::Zero()};    ///< platform position the data belongs to [m]
  Vec3 q{Vec3::Zero()};    ///< crank angles [rad]
  Vec3 sq{Vec3::Zero()};   ///< sin q_i
  Vec3 cq{Vec3::Zero()};   ///< cos q_i
  Mat3 D{Mat3::Zero()};    ///< column i: d_i = C_i - B_i (rod vector, length l_b)
  Mat3 E{Mat3::Zero()};    ///< column i: e_i = dd_i/dq_i = l_a (sin q_i u_i + cos q_i z)
  Vec3 fq{Vec3::Zero()};   ///< df_i/dq_i = 2 d_i . e_i   (eq. 58)
  Mat3 J{Mat3::Zero()};    ///< qd = J pd, row i = -2 d_i^T / fq_i
  Vec3 pd{Vec3::Zero()};   ///< platform velocity used for qd
  Vec3 pdd{Vec3::Zero()};  ///< platform acceleration used for qdd
  Vec3 qd{Vec3::Zero()};   ///< eq. (15)
  Vec3 qdd{Vec3::Zero()};  ///< eq. (16)
};

/// Smallest |d_i . e_i| / (l_a l_b) accepted before a pose is called singular.
inline constexpr double kSingularTolerance = 1e-6;

/// Constraint residual f_i(p, q_i) of eq. (1) for chain i [m^2].
double constraint(const Params& P, const Vec3& p, double q_i, int i);

/// Closed-form inverse position kinematics, knee-out branch. Fills p, q, sq, cq, D,
/// E, fq and J of `kd`. On failure kd is unspecified and the status names the chain.
Status inverse_kinematics(const Params& P, const Vec3& p, KinData& kd);

/// Joint velocities (15) and accelerations (16) from platform velocity and
/// acceleration; requires kd from inverse_kinematics() at the same pose.
Status differential_kinematics(const Params& P, const Vec3& pd, const Vec3& pdd, KinData& kd);

/// The platform motion of a joint motion (q, qd, qdd of the cranks): forward kinematics of
/// q, then kd as inverse_kinematics() and differential_kinematics() leave it for the
/// platform velocity pd = J^-1 qd and the acceleration pdd for which eq. (16) gives qdd
/// (d_i . pdd = -(d_i . e_i) qdd_i - |dd_i/dt|^2 - qd_i^2 d_i . de_i/dq_i). kd.qd and kd.qdd
/// are recomputed from pd and pdd (equal to qd, qdd to rounding). For data measured in
/// joint space (identification).
Status joint_motion_kinematics(const Params& P, const Vec3& q, const Vec3& qd, const Vec3& qdd,
                               KinData& kd);

/// Closed-form forward position kinematics (intersection of three spheres, lower
/// solution: the platform hangs below the base).
Status forward_kinematics(const Params& P, const Vec3& q, Vec3& p);

/// 2-norm condition number of the Jacobian.
double condition_number(const Mat3& J);

/// Platform velocity from joint velocities: pd = J^{-1} qd (kd from inverse_kinematics).
Vec3 platform_velocity(const KinData& kd, const Vec3& qd);

}  // namespace delta::model
