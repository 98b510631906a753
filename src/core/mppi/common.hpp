#pragma once
// Private to r2r_core: constants shared by the fast and the reference MPPI.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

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

/// Temperature T with ESS(T) ~ target (ESS is increasing in T). `ess_of` maps a temperature to
/// the ESS; spread = a positive cost scale (mean - min). Root of f(y) = ln ESS(e^y) - ln target
/// by the Illinois variant of regula falsi on y = ln T: started at T = spread, bracketed by
/// steps of x10, x100, ... within [spread 1e-6, spread 1e6]; typically 6-12 ESS evaluations
/// (each one pass over the K costs) instead of 48 bisection halvings. Deterministic: the same
/// costs give the same sequence of evaluations. Stops when |f| < kEssTol (ESS within 1e-4
/// relative of the target) or the bracket is below 1e-7 in ln T; at most 40 evaluations.
inline constexpr double kEssTol = 1e-4;

template <class EssOf>
double temperature_for_ess(double target, double spread, EssOf&& ess_of) {
  if (!(spread > 0.0) || !std::isfinite(spread)) return 1.0;
  const double lt = std::log(target);
  auto f = [&](double y) {
    const double e = ess_of(std::exp(y));
    return (e > 0.0 ? std::log(e) : -1e300) - lt;
  };
  double a = std::log(spread * 1e-6), b = std::log(spread * 1e6);
  // First bracket around the guess ln T = ln spread (ESS(spread) is typically 5-30 % of K),
  // widened geometrically; the outer bounds are the old bisection interval.
  double y0 = std::log(spread);
  double f0 = f(y0);
  int evals = 1;
  double fa, fb;
  if (f0 == 0.0) return std::exp(y0);
  if (f0 > 0.0) {  // root below y0
    b = y0;
    fb = f0;
    double step = std::log(10.0), y = y0;
    for (;;) {
      y = std::max(a, y - step);
      const double fy = f(y);
      ++evals;
      if (fy <= 0.0 || y <= a) {
        a = y;
        fa = fy;
        break;
      }
      b = y;
      fb = fy;
      step *= 2.0;
    }
    if (fa > 0.0) return std::exp(a);  // even the smallest temperature exceeds the target
  } else {  // root above y0
    a = y0;
    fa = f0;
    double step = std::log(10.0), y = y0;
    for (;;) {
      y = std::min(b, y + step);
      const double fy = f(y);
      ++evals;
      if (fy >= 0.0 || y >= b) {
        b = y;
        fb = fy;
        break;
      }
      a = y;
      fa = fy;
      step *= 2.0;
    }
    if (fb < 0.0) return std::exp(b);  // target above the largest reachable ESS
  }
  // Illinois: regula falsi, halving the stale end's value when the same end is kept twice.
  int side = 0;
  double y = 0.5 * (a + b);
  while (evals < 40) {
    y = (fa * b - fb * a) / (fa - fb);
    if (!(y > a && y < b)) y = 0.5 * (a + b);
    const double fy = f(y);
    ++evals;
    if (std::abs(fy) < kEssTol || b - a < 1e-7) break;
    if ((fy < 0.0) == (fa < 0.0)) {
      a = y;
      fa = fy;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = y;
      fb = fy;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  return std::exp(y);
}

/// The numbers of d as Controller::step_diagnostics reports them (both MPPI implementations).
void add_step_diagnostics(const MppiDiagnostics& d, StepDiagnostics& out);

}  // namespace r2r::mppi_detail
