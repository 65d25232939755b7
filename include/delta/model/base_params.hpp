#pragma once
// The base (identifiable) parameters of the model: which combinations of the physical
// parameters theta (regressor.hpp) torque data can determine at all.
//
// Found numerically: the regressor is stacked over random states (positions over the
// working volume, random speeds and accelerations of the platform and the fourth axis),
// its columns normalised; the rank comes from the SVD, and the base columns are chosen in
// a fixed order of preference (Gram-Schmidt: a column is kept when it is independent of
// those kept before it). Every other column c_d is a combination of the kept ones,
// W_d = W_kept beta_d (least squares, exact to rounding), so
//   Y theta = Y_kept theta_base,   theta_base = K theta,   K = [I | beta] (columns permuted).
// Columns that are zero at a level (the shaft at levels 1 and 3, m_BC at 2 and 3) are
// "not in the model" rather than regrouped.
//
// For the report's model (every level, either shaft model) this gives, with the
// preference order m_P, m_BC, m_T, Theta_T, Theta_Tphi, Theta_AB, m_AB l_AB, friction,
// Theta_BC, one regrouping: Theta_BC only acts through m_BC2 = 4 Theta_BC / l_b^2, which
// moves like a point mass at the platform (3 m_BC2) and at the crank tips (m_BC2 l_a^2,
// m_BC2 l_a), and through m_BC1 = 2 m_BC - 2 m_BC2. So at level 0
//   m_P'        = m_P + 12 Theta_BC / l_b^2
//   m_BC'       = m_BC - 4 Theta_BC / l_b^2 = m_BC1 / 2     (>= 0: 4 Theta_BC / l_b^2 <= m_BC)
//   Theta_AB'   = Theta_AB + 4 l_a^2 Theta_BC / l_b^2
//   (m_AB l_AB)' = m_AB l_AB + 4 l_a Theta_BC / l_b^2
// and m_T, Theta_T, Theta_Tphi and the friction coefficients are base parameters by
// themselves (m_AB and l_AB only appear as m_AB l_AB and in Theta_AB). tests/model/
// test_base_params.cpp checks these coefficients against the numerical ones.
//
// Load-time code (allocates); not for the control cycle.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "delta/model/regressor.hpp"

namespace delta::model {

struct BaseParameters {
  Reduction reduction = Reduction::Full;
  int count = 0;                 ///< number of base parameters (the rank)
  std::vector<int> kept;         ///< physical parameter index behind each base parameter
  std::vector<int> regrouped;    ///< parameters absorbed into base parameters
  std::vector<int> absent;       ///< parameters without effect at this level (zero column)
  Eigen::MatrixXd K;             ///< count x kParamCount: theta_base = K theta
  double condition = 0.0;        ///< of the stacked, column-normalised base regressor
};

/// The order in which columns are preferred as base parameters (see the header).
const std::vector<int>& base_preference();

/// The base parameters of the model at `red` (P's geometry and shaft model), from
/// `states` random states drawn with `seed`. The fourth axis moves in those states, so
/// Theta_Tphi and its friction are base parameters.
BaseParameters base_parameters(const Params& P, Reduction red, int states = 300, unsigned seed = 1);

/// theta_base of a parameter vector.
Eigen::VectorXd base_values(const BaseParameters& b, const ParamVector& theta);

/// Y_base: the kept columns of Y (4 x count), so that Y theta = Y_base theta_base.
Eigen::MatrixXd base_regressor(const BaseParameters& b, const Regressor& Y);

/// Readable definition of base parameter i, e.g. "m_P + 15.153 Theta_BC" (coefficients
/// to 5 significant digits).
std::string base_name(const BaseParameters& b, int i);

}  // namespace delta::model
