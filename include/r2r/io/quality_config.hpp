#pragma once
// The [quality] section of a scenario: which criterion the scenario is judged by, its thresholds,
// and the weight of its MPPI cost term (include/r2r/quality.hpp, docs/where-mppi-wins.md).
//   [quality]
//   criterion = "band"   # l1 | band | limits | max
//   band = 0.5           # [N]
//   t_min = 5.0          # [N] wrinkle threshold    t_max = 60.0  # [N] tear threshold
//   p = 8                # max surrogate exponent   scale = 1.0   # [N]
//   weight = 100.0       # MPPI weight of the criterion's term (0: the cost is left as [cost] says)
//   lmpc_dead_zone = false  # band: lmpc-l1 with the dead-zone L1 max(0, |e| - band) instead of L1
#include "r2r/cost.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/quality.hpp"

namespace r2r::io {

/// Throws ConfigError naming file, line, key and rule. Defaults when the section is absent.
QualitySettings read_quality_settings(const ScenarioFile& file);
/// Adds the criterion's term with its weight to an MPPI cost (nothing for weight 0 or l1).
void add_quality_cost(const ScenarioFile& file, CostSpec& cost);

}  // namespace r2r::io
