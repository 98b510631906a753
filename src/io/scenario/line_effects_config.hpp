#pragma once
// Private to r2r_io: the [effects] section of a scenario (docs/model.md "Line effects",
// docs/where-mppi-wins.md) and the [estimator] / [quality] sections read by the controller factory
// and the quality metrics.
#include "r2r/line_effects.hpp"
#include "toml/toml_reader.hpp"

namespace r2r::io {

/// Reads [effects] (sub-tables slack, drive, measurement, rewind, backlash) into fx. Every rule
/// violation names file, line, key and rule. n = rollers.
void read_line_effects(TableReader& effects, int n, LineEffects& fx);

}  // namespace r2r::io
