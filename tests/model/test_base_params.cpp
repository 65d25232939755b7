// The base parameters (base_params.hpp): their number per level, the regrouping of
// Theta_BC with its coefficients from the geometry, and Y theta = Y_base theta_base.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "delta/model/base_params.hpp"

namespace dm = delta::model;
using dm::Reduction;
using dm::Vec3;

namespace {

bool contains(const std::vector<int>& v, int k) { return std::find(v.begin(), v.end(), k) != v.end(); }

dm::Params robot(dm::ShaftModel shaft) {
  dm::RawParams raw;
  raw.friction.viscous = {0.3, 0.3, 0.3, 0.002};
  raw.friction.coulomb = {1.0, 1.0, 1.0, 0.02};
  raw.shaft = shaft;
  dm::Params P;
  dm::ParamError e;
  EXPECT_TRUE(dm::make_params(raw, P, e)) << e.reason;
  return P;
}

int base_index(const dm::BaseParameters& b, int k) {
  for (int i = 0; i < b.count; ++i)
    if (b.kept[static_cast<std::size_t>(i)] == k) return i;
  return -1;
}

}  // namespace

TEST(ModelBaseParams, CountAndRegroupingPerLevel) {
  for (const auto shaft : {dm::ShaftModel::Equivalent, dm::ShaftModel::Rigid}) {
    const dm::Params P = robot(shaft);
    const double lb = P.raw.geometry.l_b, la = P.raw.geometry.l_a;
    for (int level = 0; level < 4; ++level) {
      SCOPED_TRACE("shaft " + std::to_string(static_cast<int>(shaft)) + " level " + std::to_string(level));
      const auto red = static_cast<Reduction>(level);
      const dm::BaseParameters b = dm::base_parameters(P, red);
      const bool shaft_in = level == 0 || level == 2, rods_in = level == 0 || level == 1;
      EXPECT_EQ(b.count, 15 - (shaft_in ? 0 : 2) - (rods_in ? 0 : 1));
      EXPECT_EQ(contains(b.absent, dm::kParMT), !shaft_in);
      EXPECT_EQ(contains(b.absent, dm::kParThetaT), !shaft_in);
      EXPECT_EQ(contains(b.absent, dm::kParMBC), !rods_in);
      ASSERT_EQ(b.regrouped, std::vector<int>{dm::kParThetaBC});
      EXPECT_LT(b.condition, 1e4);
      // The regrouping the header derives: m_BC2 = 4 Theta_BC / l_b^2 acts like platform
      // mass (x 3) and crank-tip mass (l_a^2, l_a), m_BC1 = 2 m_BC - 2 m_BC2 like m_BC (x 2).
      const int c = dm::kParThetaBC;
      EXPECT_NEAR(b.K(base_index(b, dm::kParMP), c), 12.0 / (lb * lb), 1e-9);
      EXPECT_NEAR(b.K(base_index(b, dm::kParThetaAB), c), 4.0 * la * la / (lb * lb), 1e-9);
      EXPECT_NEAR(b.K(base_index(b, dm::kParMABlAB), c), 4.0 * la / (lb * lb), 1e-9);
      if (rods_in) {
        EXPECT_NEAR(b.K(base_index(b, dm::kParMBC), c), -4.0 / (lb * lb), 1e-9);
      }
      for (const int k : {dm::kParMT, dm::kParThetaT, dm::kParThetaTphi}) {
        if (base_index(b, k) >= 0) {
          EXPECT_NEAR(b.K(base_index(b, k), c), 0.0, 1e-9);
        }
      }
    }
  }
}

// The rank of the whole stacked regressor (SVD, no preference order) is the count, and
// Y theta = Y_base theta_base at states the selection never saw.
TEST(ModelBaseParams, RankAndReconstruction) {
  const dm::Params P = robot(dm::ShaftModel::Rigid);
  const dm::BaseParameters b = dm::base_parameters(P, Reduction::Full, 200, 5);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd W(4 * 100, dm::kParamCount);
  const dm::ParamVector th = dm::parameter_vector(P, 0.3);
  const Eigen::VectorXd thb = dm::base_values(b, th);
  int n = 0;
  while (n < 100) {
    dm::KinData kd;
    if (!dm::inverse_kinematics(P, Vec3(0.2 * u(rng), 0.2 * u(rng), -0.8 + 0.1 * u(rng)), kd).ok()) continue;
    ASSERT_TRUE(dm::differential_kinematics(P, 2.0 * Vec3(u(rng), u(rng), u(rng)), 80.0 * Vec3(u(rng), u(rng), u(rng)), kd).ok());
    dm::Regressor Y;
    ASSERT_TRUE(dm::regressor(P, Reduction::Full, kd, 10.0 * u(rng), 300.0 * u(rng), Y).ok());
    const dm::Vec4 full = Y * th;
    const Eigen::Vector4d base = dm::base_regressor(b, Y) * thb;
    EXPECT_LT((full - base).cwiseAbs().maxCoeff(), 1e-12 * full.cwiseAbs().maxCoeff());
    W.middleRows<4>(4 * n) = Y;
    ++n;
  }
  Eigen::MatrixXd Wn = W;
  for (int k = 0; k < Wn.cols(); ++k) Wn.col(k) /= Wn.col(k).norm();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Wn);
  const Eigen::VectorXd s = svd.singularValues();
  int rank = 0;
  for (int i = 0; i < s.size(); ++i) rank += s[i] > 1e-9 * s[0] ? 1 : 0;
  EXPECT_EQ(rank, b.count);
  EXPECT_LT(s[s.size() - 1], 1e-12 * s[0]);  // and one direction is not identifiable at all
  EXPECT_EQ(dm::base_name(b, 0), "m_P + 15.153 Theta_BC");
  EXPECT_EQ(dm::base_name(b, base_index(b, dm::kParMT)), "m_T");
}
