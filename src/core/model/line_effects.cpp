#include "r2r/line_effects.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"
#include "model/derived_check.hpp"

namespace r2r {

namespace {
bool any_positive(const std::vector<double>& v) {
  return std::any_of(v.begin(), v.end(), [](double x) { return x > 0.0; });
}

void check_list(const std::string& field, const std::vector<double>& v, int n, double lo_exclusive_zero_ok,
                const char* rule) {
  check::per_roller_size(field, v, n, true);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string f = field + "[" + std::to_string(i + 1) + "]";
    check::non_negative(f, v[i]);
    if (v[i] > 0.0 && v[i] < lo_exclusive_zero_ok) check::fail(f, v[i], rule);
  }
}
// A quantity an effect derives from its settings: finite and > 0, like the line's derived ones.
using model_detail::check_derived;
}  // namespace

bool DriveSettings::enabled() const { return delay || any_positive(rate_limit) || any_positive(lag); }
bool MeasurementSettings::enabled() const { return any_positive(tension_sigma) || any_positive(encoder_counts); }

bool LineEffects::any() const {
  return slack.enabled || drive.enabled() || measurement.enabled() || rewind.enabled || backlash.enabled();
}

double per_roller_value(const std::vector<double>& v, int i) {
  if (v.empty()) return 0.0;
  return v.size() == 1 ? v[0] : v[static_cast<std::size_t>(i)];
}

void LineEffects::validate(int n) const {
  check_list("effects.drive.rate_limit", drive.rate_limit, n, 0.0, "");
  check_list("effects.drive.lag", drive.lag, n, 0.0, "");
  for (std::size_t i = 0; i < drive.lag.size(); ++i)
    if (drive.lag[i] > DriveSettings::kMaxLag)
      check::fail("effects.drive.lag[" + std::to_string(i + 1) + "]", drive.lag[i],
                  "must be <= " + check::fmt(DriveSettings::kMaxLag) + " s");
  check_list("effects.measurement.tension_sigma", measurement.tension_sigma, n, 0.0, "");
  check_list("effects.measurement.encoder_counts", measurement.encoder_counts, n, 16.0,
             "must be 0 (exact speed) or >= 16 counts per revolution");
  for (std::size_t i = 0; i < measurement.encoder_counts.size(); ++i)
    if (measurement.encoder_counts[i] > kMaxEncoderCounts)
      check::fail("effects.measurement.encoder_counts[" + std::to_string(i + 1) + "]", measurement.encoder_counts[i],
                  "must be <= " + check::fmt(kMaxEncoderCounts) + " counts per revolution (2^32)");
  if (rewind.enabled) {
    check::positive("effects.rewind.thickness", rewind.thickness);
    check::positive("effects.rewind.density", rewind.density);
    check::positive("effects.rewind.width", rewind.width);
    check::positive("effects.rewind.core_radius", rewind.core_radius);
    check::positive("effects.rewind.core_inertia", rewind.core_inertia);
    check::positive("effects.rewind.radius", rewind.radius);
    if (rewind.radius < rewind.core_radius)
      check::fail("effects.rewind.radius", rewind.radius,
                  "must be >= effects.rewind.core_radius = " + check::fmt(rewind.core_radius));
    if (rewind.radius > 10.0) check::fail("effects.rewind.radius", rewind.radius, "must be <= 10 m");
    // What the roll derives over its whole radius range [core_radius, 10 m] (J grows with R) at the
    // state's speed bound: J(R) = J_core + 1/2 pi rho w (R^4 - R_core^4), R^2 / J(R) (the roll
    // must still move), the core's R/J and R^2/J, dR/dt = h v / (2 pi R) (largest at the core) and
    // the inertia-rate term J'(R) v = 2 pi rho w R^3 (dR/dt) v of the roll's speed equation.
    const RewindSettings& w = rewind;
    constexpr double kMaxRadius = 10.0;
    const double rc4 = std::pow(w.core_radius, 4);
    const double j_max = w.core_inertia + 0.5 * std::numbers::pi * w.density * w.width * (std::pow(kMaxRadius, 4) - rc4);
    check_derived("effects.rewind.density", w.density, "J(R) at R = 10 m (the radius bound)", j_max);
    check_derived("effects.rewind.width", w.width, "R^2 / J(R) at R = 10 m", kMaxRadius * kMaxRadius / j_max);
    check_derived("effects.rewind.core_inertia", w.core_inertia, "R_core / J_core", w.core_radius / w.core_inertia);
    check_derived("effects.rewind.core_inertia", w.core_inertia, "R_core^2 / J_core",
            w.core_radius * w.core_radius / w.core_inertia);
    const double rdot_max = w.thickness * kMaxSpeed / (2.0 * std::numbers::pi * w.core_radius);
    check_derived("effects.rewind.thickness", w.thickness, "dR/dt = h v / (2 pi R) at |v| = 1e3 m/s, R = core_radius",
            rdot_max);
    check_derived("effects.rewind.density", w.density, "J'(R) v = 2 pi rho w R^3 (dR/dt) v at R = 10 m, |v| = 1e3 m/s",
            2.0 * std::numbers::pi * w.density * w.width * std::pow(kMaxRadius, 3) * rdot_max * kMaxSpeed);
  }
  if (backlash.enabled()) {
    for (std::size_t j = 0; j < backlash.rollers.size(); ++j) {
      const int r = backlash.rollers[j];
      const std::string f = "effects.backlash.rollers[" + std::to_string(j + 1) + "]";
      if (r < 1 || r > n) check::fail(f, r, "must be a roller 1..N = " + std::to_string(n));
      for (std::size_t k = 0; k < j; ++k)
        if (backlash.rollers[k] == r) check::fail(f, r, "must not repeat a roller");
      if (rewind.enabled && r == n) check::fail(f, r, "must not be the rewind roll (roller N)");
    }
    check::non_negative("effects.backlash.gap", backlash.gap);
    check::positive("effects.backlash.stiffness", backlash.stiffness);
    check::non_negative("effects.backlash.damping", backlash.damping);
    check::finite("effects.backlash.motor_fraction", backlash.motor_fraction);
    if (!(backlash.motor_fraction > 0.0 && backlash.motor_fraction < 1.0))
      check::fail("effects.backlash.motor_fraction", backlash.motor_fraction, "must be in (0, 1)");
  }
}

void LineEffects::validate(const LineParams& p, double dt) const {
  const int n = p.n();
  validate(n);
  const std::vector<double> ea = [&] {
    std::vector<double> v(static_cast<std::size_t>(n));
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = p.E[i] * p.A[i];
    return v;
  }();
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const std::string idx = "[" + std::to_string(i + 1) + "]";
    // The measured tension T + sigma eps must stay a state's tension (|T| < E*A) for any draw of
    // a few sigma: sigma itself below E*A (rule of state_is_valid).
    const double sigma = per_roller_value(measurement.tension_sigma, i);
    if (sigma > 0.0 && !(sigma < ea[k]))
      check::fail("effects.measurement.tension_sigma" + idx, sigma,
                  "must be < E*A = " + check::fmt(ea[k]) + " N of span " + std::to_string(i + 1) +
                      " (a measured tension must stay inside the state's range |T| < E*A)");
    // One encoder count per control period is a speed step of 2 pi R / (counts dt): the measured
    // speed moves in such steps, and one must be a speed a state can have (< kMaxSpeed).
    const double cpr = per_roller_value(measurement.encoder_counts, i);
    if (cpr > 0.0 && dt > 0.0) {
      const double quantum = 2.0 * std::numbers::pi * p.R[k] / (cpr * dt);
      if (!std::isfinite(quantum) || !(quantum < kMaxSpeed))
        check::fail("effects.measurement.encoder_counts" + idx, cpr,
                    "gives a speed resolution 2 pi R / (counts dt) = " + check::fmt(quantum) +
                        " m/s at R = " + check::fmt(p.R[k]) + " m, dt = " + check::fmt(dt) +
                        " s, must be < " + check::fmt(kMaxSpeed) + " m/s (the state's speed bound); use more counts");
    }
  }
  for (int r : backlash.rollers) {
    const auto k = static_cast<std::size_t>(r - 1);
    const BacklashSettings& b = backlash;
    const double jm = b.motor_fraction * p.J[k], jl = p.J[k] - jm;
    const std::string at = " of roller " + std::to_string(r);
    check_derived("effects.backlash.motor_fraction", b.motor_fraction, "the motor inertia J_m = motor_fraction J" + at, jm);
    check_derived("effects.backlash.motor_fraction", b.motor_fraction, "the roller inertia J_l = J - J_m" + at, jl);
    check_derived("effects.backlash.stiffness", b.stiffness, "k / J_m" + at, b.stiffness / jm);
    check_derived("effects.backlash.stiffness", b.stiffness, "k / J_l" + at, b.stiffness / jl);
    if (b.damping > 0.0) {
      check_derived("effects.backlash.damping", b.damping, "c / J_m" + at, b.damping / jm);
      check_derived("effects.backlash.damping", b.damping, "c / J_l" + at, b.damping / jl);
    }
    check_derived("effects.backlash.motor_fraction", b.motor_fraction, "R / J_l" + at, p.R[k] / jl);
    check_derived("effects.backlash.motor_fraction", b.motor_fraction, "R^2 / J_l" + at, p.R[k] * p.R[k] / jl);
  }
}

}  // namespace r2r
