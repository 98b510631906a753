// Line layouts (include/r2r/line_layout.hpp, docs/model.md "Line layouts"): their rules.
#include "r2r/line_layout.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "r2r/error.hpp"
#include "model/derived_check.hpp"

namespace r2r {

double layout_tension_loop(double sign, double R, double J, double ea_over_l, double wc, double zeta, double ti,
                           double e, double de, double ie, double u_hold) {
  const double wn = R * std::sqrt(ea_over_l / J);  // the roll's inertia against the span's stiffness
  const double we = std::max(wc, wn);
  const double r2 = (we / wn) * (we / wn);
  return u_hold + sign * R * ((r2 - 1.0) * e + 2.0 * zeta * we / (wn * wn) * de + r2 / ti * ie);
}

namespace {
using model_detail::check_derived;

/// The settings of a local tension loop (unwind and rewind alike): all > 0.
template <class S>
void check_tension_loop(const std::string& f, const S& s) {
  check::positive(f + "bandwidth", s.bandwidth);
  check::positive(f + "damping_ratio", s.damping_ratio);
  check::positive(f + "integral_time", s.integral_time);
  check::positive(f + "torque_max", s.torque_max);
}
}  // namespace

void LineLayout::validate(const LineParams& p, const LineEffects& fx) const {
  const int n = p.n();
  if (dancer.enabled()) {
    const std::string d = "layout.dancer.";
    if (dancer.span < 1 || dancer.span > n)
      check::fail(d + "span", dancer.span, "must be an integer 1..N = " + std::to_string(n));
    check::positive(d + "mass", dancer.mass);
    check::non_negative(d + "damping", dancer.damping);
    check::non_negative(d + "stiffness", dancer.stiffness);
    check::positive(d + "load", dancer.load);
    check::positive(d + "travel", dancer.travel);
    const double L = p.L[static_cast<std::size_t>(dancer.span - 1)];
    if (!(dancer.travel < 0.25 * L))
      check::fail(d + "travel", dancer.travel, "must be < L_s / 4 = " + check::fmt(0.25 * L) + " m (span " +
                                                    std::to_string(dancer.span) + ")");
    check::finite(d + "position", dancer.position);
    if (std::abs(dancer.position) > dancer.travel)
      check::fail(d + "position", dancer.position, "must be within +-travel = " + check::fmt(dancer.travel) + " m");
    check_derived(d + "load", dancer.load, "F / m", dancer.load / dancer.mass);
  }
  if (unwind.enabled) {
    const std::string u = "layout.unwind.";
    check::positive(u + "core_radius", unwind.core_radius);
    check::positive(u + "core_inertia", unwind.core_inertia);
    check::positive(u + "thickness", unwind.thickness);
    check::positive(u + "density", unwind.density);
    check::positive(u + "width", unwind.width);
    check::non_negative(u + "friction", unwind.friction);
    check_tension_loop(u, unwind);
    check::positive(u + "radius", unwind.radius);
    if (unwind.radius < unwind.core_radius)
      check::fail(u + "radius", unwind.radius, "must be >= core_radius = " + check::fmt(unwind.core_radius));
    if (unwind.radius > 10.0) check::fail(u + "radius", unwind.radius, "must be <= 10 m");
    const double j = unwind.core_inertia + 0.5 * std::numbers::pi * unwind.density * unwind.width *
                                               (std::pow(unwind.radius, 4) - std::pow(unwind.core_radius, 4));
    check_derived(u + "radius", unwind.radius, "J(R) / R^2", j / (unwind.radius * unwind.radius));
    check_derived(u + "core_inertia", unwind.core_inertia, "R_core^2 / J_core",
            unwind.core_radius * unwind.core_radius / unwind.core_inertia);
  }
  if (rewind.enabled) {
    check_tension_loop("layout.rewind.", rewind);
  }
  if (lead.enabled()) {
    const std::string l = "layout.lead.";
    if (lead.roller < 1 || lead.roller > n)
      check::fail(l + "roller", lead.roller, "must be an integer 1..N = " + std::to_string(n));
    check::positive(l + "bandwidth", lead.bandwidth);
    check::positive(l + "torque_max", lead.torque_max);
    for (int b : fx.backlash.rollers)
      if (b == lead.roller) check::fail(l + "roller", lead.roller, "must not be a backlash roller ([effects.backlash])");
    if (lead.roller == n && (rewind.enabled || fx.rewind.enabled))
      check::fail(l + "roller", lead.roller, "must not be the rewind roll (roller N) with [layout.rewind] or [effects.rewind]");
  }
  if (rewind.enabled)
    for (int b : fx.backlash.rollers)
      if (b == n) check::fail("layout.rewind.enabled", 1.0, "needs roller N without backlash ([effects.backlash])");
}

}  // namespace r2r
