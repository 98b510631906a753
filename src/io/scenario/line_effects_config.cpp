// [effects] of a scenario file -> LineEffects (include/r2r/line_effects.hpp).
#include "scenario/line_effects_config.hpp"

#include <string>

#include "r2r/error.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

void read_line_effects(TableReader& e, int n, LineEffects& fx) {
  if (auto s = e.table("slack")) {
    fx.slack.enabled = true;  // a section given is on unless it says enabled = false
    read_keys(*s, slack_keys(), n, fx.slack);
    s->finish();
  }
  if (auto d = e.table("drive")) {
    read_keys(*d, drive_keys(), n, fx.drive);
    for (double v : fx.drive.lag)
      if (v > DriveSettings::kMaxLag) d->fail("lag", "must be <= " + check::fmt(DriveSettings::kMaxLag) + " s (got " + check::fmt(v) + ")");
    d->finish();
  }
  if (auto m = e.table("measurement")) {
    read_keys(*m, measurement_keys(), n, fx.measurement);
    for (double v : fx.measurement.encoder_counts)
      if (v > 0.0 && v < 16.0)
        m->fail("encoder_counts", "must be 0 (exact speed) or >= 16 counts per revolution (got " + check::fmt(v) + ")");
      else if (v > kMaxEncoderCounts)
        m->fail("encoder_counts", "must be <= " + check::fmt(kMaxEncoderCounts) + " counts per revolution (2^32; got " +
                                      check::fmt(v) + ")");
    m->finish();
  }
  if (auto w = e.table("rewind")) {
    RewindSettings& rw = fx.rewind;
    rw.enabled = true;
    read_keys(*w, rewind_keys(), n, rw);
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
    read_keys(*b, backlash_keys(), n, bl);
    if (!(bl.motor_fraction < 1.0)) b->fail("motor_fraction", "must be in (0, 1)");
    b->finish();
  }
  fx.validate(n);  // the same rules again, as the core states them, and the derived ones needing no line;
                   // those with the line and dt: Scenario::validate
}

}  // namespace r2r::io
