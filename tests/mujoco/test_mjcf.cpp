// The generated MJCF: well formed, compiles, has the intended bodies and masses, and
// is assembled at its home pose.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <string>

#include "delta/model/dynamics.hpp"
#include "delta/model/params.hpp"
#include "delta/sim/mujoco/inverse.hpp"
#include "delta/sim/mujoco/mjcf.hpp"

namespace dm = delta::model;
namespace mj = delta::sim::mujoco;

namespace {

mj::ModelSpec spec_of(mj::BodyModel kind, int level, double payload) {
  mj::ModelSpec s;
  s.kind = kind;
  s.reduction = static_cast<dm::Reduction>(level);
  s.payload = payload;
  return s;
}

double total_mass(const mjModel* m) {
  double t = 0.0;
  for (int b = 1; b < m->nbody; ++b) t += m->body_mass[b];
  return t;
}

}  // namespace

TEST(Mjcf, WellFormedText) {
  const dm::Params P = dm::default_params();
  std::string xml, err;
  ASSERT_TRUE(mj::make_mjcf(P, spec_of(mj::BodyModel::PointMass, 0, 0.0), xml, err)) << err;
  EXPECT_EQ(xml.rfind("<mujoco model=", 0), 0u);
  EXPECT_NE(xml.find("</mujoco>"), std::string::npos);
  EXPECT_NE(xml.find("angle=\"radian\""), std::string::npos);  // joint refs are radians
  EXPECT_EQ(xml.find("nan"), std::string::npos);
  EXPECT_EQ(xml.find("inf"), std::string::npos);
}

TEST(Mjcf, UnreachableHomeIsRefused) {
  const dm::Params P = dm::default_params();
  mj::ModelSpec spec;
  spec.home = dm::Vec3(0.0, 0.0, -2.0);
  std::string xml, err;
  EXPECT_FALSE(mj::make_mjcf(P, spec, xml, err));
  EXPECT_NE(err.find("home pose"), std::string::npos) << err;
}

TEST(Mjcf, EveryModelCompilesAndIsAssembledAtHome) {
  const dm::Params P = dm::default_params();
  // kind, level, expected nv: platform 3 + cranks 3 + balls 3x3 (+ shaft midpoint 3);
  // rigid: + 6 rod balls x 3 + shaft ball 3 + two sliders.
  struct Case {
    mj::BodyModel kind;
    int level;
    int nv;
  };
  const Case cases[] = {{mj::BodyModel::PointMass, 0, 18}, {mj::BodyModel::PointMass, 1, 15},
                        {mj::BodyModel::PointMass, 2, 18}, {mj::BodyModel::PointMass, 3, 15},
                        {mj::BodyModel::Rigid, 0, 29}};
  for (const Case& c : cases) {
    SCOPED_TRACE("kind " + std::to_string(static_cast<int>(c.kind)) + " level " +
                 std::to_string(c.level));
    const mj::ModelSpec spec = spec_of(c.kind, c.level, 0.5);
    std::string err;
    auto ci = mj::ConstrainedInverse::create(P, spec, err);
    ASSERT_TRUE(ci) << err;
    mjModel* m = ci->model();
    mjData* d = ci->data();
    EXPECT_EQ(m->nv, c.nv);
    EXPECT_EQ(m->nu, 3);
    mj_resetData(m, d);  // qpos = qpos0: the model exactly as written
    mj_forward(m, d);
    EXPECT_GT(d->ne, 0);
    EXPECT_LT(ci->constraint_violation(), 1e-12);
    // qpos holds the physical coordinates: knee-out crank angles at home (errata:
    // 0.0640 rad at (0, 0, -0.7556)) and the platform position.
    dm::KinData kd;
    ASSERT_TRUE(dm::inverse_kinematics(P, spec.home, kd).ok());
    for (int i = 0; i < 3; ++i) {
      const int j = mj_name2id(m, mjOBJ_JOINT, mj::Names::crank_joint[i]);
      ASSERT_GE(j, 0);
      EXPECT_DOUBLE_EQ(d->qpos[m->jnt_qposadr[j]], kd.q[i]);
      EXPECT_NEAR(kd.q[i], 0.0640, 5e-5);
      const int s = mj_name2id(m, mjOBJ_JOINT, mj::Names::platform_slide[i]);
      EXPECT_DOUBLE_EQ(d->qpos[m->jnt_qposadr[s]], spec.home[i]);
    }
    // The rod tips coincide with the platform joints C_i (+- half the parallelogram
    // width along the drive axis for the rigid model's two rods).
    for (int b = 0; b < m->nbody; ++b) {
      const std::string name = mj_id2name(m, mjOBJ_BODY, b);
      if (name.rfind("rod", 0) != 0) continue;
      const int i = name[3] - '0';
      const double off = name.size() > 4 ? (name[5] == '0' ? -0.5 : 0.5) * spec.rigid.parallelogram_width : 0.0;
      const double* R = d->xmat + 9 * b;
      const double* x = d->xpos + 3 * b;
      const double lb = P.raw.geometry.l_b;
      const dm::Vec3 tip(x[0] + R[2] * lb, x[1] + R[5] * lb, x[2] + R[8] * lb);
      const dm::Vec3 u(P.cos_theta[i], P.sin_theta[i], 0.0), a(-P.sin_theta[i], P.cos_theta[i], 0.0);
      EXPECT_LT((tip - (spec.home + P.raw.geometry.r_b * u + off * a)).norm(), 1e-12) << name;
    }
  }
}

TEST(Mjcf, MassesAreTheEquivalentsOfTheModel) {
  const dm::Params P = dm::default_params();
  const dm::Inertia& in = P.raw.inertia;
  const double payload = 0.5;
  const dm::Vec3 home(0.0, 0.0, -0.7556);
  const dm::ShaftMasses sm = dm::shaft_masses(P, home);
  const double tiny = mj::kTinyMass;
  // Point mass, full: platform + 3 m_BC2 + m_T2, m_T1, cranks m_AB + m_BC2, rods m_BC1.
  // The upper m_T2 of the shaft's three-mass equivalent sits at the fixed base joint.
  const double pm_full = in.m_P + payload + 3.0 * P.m_BC2 + sm.m_T2 + sm.m_T1 +
                         3.0 * (in.m_AB + P.m_BC2) + 3.0 * P.m_BC1;
  const double pm_l3 = in.m_P + payload + 3.0 * P.m_BC2 + 3.0 * (in.m_AB + P.m_BC2) + 3.0 * tiny;
  // Rigid: every CAD mass once (two rods per parallelogram) plus the two tiny sliders.
  const double rigid = in.m_P + payload + 6.0 * in.m_BC + 3.0 * in.m_AB + in.m_T + 2.0 * tiny;
  struct Case {
    mj::BodyModel kind;
    int level;
    double mass;
  };
  for (const Case c : {Case{mj::BodyModel::PointMass, 0, pm_full}, Case{mj::BodyModel::PointMass, 3, pm_l3},
                       Case{mj::BodyModel::Rigid, 0, rigid}}) {
    std::string err;
    auto ci = mj::ConstrainedInverse::create(P, spec_of(c.kind, c.level, payload), err);
    ASSERT_TRUE(ci) << err;
    EXPECT_NEAR(total_mass(ci->model()), c.mass, 1e-12) << "kind " << static_cast<int>(c.kind);
  }
  EXPECT_NEAR(rigid - 2.0 * tiny - pm_full, sm.m_T2, 1e-12);  // mass conservation of the rod equivalents
}
