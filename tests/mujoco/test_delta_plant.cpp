// The coupled delta plant (rigid MuJoCo model in forward simulation + fourth axis):
// assembly, static hold with the model's gravity torques, open-loop tracking with the
// rigid model's exact inverse-dynamics torques, energy and power balance, the fourth
// axis against its closed form, determinism and no allocation in step().
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "delta/canopen/cia301.hpp"
#include "delta/canopen/cia402.hpp"
#include "delta/io/loopback.hpp"

#include "delta/model/dynamics.hpp"
#include "delta/model/kinematics.hpp"
#include "delta/model/params.hpp"
#include "delta/model/trajectory.hpp"
#include "delta/rt/alloc_guard.hpp"
#include "delta/sim/drives/drive_set.hpp"
#include "delta/sim/mujoco/delta_plant.hpp"
#include "delta/sim/mujoco/inverse.hpp"

namespace dm = delta::model;
namespace mj = delta::sim::mujoco;

namespace {

constexpr double kDt = 1.0 / 8000.0;  // the simulated drives' default substep [s]

std::unique_ptr<mj::DeltaPlant> make_plant(const mj::DeltaPlantOptions& o,
                                           const dm::Params& P = dm::default_params()) {
  std::string err;
  auto pl = mj::DeltaPlant::create(P, o, err);
  EXPECT_TRUE(pl) << err;
  return pl;
}

/// Static crank torques of the controller's model (full level): at rest the point-mass
/// equivalents hold the same gravity loads as the rigid bodies (mass and first moment
/// kept), so this is a closed form independent of MuJoCo.
dm::Vec3 static_torques(const dm::Params& P, double payload, const dm::Vec3& p) {
  dm::KinData kd;
  EXPECT_TRUE(dm::inverse_kinematics(P, p, kd).ok());
  EXPECT_TRUE(dm::differential_kinematics(P, dm::Vec3::Zero(), dm::Vec3::Zero(), kd).ok());
  dm::Vec4 tau;
  EXPECT_TRUE(dm::inverse_dynamics(P, dm::mass_model(P, dm::Reduction::Full, payload, p), kd, 0.0, 0.0, tau).ok());
  return tau.head<3>();
}

std::unique_ptr<mj::ConstrainedInverse> rigid_inverse(const dm::Params& P, double payload) {
  mj::ModelSpec spec;
  spec.kind = mj::BodyModel::Rigid;
  spec.payload = payload;
  std::string err;
  auto ci = mj::ConstrainedInverse::create(P, spec, err);
  EXPECT_TRUE(ci) << err;
  return ci;
}

struct Tracking {
  double max_err = 0.0;    ///< largest |p_plant - p_traj| [m]
  double end_err = 0.0;    ///< at the end [m]
  double max_q_err = 0.0;  ///< largest |q_plant - q_traj| [rad]
  double drift = 0.0;      ///< plant's constraint drift [m]
};

/// Open loop: the plant starts on the test trajectory at t0 and gets, for each substep,
/// the rigid model's exact torques at the substep's midpoint (held over it).
Tracking open_loop(mj::DeltaPlant& plant, mj::ConstrainedInverse& inv, double t0, double duration,
                   double dt) {
  const dm::Params P = dm::default_params();
  EXPECT_TRUE(plant.set_state(dm::test_trajectory(t0)).ok());
  Tracking r;
  const auto n = static_cast<int>(std::lround(duration / dt));
  for (int k = 0; k < n; ++k) {
    dm::Vec3 tau3;
    EXPECT_TRUE(inv.solve(dm::test_trajectory(t0 + (k + 0.5) * dt), tau3).ok());
    const double tau[4] = {tau3[0], tau3[1], tau3[2], 0.0};
    plant.step(dt, tau);
    const dm::CartesianSample s = dm::test_trajectory(t0 + (k + 1) * dt);
    const double e = (plant.platform_position() - s.p).norm();
    r.max_err = std::fmax(r.max_err, e);
    r.end_err = e;
    dm::KinData kd;
    EXPECT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
    for (std::size_t i = 0; i < 3; ++i)
      r.max_q_err = std::fmax(r.max_q_err, std::fabs(plant.joint(i).q - kd.q[static_cast<int>(i)]));
  }
  r.drift = plant.constraint_drift();
  EXPECT_EQ(plant.status(), mj::PlantStatus::Ok);
  return r;
}

}  // namespace

TEST(DeltaPlant, StartsAssembledAtTheInitialPose) {
  const dm::Params P = dm::default_params();
  for (const dm::Vec3& p0 : {dm::Vec3(0.0, 0.0, -0.7556), dm::Vec3(0.12, -0.08, -0.85)}) {
    mj::DeltaPlantOptions o;
    o.initial_pose = p0;
    o.initial_phi = 0.3;
    auto pl = make_plant(o);
    ASSERT_TRUE(pl);
    EXPECT_EQ(pl->axes(), 4u);
    dm::KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, p0, kd).ok());
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(pl->joint(i).q, kd.q[static_cast<int>(i)], 1e-12);
      EXPECT_EQ(pl->joint(i).qd, 0.0);
    }
    EXPECT_EQ(pl->joint(3).q, 0.3);
    EXPECT_LT((pl->platform_position() - p0).norm(), 1e-15);
    EXPECT_LT(pl->constraint_violation(), 1e-12);
  }
}

TEST(DeltaPlant, RefusesBadOptions) {
  std::string err;
  mj::DeltaPlantOptions o;
  o.initial_pose = dm::Vec3(0.0, 0.0, -3.0);
  EXPECT_FALSE(mj::DeltaPlant::create(dm::default_params(), o, err));
  EXPECT_NE(err.find("initial pose"), std::string::npos) << err;
  o = {};
  o.payload = -0.1;
  EXPECT_FALSE(mj::DeltaPlant::create(dm::default_params(), o, err));
  o = {};
  o.substeps = 0;
  EXPECT_FALSE(mj::DeltaPlant::create(dm::default_params(), o, err));
}

// The model's gravity torques hold the platform (with the plant's true payload); without
// them the robot falls, so the check can fail.
TEST(DeltaPlant, StaticHoldWithTheModelsGravityTorques) {
  const dm::Params P = dm::default_params();
  for (const double payload : {0.0, 0.5}) {
    const dm::Vec3 p0(0.10, -0.05, -0.80);
    mj::DeltaPlantOptions o;
    o.initial_pose = p0;
    o.payload = payload;
    auto pl = make_plant(o);
    ASSERT_TRUE(pl);
    const dm::Vec3 g = static_torques(P, payload, p0);
    const double tau[4] = {g[0], g[1], g[2], 0.0};
    double worst = 0.0;
    for (int k = 0; k < 4000; ++k) {  // 0.5 s
      pl->step(kDt, tau);
      worst = std::fmax(worst, (pl->platform_position() - p0).norm());
    }
    RecordProperty("hold_drift_m_payload_" + std::to_string(payload), std::to_string(worst));
    EXPECT_LT(worst, 1e-6) << "payload " << payload;
    EXPECT_LT(pl->constraint_drift(), 1e-7);

    // The wrong payload (the controller's belief differs from the truth) does not hold.
    auto wrong = make_plant(o);
    const dm::Vec3 gw = static_torques(P, payload + 0.2, p0);
    const double tw[4] = {gw[0], gw[1], gw[2], 0.0};
    for (int k = 0; k < 800; ++k) wrong->step(kDt, tw);
    EXPECT_GT((wrong->platform_position() - p0).norm(), 1e-3);
  }
  mj::DeltaPlantOptions o;
  auto falls = make_plant(o);
  const double zero[4] = {0, 0, 0, 0};
  for (int k = 0; k < 800; ++k) falls->step(kDt, zero);
  EXPECT_LT(falls->platform_position().z(), o.initial_pose.z() - 0.01);
}

// Holding brakes: with every crank braked and no torque the robot stays where it is
// (0.5 s, 0.5 kg); one crank released and the other two braked, the free crank falls
// (one degree of freedom left); the fourth axis braked keeps its angle under a torque.
TEST(DeltaPlant, BrakedCranksHoldTheRobotWithoutTorque) {
  mj::DeltaPlantOptions o;
  o.initial_pose = dm::Vec3(0.10, -0.05, -0.80);
  o.payload = 0.5;
  auto pl = make_plant(o);
  ASSERT_TRUE(pl);
  for (std::size_t a = 0; a < 3; ++a) EXPECT_TRUE(pl->set_brake(a, true));  // the cranks by friction
  EXPECT_FALSE(pl->set_brake(4, true));
  const double q0[3] = {pl->joint(0).q, pl->joint(1).q, pl->joint(2).q};
  const double tau[4] = {0.0, 0.0, 0.0, 0.0};
  double worst = 0.0;
  for (int k = 0; k < 4000; ++k) {  // 0.5 s
    pl->step(kDt, tau);
    for (std::size_t a = 0; a < 3; ++a) worst = std::fmax(worst, std::fabs(pl->joint(a).q - q0[a]));
  }
  RecordProperty("braked_drift_rad", std::to_string(worst));
  std::printf("braked: largest crank drift in 0.5 s %.3e rad\n", worst);
  EXPECT_LT(worst, 1e-6);
  EXPECT_LT(pl->constraint_drift(), 1e-6);
  // all four braked: nothing moves, the fourth axis under a torque neither
  EXPECT_TRUE(pl->set_brake(3, true));
  const double q1 = pl->joint(0).q;
  const double t4[4] = {1.0, -1.0, 2.0, 0.3};
  for (int k = 0; k < 800; ++k) pl->step(kDt, t4);
  EXPECT_EQ(pl->joint(0).q, q1);
  EXPECT_EQ(pl->joint(3).q, 0.0);
  EXPECT_EQ(pl->joint(3).qd, 0.0);
  EXPECT_TRUE(pl->set_brake(3, false));
  // crank 1 released: it (and the platform) moves
  pl->set_brake(0, false);
  for (int k = 0; k < 800; ++k) pl->step(kDt, tau);
  EXPECT_GT(std::fabs(pl->joint(0).q - q0[0]), 1e-3);
  EXPECT_LT(std::fabs(pl->joint(1).q - q0[1]), 1e-5);
  EXPECT_LT(std::fabs(pl->joint(2).q - q0[2]), 1e-5);
}

// Open loop along the test trajectory (starting at 7.85 m/s): the exact torques of the
// rigid model make the plant follow for 0.3 s to a few micrometres; the same torques
// for a different payload than the plant's true one do not.
TEST(DeltaPlant, FollowsTheTrajectoryWithTheRigidInverseDynamicsTorques) {
  const dm::Params P = dm::default_params();
  for (const double payload : {0.0, 0.5}) {
    mj::DeltaPlantOptions o;
    o.payload = payload;
    o.initial_pose = dm::test_trajectory(0.0).p;
    auto pl = make_plant(o);
    auto inv = rigid_inverse(P, payload);
    ASSERT_TRUE(pl && inv);
    const Tracking r = open_loop(*pl, *inv, 0.0, 0.3, kDt);
    RecordProperty("open_loop_max_err_m_payload_" + std::to_string(payload), std::to_string(r.max_err));
    RecordProperty("open_loop_drift_m_payload_" + std::to_string(payload), std::to_string(r.drift));
    std::printf("open loop 0.3 s, payload %.1f kg: max |e_p| %.3g m, end %.3g m, max |e_q| %.3g rad, drift %.3g m\n",
                payload, r.max_err, r.end_err, r.max_q_err, r.drift);
    EXPECT_LT(r.max_err, 2e-5);
    EXPECT_LT(r.max_q_err, 5e-5);
    EXPECT_LT(r.drift, 1e-5);
  }
  // Later in the trajectory (x at 2.5 Hz, y at 2.6 Hz, z at 5 Hz, accelerations near
  // their peak): the same accuracy.
  {
    mj::DeltaPlantOptions o;
    o.initial_pose = dm::test_trajectory(5.0).p;
    auto pl = make_plant(o);
    auto inv = rigid_inverse(P, 0.0);
    const Tracking r = open_loop(*pl, *inv, 5.0, 0.3, kDt);
    std::printf("open loop 0.3 s from t = 5 s: max |e_p| %.3g m, max |e_q| %.3g rad, drift %.3g m\n", r.max_err,
                r.max_q_err, r.drift);
    EXPECT_LT(r.max_err, 2e-5);
    EXPECT_LT(r.drift, 1e-5);
  }
  // Torques for 0.5 kg on a robot without payload: the error is orders of magnitude larger.
  mj::DeltaPlantOptions o;
  o.initial_pose = dm::test_trajectory(0.0).p;
  auto pl = make_plant(o);
  auto inv = rigid_inverse(P, 0.5);
  const Tracking r = open_loop(*pl, *inv, 0.0, 0.3, kDt);
  EXPECT_GT(r.max_err, 1e-3);
}

// Friction acts in the plant with the model's law: open loop with the model's torques
// (model.shaft: rigid, the plant's own structure) including friction tau_f = b qd + c
// tanh(qd / v_s) on every axis, the plant follows as without friction; the same torques
// without the friction term do not. A payload picked up half way (set_payload) is
// followed once the torques carry it.
TEST(DeltaPlant, FrictionAndPayloadChangeAsTheModelHasThem) {
  dm::RawParams raw;
  raw.shaft = dm::ShaftModel::Rigid;
  raw.friction.viscous = {0.3, 0.2, 0.4, 0.002};
  raw.friction.coulomb = {1.0, 1.5, 0.8, 0.02};
  dm::Params P;
  dm::ParamError e;
  ASSERT_TRUE(dm::make_params(raw, P, e)) << e.reason;
  mj::DeltaPlantOptions o;
  o.initial_pose = dm::test_trajectory(0.0).p;
  o.viscous = raw.friction.viscous;
  o.coulomb = raw.friction.coulomb;
  o.smoothing = raw.friction.smoothing;
  auto run = [&](bool with_friction) {
    auto pl = make_plant(o, P);
    EXPECT_TRUE(pl);
    dm::CartesianSample s0 = dm::test_trajectory(0.0);
    s0.phid = 11.0;  // the fourth axis below at t = 0
    EXPECT_TRUE(pl->set_state(s0).ok());
    double worst = 0.0, worst_phi = 0.0;
    const int n = static_cast<int>(std::lround(0.3 / kDt));
    for (int k = 0; k < n; ++k) {
      const double tm = (k + 0.5) * kDt;
      const double payload = tm < 0.15 ? 0.0 : 0.5;
      if (k == static_cast<int>(std::lround(0.15 / kDt))) {
        EXPECT_TRUE(pl->set_payload(0.5));
      }
      dm::CartesianSample s = dm::test_trajectory(tm);
      s.phi = 3.0 * tm + 0.2 * std::sin(40.0 * tm);  // the fourth axis reverses (Coulomb switches)
      s.phid = 3.0 + 8.0 * std::cos(40.0 * tm);
      s.phidd = -320.0 * std::sin(40.0 * tm);
      dm::KinData kd;
      EXPECT_TRUE(dm::inverse_kinematics(P, s.p, kd).ok());
      EXPECT_TRUE(dm::differential_kinematics(P, s.pd, s.pdd, kd).ok());
      dm::Params Q = P;
      if (!with_friction) Q.raw.friction = dm::Friction{};
      dm::Vec4 tau;
      EXPECT_TRUE(dm::inverse_dynamics(Q, dm::mass_model(Q, dm::Reduction::Full, payload, s.p), kd, s.phid, s.phidd, tau).ok());
      const double t4[4] = {tau[0], tau[1], tau[2], tau[3]};
      pl->step(kDt, t4);
      const double t1 = (k + 1) * kDt;
      worst = std::fmax(worst, (pl->platform_position() - dm::test_trajectory(t1).p).norm());
      worst_phi = std::fmax(worst_phi, std::fabs(pl->joint(3).q - (3.0 * t1 + 0.2 * std::sin(40.0 * t1))));
    }
    EXPECT_EQ(pl->payload(), 0.5);
    return std::array<double, 2>{worst, worst_phi};
  };
  const auto with = run(true);
  const auto without = run(false);
  std::printf("open loop 0.3 s with friction, pick at 0.15 s: max |e_p| %.3g m, |e_phi| %.3g rad (friction left "
              "out of the torques: %.3g m, %.3g rad)\n", with[0], with[1], without[0], without[1]);
  EXPECT_LT(with[0], 3e-5);
  EXPECT_LT(with[1], 1e-4);
  EXPECT_GT(without[0], 30.0 * with[0]);
  EXPECT_GT(without[1], 30.0 * with[1]);
  auto pl = make_plant(o, P);
  EXPECT_FALSE(pl->set_payload(-1.0));
  EXPECT_FALSE(pl->set_payload(NAN));
  EXPECT_EQ(pl->payload(), 0.0);
  mj::DeltaPlantOptions bad = o;
  bad.coulomb[2] = -0.1;
  std::string err;
  EXPECT_FALSE(mj::DeltaPlant::create(P, bad, err));
  EXPECT_NE(err.find("Coulomb"), std::string::npos);
}

// Halving the substep shrinks the open-loop error (a convergent integration, not a
// coincidence of one step size); `substeps` gives the same finer step inside one call.
TEST(DeltaPlant, OpenLoopErrorShrinksWithTheStep) {
  const dm::Params P = dm::default_params();
  auto inv = rigid_inverse(P, 0.0);
  mj::DeltaPlantOptions o;
  o.initial_pose = dm::test_trajectory(0.0).p;
  auto coarse = make_plant(o);
  const Tracking rc = open_loop(*coarse, *inv, 0.0, 0.1, 1.0 / 2000.0);
  auto fine = make_plant(o);
  const Tracking rf = open_loop(*fine, *inv, 0.0, 0.1, 1.0 / 8000.0);
  std::printf("open loop 0.1 s: max |e_p| %.3g m at 2 kHz, %.3g m at 8 kHz\n", rc.max_err, rf.max_err);
  EXPECT_LT(rf.max_err, 0.5 * rc.max_err);
}

// No torque, no friction: the total energy stays constant while the robot falls for
// 0.12 s (before it reaches the edge of the workspace, where the stretched rods meet
// like an impact). The stiff soft constraints dissipate a little; bounded here.
TEST(DeltaPlant, EnergyIsConservedWithoutTorque) {
  mj::DeltaPlantOptions o;
  o.initial_pose = dm::Vec3(0.15, 0.05, -0.70);
  auto pl = make_plant(o);
  ASSERT_TRUE(pl);
  const double E0 = pl->energy();
  const double zero[4] = {0, 0, 0, 0};
  double dE = 0.0;
  const dm::Vec3 p0 = pl->platform_position();
  for (int k = 0; k < 960; ++k) {
    pl->step(kDt, zero);
    if (k % 40 == 39) dE = std::fmax(dE, std::fabs(pl->energy() - E0));
  }
  const double fall = (pl->platform_position() - p0).norm();
  std::printf("energy without torque over 0.12 s: |dE| <= %.3g J (E0 = %.6g J, moved %.3g m at %.3g m/s)\n",
              dE, E0, fall, pl->platform_velocity().norm());
  RecordProperty("energy_drift_J", std::to_string(dE));
  EXPECT_GT(fall, 0.03);  // it really moved
  EXPECT_LT(E0, -1.0);     // and the energy is really evaluated (potential < 0 below the base)
  EXPECT_LT(dE, 1e-5);
  EXPECT_LT(pl->constraint_drift(), 1e-6);
}

// With torques (gravity compensation plus a few N m of wobble, inside the workspace):
// E(T) - E(0) equals the work of the axis torques, sum tau_i qd_i dt (trapezoidal over
// the substeps), fourth axis included.
TEST(DeltaPlant, PowerBalance) {
  const dm::Params P = dm::default_params();
  mj::DeltaPlantOptions o;
  o.initial_pose = dm::Vec3(-0.05, 0.1, -0.78);
  o.payload = 0.3;
  o.crank_armature = {2e-3, 3e-3, 4e-3};
  auto pl = make_plant(o);
  ASSERT_TRUE(pl);
  const dm::Vec3 g = static_torques(P, o.payload, o.initial_pose);
  const double E0 = pl->energy();
  double work = 0.0, travel = 0.0;
  for (int k = 0; k < 2400; ++k) {
    const double t = k * kDt;
    const double tau[4] = {g[0] + 3.0 * std::sin(20.0 * t), g[1] - 2.0 * std::cos(15.0 * t),
                           g[2] + 1.5, 0.02};
    double before = 0.0, after = 0.0;
    for (std::size_t i = 0; i < 4; ++i) before += tau[i] * pl->joint(i).qd;
    pl->step(kDt, tau);
    for (std::size_t i = 0; i < 4; ++i) after += tau[i] * pl->joint(i).qd;
    work += 0.5 * (before + after) * kDt;
    travel = std::fmax(travel, (pl->platform_position() - o.initial_pose).norm());
  }
  const double dE = pl->energy() - E0;
  std::printf("power balance over 0.3 s: dE %.9g J, work %.9g J, travel %.3g m\n", dE, work, travel);
  EXPECT_GT(travel, 0.02);
  EXPECT_LT(travel, 0.3);
  EXPECT_GT(std::fabs(work), 0.1);
  EXPECT_NEAR(dE, work, 1e-4 * std::fabs(work));
}

// The motor inertia is armature: a larger one slows the same torque's response.
TEST(DeltaPlant, ArmatureSlowsTheCranks) {
  mj::DeltaPlantOptions o;
  auto light = make_plant(o);
  o.crank_armature = {0.05, 0.05, 0.05};
  auto heavy = make_plant(o);
  const dm::Vec3 g = static_torques(dm::default_params(), 0.0, o.initial_pose);
  const double tau[4] = {g[0] + 5.0, g[1] + 5.0, g[2] + 5.0, 0.0};
  for (int k = 0; k < 400; ++k) {
    light->step(kDt, tau);
    heavy->step(kDt, tau);
  }
  EXPECT_GT(light->joint(0).qd, 1.5 * heavy->joint(0).qd);
  EXPECT_GT(heavy->joint(0).qd, 0.0);
}

// Fourth axis: phi = phi0 + phid0 t + tau / J t^2 / 2 with J = Theta_Tphi + payload
// inertia + armature; with viscous friction the closed form of the linear ODE.
TEST(DeltaPlant, FourthAxisIsARigidInertia) {
  const dm::Params P = dm::default_params();
  mj::DeltaPlantOptions o;
  o.payload_inertia_phi = 3e-4;
  o.phi_armature = 1e-4;
  o.initial_phi = 0.5;
  auto pl = make_plant(o);
  ASSERT_TRUE(pl);
  const double J = P.raw.inertia.Theta_Tphi + 3e-4 + 1e-4;
  EXPECT_DOUBLE_EQ(pl->phi_inertia(), J);
  const dm::Vec3 g = static_torques(P, 0.0, o.initial_pose);
  const double tau[4] = {g[0], g[1], g[2], 0.01};
  const int n = 1600;
  for (int k = 0; k < n; ++k) pl->step(kDt, tau);
  const double T = n * kDt;
  EXPECT_NEAR(pl->joint(3).q, 0.5 + 0.5 * 0.01 / J * T * T, 1e-12);
  EXPECT_NEAR(pl->joint(3).qd, 0.01 / J * T, 1e-10);

  o.viscous = {0.0, 0.0, 0.0, 0.002};
  auto damped = make_plant(o);
  for (int k = 0; k < n; ++k) damped->step(kDt, tau);
  const double a = 0.002 / J, vinf = 0.01 / 0.002;
  EXPECT_NEAR(damped->joint(3).qd, vinf * (1.0 - std::exp(-a * T)), 1e-10);
}

TEST(DeltaPlant, NonFiniteTorqueIsReportedAndNotApplied) {
  mj::DeltaPlantOptions o;
  auto pl = make_plant(o);
  auto ref = make_plant(o);
  const double bad[4] = {std::nan(""), 0.0, 0.0, 0.0};
  const double zero[4] = {0, 0, 0, 0};
  for (int k = 0; k < 10; ++k) {
    pl->step(kDt, bad);
    ref->step(kDt, zero);
  }
  EXPECT_EQ(pl->status(), mj::PlantStatus::NonFiniteTorque);
  EXPECT_EQ(pl->joint(0).q, ref->joint(0).q);
  EXPECT_TRUE(std::isfinite(pl->joint(0).q));
}

// Same inputs, same states, bit for bit (what lock-step relies on).
TEST(DeltaPlant, IsDeterministic) {
  mj::DeltaPlantOptions o;
  o.substeps = 2;
  auto a = make_plant(o);
  auto b = make_plant(o);
  for (int k = 0; k < 500; ++k) {
    const double tau[4] = {3.0 * std::sin(0.01 * k), 2.0, -1.0, 0.001};
    a->step(kDt, tau);
    b->step(kDt, tau);
  }
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(a->joint(i).q, b->joint(i).q);
    EXPECT_EQ(a->joint(i).qd, b->joint(i).qd);
  }
}

TEST(DeltaPlant, StepDoesNotTouchTheHeap) {
  ASSERT_TRUE(delta::rt::alloc_hooks_installed());
  mj::DeltaPlantOptions o;
  o.substeps = 2;
  auto pl = make_plant(o);
  ASSERT_TRUE(pl);
  const double tau[4] = {1.0, 2.0, 3.0, 0.01};
  pl->step(kDt, tau);
  delta::rt::NoAllocScope scope;
  for (int k = 0; k < 200; ++k) pl->step(kDt, tau);
  for (std::size_t i = 0; i < 4; ++i) (void)pl->joint(i);
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_EQ(scope.frees(), 0u);
}

// ---- behind the simulated drives (lock-step on the loopback bus) ---------------------

namespace {

namespace co = delta::canopen;
namespace c4 = delta::canopen::cia402;
namespace sd = delta::sim::drives;

constexpr double kGear = 10.0, kCpr = 131072.0, kRatedNm = 3.2;
constexpr double kCountsPerRad = kGear * kCpr / (2.0 * M_PI);

struct DriveRun {
  std::vector<co::CanFrame> tpdos;  ///< everything the drives sent after enabling
  dm::Vec3 p_end{dm::Vec3::Zero()};
  double worst = 0.0;               ///< largest platform excursion from the start [m]
  double drift = 0.0;
};

/// Four CSP drives on the delta plant, their position loops holding the initial crank
/// angles with the model's gravity torques as torque offsets, SYNC after SYNC.
DriveRun hold_with_drives(const dm::Vec3& p0, double payload, int syncs) {
  const dm::Params P = dm::default_params();
  mj::DeltaPlantOptions o;
  o.initial_pose = p0;
  o.payload = payload;
  std::string err;
  auto plant = mj::DeltaPlant::create(P, o, err);
  EXPECT_TRUE(plant) << err;
  std::vector<sd::DriveParams> params(4);
  for (std::size_t i = 0; i < 4; ++i) {
    params[i].node_id = static_cast<std::uint8_t>(i + 1);
    params[i].kv_velocity = 1000.0 * (i < 3 ? 0.05 : plant->phi_inertia()) / (kGear * kGear);
  }
  delta::io::LoopbackBus bus(2, 4096);
  sd::DriveSet set(bus.port(1), *plant, params.data(), params.size(), sd::Advance::LockStep);
  std::int64_t now = 1'000'000'000;
  set.start(now);
  auto& m = bus.port(0);
  co::CanFrame buf[64];
  const auto drain = [&](std::vector<co::CanFrame>* keep) {
    std::size_t n;
    while ((n = m.receive(buf, 64)) > 0)
      if (keep != nullptr) keep->insert(keep->end(), buf, buf + n);
  };
  const auto sdo = [&](std::uint8_t node, std::uint16_t idx, std::uint8_t sub, std::uint32_t v, std::uint8_t size) {
    m.send(co::make_sdo_download(node, idx, sub, v, size));
    set.poll(now);
    drain(nullptr);
  };
  for (std::uint8_t node = 1; node <= 4; ++node) {
    const auto map = [&](bool rx, std::uint16_t n, std::initializer_list<std::uint32_t> entries) {
      const auto comm = static_cast<std::uint16_t>((rx ? 0x1400 : 0x1800) + n);
      const auto mp = static_cast<std::uint16_t>((rx ? 0x1600 : 0x1A00) + n);
      const std::uint32_t cob = (rx ? co::kRpdoBase[n] : co::kTpdoBase[n]) + node;
      sdo(node, comm, 1, cob | 0x80000000u, 4);
      sdo(node, comm, 2, 1, 1);
      sdo(node, mp, 0, 0, 1);
      std::uint8_t k = 1;
      for (auto e : entries) sdo(node, mp, k++, e, 4);
      sdo(node, mp, 0, static_cast<std::uint32_t>(entries.size()), 1);
      sdo(node, comm, 1, cob | (rx ? 0u : 0x40000000u), 4);
    };
    map(true, 0, {0x60400010, 0x607A0020});
    map(true, 1, {0x60B10020, 0x60B20010, 0x60710010});
    map(false, 0, {0x60410010, 0x60640020});
    map(false, 1, {0x606C0020, 0x60770010});
    sdo(node, c4::kModesOfOperation, 0, 8, 1);
  }
  m.send(co::make_nmt(co::NmtCommand::Start, 0));
  set.poll(now);
  drain(nullptr);
  const dm::Vec3 g = static_torques(P, payload, p0);
  DriveRun r;
  for (int j = 0; j < syncs; ++j) {
    const std::uint16_t cw = j == 0 ? c4::kCwShutdown : j == 1 ? c4::kCwSwitchOn : c4::kCwEnableOperation;
    for (std::uint8_t node = 1; node <= 4; ++node) {
      const double q0 = node <= 3 ? 0.0 : o.initial_phi;
      dm::KinData kd;
      EXPECT_TRUE(dm::inverse_kinematics(P, p0, kd).ok());
      const double q = node <= 3 ? kd.q[node - 1] : q0;
      const double tff = node <= 3 ? g[node - 1] : 0.0;
      co::CanFrame f1;
      f1.id = co::kRpdoBase[0] + node;
      f1.len = 6;
      co::put_u16(&f1.data[0], cw);
      co::put_i32(&f1.data[2], static_cast<std::int32_t>(std::llround(q * kCountsPerRad)));
      co::CanFrame f2;
      f2.id = co::kRpdoBase[1] + node;
      f2.len = 8;
      co::put_i32(&f2.data[0], 0);
      co::put_i16(&f2.data[4], static_cast<std::int16_t>(std::llround(tff / kGear / kRatedNm * 1000.0)));
      co::put_i16(&f2.data[6], 0);
      m.send(f1);
      m.send(f2);
    }
    now += 2'000'000;
    m.send(co::make_sync());
    set.poll(now);
    drain(&r.tpdos);
    r.worst = std::fmax(r.worst, (plant->platform_position() - p0).norm());
  }
  EXPECT_EQ(set.cycles(), static_cast<std::uint64_t>(syncs));
  EXPECT_EQ(plant->status(), mj::PlantStatus::Ok);
  r.p_end = plant->platform_position();
  r.drift = plant->constraint_drift();
  return r;
}

}  // namespace

// The drives' position loops plus the model's gravity feedforward hold the robot (the
// first two SYNCs the drives are still switching on and the robot sags under gravity);
// two runs are bit-identical, TPDO for TPDO and in the final state.
TEST(DeltaPlantDrives, LockStepHoldIsDeterministic) {
  const dm::Vec3 p0(0.08, 0.05, -0.82);
  const DriveRun a = hold_with_drives(p0, 0.5, 150);
  const DriveRun b = hold_with_drives(p0, 0.5, 150);
  std::printf("drives holding the delta plant, 0.3 s: largest excursion %.3g m, end %.3g m, drift %.3g m\n",
              a.worst, (a.p_end - p0).norm(), a.drift);
  ASSERT_GE(a.tpdos.size(), 150u * 8u);  // two TPDOs per drive and SYNC
  ASSERT_EQ(a.tpdos.size(), b.tpdos.size());
  bool same = true;
  for (std::size_t i = 0; i < a.tpdos.size(); ++i)
    same = same && a.tpdos[i].id == b.tpdos[i].id && a.tpdos[i].len == b.tpdos[i].len &&
           std::memcmp(a.tpdos[i].data.data(), b.tpdos[i].data.data(), a.tpdos[i].len) == 0;
  EXPECT_TRUE(same);
  EXPECT_EQ(std::memcmp(a.p_end.data(), b.p_end.data(), sizeof(double) * 3), 0);
  EXPECT_LT((a.p_end - p0).norm(), 1e-4);
  EXPECT_LT(a.worst, 1e-3);
  // the statusword of the last SYNC says operation enabled on every drive
  int enabled = 0;
  for (std::size_t i = a.tpdos.size() - 8; i < a.tpdos.size(); ++i)
    if (a.tpdos[i].id >= 0x181 && a.tpdos[i].id <= 0x184 &&
        (co::get_u16(&a.tpdos[i].data[0]) & 0x6F) == 0x27)
      ++enabled;
  EXPECT_EQ(enabled, 4);
}
