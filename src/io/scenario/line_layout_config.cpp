// [layout] of a scenario file -> LineLayout (include/r2r/line_layout.hpp, docs/model.md "Line layouts").
#include "scenario/line_layout_config.hpp"

#include <cmath>
#include <string>

#include "r2r/error.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

void read_line_layout(TableReader& l, int n, const std::vector<Schedule>& tension, const LineEffects& fx,
                      LineLayout& ly) {
  if (auto d = l.table("dancer")) {
    DancerSettings& ds = ly.dancer;
    if (!d->has("span")) d->fail("span", "is required (the 1-based span with the dancer)");
    read_keys(*d, dancer_keys(), n, ds);
    if (ds.span > n) d->fail("span", "must be an integer 1..N = " + std::to_string(n) + " (got " + std::to_string(ds.span) + ")");
    ds.load = d->number("load", 2.0 * tension[static_cast<std::size_t>(ds.span - 1)].at(0.0), Rule::kPositive);
    if (!(ds.load > 0.0)) d->fail("load", "must be > 0 (the span's reference tension at t = 0 is 0: give the load)");
    if (std::abs(ds.position) > ds.travel) d->fail("position", "must be within +-travel = " + check::fmt(ds.travel) + " m");
    d->finish();
  }
  if (auto u = l.table("unwind")) {
    UnwindSettings& us = ly.unwind;
    us.enabled = true;  // a section given is on unless it says enabled = false
    read_keys(*u, unwind_keys(), n, us);
    us.radius = u->number("radius", us.radius, Rule::kPositive);
    if (us.radius < us.core_radius) u->fail("radius", "must be >= core_radius = " + check::fmt(us.core_radius));
    if (us.radius > 10.0) u->fail("radius", "must be <= 10 m");
    u->finish();
  }
  if (auto r = l.table("rewind")) {
    ly.rewind.enabled = true;
    read_keys(*r, rewind_loop_keys(), n, ly.rewind);
    for (int b : fx.backlash.rollers)
      if (ly.rewind.enabled && b == n) r->fail("enabled", "needs roller N without backlash ([effects.backlash] lists it)");
    r->finish();
  }
  if (auto d = l.table("lead")) {
    LeadRollSettings& ls = ly.lead;
    if (!d->has("roller")) d->fail("roller", "is required (the 1-based roller in speed mode)");
    read_keys(*d, lead_keys(), n, ls);
    if (ls.roller > n) d->fail("roller", "must be an integer 1..N = " + std::to_string(n) + " (got " + std::to_string(ls.roller) + ")");
    for (int b : fx.backlash.rollers)
      if (b == ls.roller) d->fail("roller", "must not be a backlash roller ([effects.backlash] lists it)");
    if (ls.roller == n && (ly.rewind.enabled || fx.rewind.enabled))
      d->fail("roller", "must not be the rewind roll (roller N) with [layout.rewind] or [effects.rewind]");
    d->finish();
  }
}

}  // namespace r2r::io
