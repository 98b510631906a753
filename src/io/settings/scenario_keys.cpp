// The key tables of the scenario's own sections: [line] (and [plant.line]), [simulation], [plant],
// [reference], [initial] (docs/scenarios.md). The scenario reader (scenario/scenario_file.cpp) reads
// the plain entries through read_keys; the entries without a field (schedules, joint rules) are
// read there by hand and documented here.
#include <string>

#include "r2r/io/limits.hpp"
#include "r2r/simulation.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

const std::vector<Key<LineParams>>& line_keys() {
  using S = LineParams;
  static const std::vector<Key<S>> k = {
      {.key = "n", .min = 1, .max = limits::kMaxSpans,
       .doc = "number of spans = number of actuated rollers (not in [plant.line]: the plant has the same N)",
       .default_text = "6"},
      {.key = "E", .field = R2R_FIELD(S, E), .rule = Rule::kPositive, .unit = "Pa", .doc = "web modulus of span i"},
      {.key = "A", .field = R2R_FIELD(S, A), .rule = Rule::kPositive, .unit = "m^2", .doc = "web cross-section of span i"},
      {.key = "EA", .unit = "N",
       .doc = "E A of span i given directly, stored as E = EA, A = 1 (only the product enters the model)",
       .default_text = "E A", .rule_text = "number or N numbers, > 0; not together with E or A"},
      {.key = "L", .field = R2R_FIELD(S, L), .rule = Rule::kPositive, .unit = "m", .doc = "length of span i"},
      {.key = "R", .field = R2R_FIELD(S, R), .rule = Rule::kPositive, .unit = "m", .doc = "radius of roller i"},
      {.key = "J", .field = R2R_FIELD(S, J), .rule = Rule::kPositive, .unit = "kg m^2", .doc = "inertia of roller i"},
      {.key = "f", .field = R2R_FIELD(S, f), .rule = Rule::kNonNegative, .unit = "N m s/rad",
       .doc = "viscous friction of motor i"},
      {.key = "b", .field = R2R_FIELD(S, b), .rule = Rule::kNonNegative, .unit = "m s^-1.5",
       .doc = "disturbance coefficient of roller i (the noise of eq. 2)"},
  };
  return k;
}

const std::vector<Key<Scenario>>& simulation_keys() {
  using S = Scenario;
  static const std::vector<Key<S>> k = {
      {.key = "dt", .field = R2R_FIELD(S, dt), .rule = Rule::kPositive, .unit = "s",
       .doc = "control period and step of the discrete model (eqs. 3-5)"},
      {.key = "duration", .field = R2R_FIELD(S, duration), .rule = Rule::kPositive, .unit = "s",
       .doc = "the run has round(duration / dt) steps (at most 1e7)", .rule_text = "number > 0 and >= dt"},
      {.key = "event_time", .field = R2R_FIELD(S, event_time), .rule = Rule::kNonNegative, .unit = "s",
       .doc = "when the studied event happens (metrics measure from here)",
       .rule_text = "number >= 0 and <= the last sample time (steps - 1) dt"},
      {.key = "seed", .field = R2R_FIELD(S, plant.seed), .min = 0, .max = limits::kMaxSeed,
       .doc = "plant noise seed (Philox key); `r2r run --seed` overrides it", .rule_text = "integer >= 0"},
      {.key = "preview", .field = R2R_FIELD(S, preview),
       .doc = "controllers see the future set-points over their horizon (true) or the current one held (false)"},
  };
  return k;
}

const std::vector<Key<PlantOptions>>& plant_keys() {
  using S = PlantOptions;
  static const std::vector<Key<S>> k = {
      {.key = "integrator",
       .field = Choice<S>{[](const S& s) -> std::string { return s.integrator == Integrator::kRk4 ? "rk4" : "euler"; },
                          [](S& s, const std::string& v) { s.integrator = v == "rk4" ? Integrator::kRk4 : Integrator::kEuler; },
                          "euler|rk4"},
       .doc = "Euler-Maruyama (with substeps = 1 exactly eqs. 3-5), or RK4 drift + additive noise increment"},
      {.key = "substeps", .field = R2R_FIELD(S, substeps), .min = 1, .max = limits::kMaxSubsteps,
       .doc = "sub-steps per control period; the noise is scaled for the sub-step"},
      {.key = "noise", .field = R2R_FIELD(S, noise), .doc = "the b_i dw_i term of eq. (2); `r2r run --noise off` overrides it"},
      {.key = "line", .doc = "a table [plant.line]: the plant's own line parameters (model mismatch), keys of [line] but n; "
                             "keys not given take [line]'s",
       .default_text = "[line]", .rule_text = "table"},
  };
  return k;
}

const std::vector<Key<Scenario>>& reference_keys() {
  static const std::vector<Key<Scenario>> k = {
      {.key = "v0", .unit = "m/s", .doc = "unwind speed; >= 0 at every breakpoint", .default_text = "0.01",
       .rule_text = "schedule"},
      {.key = "tension", .unit = "N",
       .doc = "tension set-point of each span (one schedule: every span); 0 <= T < E_i A_i at every breakpoint within the run",
       .default_text = "30", .rule_text = "schedule, or N schedules"},
  };
  return k;
}

const std::vector<Key<Scenario>>& initial_keys() {
  static const std::vector<Key<Scenario>> k = {
      {.key = "state",
       .doc = "\"equilibrium\": the equilibrium of the set-points at t = 0 (eq. 15 speeds, T = set-points); \"given\": T and v",
       .default_text = "`\"equilibrium\"`", .rule_text = "`\"equilibrium\"`, `\"given\"`"},
      {.key = "T", .unit = "N", .doc = "initial tensions (< E A); giving T or v implies state = \"given\", then both are required",
       .default_text = "none", .rule_text = "number or N numbers, >= 0"},
      {.key = "v", .unit = "m/s", .doc = "initial roller speeds (abs < 1e3)", .default_text = "none",
       .rule_text = "number or N numbers"},
  };
  return k;
}

}  // namespace r2r::io
