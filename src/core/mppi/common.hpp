#pragma once
// Private to r2r_core: constants shared by the fast and the reference MPPI.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "backend/scalar_kernels.hpp"
#include "r2r/line.hpp"
#include "r2r/mppi.hpp"

namespace r2r {
class StepDiagnostics;  // r2r/diagnostics.hpp
}

namespace r2r::mppi_detail {

struct MppiConstants {
  int n = 0;
  Eigen::VectorXd r;        ///< R_ii of eq. (8)
  Eigen::VectorXd sigma;    ///< [N m] std of the applied perturbation per step
  Eigen::VectorXd coef_is;  ///< importance-sampling coefficient of eq. (13): (1 - 1/nu) R (generalised)
  std::vector<double> lo, hi;  ///< [N m] torque limits (+-inf when none)
  bool has_limits = false;
};

/// Phi^-1(p), 0 < p < 1, by bisection on std::erfc (double resolution; the icdf16 oracle).
double normal_quantile(double p);
/// The icdf16 normal of the low 16 bits of h, exact: Phi^-1((h + 1/2) / 65536).
double icdf16_exact(std::uint32_t h);

/// Validates settings (throws ConfigError) and derives R, sigma and the limits.
MppiConstants make_constants(const LineModel& model, double dt, const MppiSettings& s);

/// Weight-collapse bookkeeping after a step whose weights had effective sample size `ess`
/// (the ESS at lambda while the remedy is active): updates diag.low_ess_run, collapsed and
/// collapsed_steps; returns whether the on_collapse remedy applies to the next step.
inline bool track_collapse(const MppiSettings& s, double ess, bool remedy_was_active, MppiDiagnostics& diag) {
  diag.remedy_active = remedy_was_active;
  diag.low_ess_run = ess < s.collapse_ess ? diag.low_ess_run + 1 : 0;
  diag.collapsed = diag.low_ess_run >= s.collapse_steps;
  if (diag.collapsed) ++diag.collapsed_steps;
  return diag.collapsed && s.on_collapse != CollapseRemedy::kNone;
}
/// Whether a step searches the temperature (target_ess, or the collapse remedy), and for which ESS.
inline bool uses_temperature_search(const MppiSettings& s, bool remedy_active) {
  return s.target_ess > 0.0 || remedy_active;
}
inline double search_target(const MppiSettings& s) { return s.target_ess > 0.0 ? s.target_ess : s.collapse_target_ess; }

/// Temperature T with ESS(T) ~ target (ESS is increasing in T): temperature_search of
/// backend/scalar_kernels.hpp (the CUDA backend runs the same function on the device).
template <class EssOf>
double temperature_for_ess(double target, double spread, EssOf&& ess_of) {
  return temperature_search(target, spread, ess_of);
}

/// The numbers of d as Controller::step_diagnostics reports them (both MPPI implementations).
void add_step_diagnostics(const MppiDiagnostics& d, StepDiagnostics& out);

}  // namespace r2r::mppi_detail
