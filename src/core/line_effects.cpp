#include "r2r/line_effects.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"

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
  check_list("effects.measurement.tension_sigma", measurement.tension_sigma, n, 0.0, "");
  check_list("effects.measurement.encoder_counts", measurement.encoder_counts, n, 16.0,
             "must be 0 (exact speed) or >= 16 counts per revolution");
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

}  // namespace r2r
