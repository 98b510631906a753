// [effects] of a scenario file -> LineEffects (include/r2r/line_effects.hpp).
#include "line_effects_config.hpp"

#include <string>

#include "r2r/error.hpp"

namespace r2r::io {

namespace {

// A number (all rollers) or an array of n numbers, each >= 0 (0 = off for that roller).
std::vector<double> per_roller(TableReader& r, const char* key, int n) {
  if (!r.has(key)) return {};
  return r.numbers(key, n, 0.0, Rule::kNonNegative);
}

}  // namespace

void read_line_effects(TableReader& e, int n, LineEffects& fx) {
  if (auto s = e.table("slack")) {
    fx.slack.enabled = s->boolean("enabled", true);
    s->finish();
  }
  if (auto d = e.table("drive")) {
    fx.drive.rate_limit = per_roller(*d, "rate_limit", n);
    fx.drive.lag = per_roller(*d, "lag", n);
    for (double v : fx.drive.lag)
      if (v > 10.0) d->fail("lag", "must be <= 10 s (got " + check::fmt(v) + ")");
    fx.drive.delay = d->boolean("delay", false);
    d->finish();
  }
  if (auto m = e.table("measurement")) {
    fx.measurement.tension_sigma = per_roller(*m, "tension_sigma", n);
    fx.measurement.encoder_counts = per_roller(*m, "encoder_counts", n);
    for (double v : fx.measurement.encoder_counts)
      if (v > 0.0 && v < 16.0)
        m->fail("encoder_counts", "must be 0 (exact speed) or >= 16 counts per revolution (got " + check::fmt(v) + ")");
    m->finish();
  }
  if (auto w = e.table("rewind")) {
    RewindSettings& rw = fx.rewind;
    rw.enabled = w->boolean("enabled", true);
    rw.thickness = w->number("thickness", rw.thickness, Rule::kPositive);
    rw.density = w->number("density", rw.density, Rule::kPositive);
    rw.width = w->number("width", rw.width, Rule::kPositive);
    rw.core_radius = w->number("core_radius", rw.core_radius, Rule::kPositive);
    rw.core_inertia = w->number("core_inertia", rw.core_inertia, Rule::kPositive);
    rw.radius = w->number("radius", rw.core_radius, Rule::kPositive);
    if (rw.radius < rw.core_radius) w->fail("radius", "must be >= core_radius = " + check::fmt(rw.core_radius));
    if (rw.radius > 10.0) w->fail("radius", "must be <= 10 m");
    w->finish();
  }
  if (auto b = e.table("backlash")) {
    BacklashSettings& bl = fx.backlash;
    if (!b->has("rollers")) b->fail("rollers", "is required (1-based rollers with backlash)");
    const auto rollers = b->number_array("rollers");
    bl.rollers.clear();
    for (double r : *rollers) {
      if (r != static_cast<int>(r) || r < 1 || r > n)
        b->fail("rollers", "entries must be integers 1..N = " + std::to_string(n) + " (got " + check::fmt(r) + ")");
      for (int prev : bl.rollers)
        if (prev == static_cast<int>(r)) b->fail("rollers", "must not repeat a roller (" + check::fmt(r) + ")");
      if (fx.rewind.enabled && static_cast<int>(r) == n) b->fail("rollers", "must not include the rewind roll (roller N)");
      bl.rollers.push_back(static_cast<int>(r));
    }
    bl.gap = b->number("gap", bl.gap, Rule::kNonNegative);
    bl.stiffness = b->number("stiffness", bl.stiffness, Rule::kPositive);
    bl.damping = b->number("damping", bl.damping, Rule::kNonNegative);
    bl.motor_fraction = b->number("motor_fraction", bl.motor_fraction, Rule::kPositive);
    if (!(bl.motor_fraction < 1.0)) b->fail("motor_fraction", "must be in (0, 1)");
    b->finish();
  }
  fx.validate(n);  // the same rules again, as the core states them (cannot fail after the above)
}

}  // namespace r2r::io
