#pragma once
// `r2r tune`: the scenario file with the settings derived from its line (r2r/tuning.hpp) written
// into its controller sections (docs/tuning.md).
#include <string>

#include "r2r/io/scenario_file.hpp"
#include "r2r/tuning.hpp"

namespace r2r::io {

/// The options the file implies: [mppi] lambda (kept when given) and samples (the target ESS is a
/// fraction of K).
TuningOptions tuning_options(const ScenarioFile& file);

/// The scenario file as TOML (io::scenario_to_toml: the line, simulation, plant, reference,
/// initial state and effects of the file) with its other sections ([controller], [quality],
/// [estimator], ...) carried over and [cost], [lmpc], [lmpc_l1], [mppi], [pi] merged with the
/// tuned keys: a tuned key replaces the file's; the file's q_tension / q_velocity ([cost],
/// [lmpc], [lmpc_l1]) and du_max ([lmpc_l1]) are dropped, because they would override the tuned
/// Bryson scales; with target_ess, [mppi] on_collapse is dropped (it needs target_ess = 0). The notes are written as comments.
/// The text loads with parse_scenario (checked: throws ConfigError otherwise).
std::string tuned_scenario_toml(const ScenarioFile& file, const TunedSettings& tuned);

}  // namespace r2r::io
