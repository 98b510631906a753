#pragma once
// Private to r2r_core: constants shared by the fast and the reference MPPI.
#include <Eigen/Dense>
#include <vector>

#include "r2r/line.hpp"
#include "r2r/mppi.hpp"

namespace r2r::mppi_detail {

struct MppiConstants {
  int n = 0;
  Eigen::VectorXd r;        ///< R_ii of eq. (8)
  Eigen::VectorXd sigma;    ///< [N m] std of the applied perturbation per step
  Eigen::VectorXd coef_is;  ///< importance-sampling coefficient of eq. (13): (1 - 1/nu) R (generalised)
  std::vector<double> lo, hi;  ///< [N m] torque limits (+-inf when none)
  bool has_limits = false;
};

/// Validates settings (throws ConfigError) and derives R, sigma and the limits.
MppiConstants make_constants(const LineModel& model, double dt, const MppiSettings& s);

/// Bisection on log(temperature) so that ESS(temperature) ~ target. `ess_of` maps a temperature
/// to the ESS; spread = a positive cost scale (mean - min). Deterministic, 48 halvings.
template <class EssOf>
double temperature_for_ess(double target, double spread, EssOf&& ess_of) {
  if (!(spread > 0.0)) return 1.0;
  double lo = std::log(spread * 1e-6), hi = std::log(spread * 1e6);
  for (int it = 0; it < 48; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (ess_of(std::exp(mid)) < target) lo = mid; else hi = mid;
  }
  return std::exp(0.5 * (lo + hi));
}

}  // namespace r2r::mppi_detail
