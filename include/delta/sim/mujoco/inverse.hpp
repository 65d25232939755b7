#pragma once
// Exact drive torques of a MuJoCo delta model along a Cartesian trajectory.
//
// mj_inverse with equality constraints returns soft-constraint forces, not the drive
// torques of the rigid mechanism. Instead, per sample:
//   1. set qpos, qvel, qacc consistent with the platform motion (p, pd, pdd): crank
//      angles and their rates from the closed-form kinematics, rod and shaft
//      orientations, angular velocities and accelerations from the geometry;
//   2. mj_fwdPosition + mj_fwdVelocity (kinematics, mass matrix, constraint Jacobian,
//      actuator moments, bias forces);
//   3. f = M qacc + qfrc_bias - qfrc_passive must be produced by drive torques and
//      equality-constraint forces: solve [actuator_moment^T | efc_J^T] [tau; lambda] = f
//      by column-pivoting QR (least squares). lambda is not unique for the rigid model's
//      redundant parallelogram rods; tau is, and every exact solution carries it.
// The residual of that solve and the constraint violation efc_pos say whether the
// state was consistent; both are kept for the caller.
//
// For the point-mass model the pose-dependent shaft masses m_T2, m_T1 are written
// into body_mass before each solve (see mjcf.hpp).
//
// No heap allocation in solve(): MuJoCo works on its mjData, the linear algebra uses
// fixed-capacity Eigen matrices.
#include <Eigen/Core>
#include <memory>
#include <string>

#include "delta/model/kinematics.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/sim/mujoco/mjcf.hpp"

struct mjModel_;
struct mjData_;

namespace delta::sim::mujoco {

/// Why a solve failed.
enum class SolveCode : int {
  Ok = 0,
  Kinematics,  ///< the pose is not reachable or singular (model::Status in `kin`)
  NonFinite,   ///< MuJoCo produced a non-finite number
};

struct SolveStatus {
  SolveCode code = SolveCode::Ok;
  model::Status kin;  ///< for SolveCode::Kinematics
  [[nodiscard]] bool ok() const { return code == SolveCode::Ok; }
};

/// Upper bounds of the model sizes (dofs, equality rows) the solver is built for.
inline constexpr int kMaxDof = 40;
inline constexpr int kMaxUnknowns = 40;

class ConstrainedInverse {
 public:
  /// Generates the MJCF of `spec`, compiles it and prepares the workspace. Returns
  /// nullptr and a reason in `err` on failure. Not for the real-time path.
  static std::unique_ptr<ConstrainedInverse> create(const model::Params& P, const ModelSpec& spec,
                                                    std::string& err);
  /// Same from an MJCF text that make_mjcf() produced for (P, spec).
  static std::unique_ptr<ConstrainedInverse> from_xml(const model::Params& P, const ModelSpec& spec,
                                                      const std::string& xml, std::string& err);
  ~ConstrainedInverse();
  ConstrainedInverse(const ConstrainedInverse&) = delete;
  ConstrainedInverse& operator=(const ConstrainedInverse&) = delete;

  /// Drive torques tau_1..3 [N m] (crank side, positive turns the crank down) for the
  /// platform state of `s` (p, pd, pdd; phi is ignored).
  SolveStatus solve(const model::CartesianSample& s, model::Vec3& tau);

  /// Only step 1 (+ mj_fwdPosition/mj_fwdVelocity): sets the MuJoCo state for `s`.
  SolveStatus set_state(const model::CartesianSample& s);

  /// |A x - f|_2 / max(1, |f|_2) of the last solve (0 for a consistent state).
  double relative_residual() const { return residual_; }
  /// Largest |efc_pos| of the equality rows after the last set_state [m].
  double constraint_violation() const;
  /// Largest |efc_J qvel| of the equality rows after the last set_state [m/s].
  double constraint_velocity() const;

  const mjModel_* model() const { return m_; }
  mjModel_* model() { return m_; }
  mjData_* data() { return d_; }
  const ModelSpec& spec() const { return spec_; }

 private:
  ConstrainedInverse() = default;
  bool init(std::string& err);

  model::Params P_;
  ModelSpec spec_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;

  // Addresses in qpos / qvel, resolved once.
  int platform_body_ = -1, shaft_body_ = -1;
  int plat_qpos_[3]{}, plat_dof_[3]{};
  int crank_qpos_[3]{}, crank_dof_[3]{};
  int crank_body_[3]{};
  int nrod_ = 1;
  int rod_qpos_[3][2]{}, rod_dof_[3][2]{}, rod_body_[3][2]{};
  int mid_qpos_[3]{}, mid_dof_[3]{};           // point-mass shaft midpoint slides
  int sball_qpos_ = -1, sball_dof_ = -1;       // rigid shaft
  int scom_qpos_ = -1, scom_dof_ = -1, stip_qpos_ = -1, stip_dof_ = -1;
  double rod_offset_[2]{0.0, 0.0};             // along the drive axis [m]

  using MatA = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxDof,
                             kMaxUnknowns>;
  using VecF = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxDof, 1>;
  using VecX = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxUnknowns, 1>;
  struct Workspace;
  std::unique_ptr<Workspace> ws_;
  double residual_ = 0.0;
};

}  // namespace delta::sim::mujoco
