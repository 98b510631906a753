#pragma once
// Reading scenario files (TOML). The schema is documented in docs/scenarios.md.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "r2r/io/controller_settings.hpp"
#include "r2r/simulation.hpp"

namespace r2r::io {

struct ScenarioFile {
  std::string path;
  Scenario scenario;
  /// The controller sections ([controller], [cost], [mppi], [lmpc], [lmpc_l1], [pi], [quality],
  /// [estimator]), read and validated for `scenario` when the file was read or keys were set over it.
  /// After editing `scenario` (its line, sensors or period), take io::with_scenario: the controllers
  /// refuse settings read for another span count.
  ControllerSettings controllers;
  /// The file's TOML text: the writers (`r2r tune`, `r2r identify`) re-emit its sections, and a
  /// message about a key set over it finds the key's line.
  std::string text;
  /// The keys set over the file's (io::with_section_values: flags, suite rows, Python keywords), in order.
  std::vector<SectionValue> values;
  /// The run seed (`r2r run --seed S`, a study or experiment run's seed, Python's seed=): keys
  /// the controllers' sampling (MPPI: seed = S * 0x9E3779B97F4A7C15 + 1) unless [mppi] seed is given.
  /// Not a section value: it spans 0 .. 2^64 - 1, beyond TOML's integers. None: MPPI's own seed.
  std::optional<std::uint64_t> run_seed;
};

/// `file` with run seed `seed`: the rule of `r2r run --seed S` (S keys the plant noise and the
/// controllers' sampling).
ScenarioFile with_run_seed(ScenarioFile file, std::uint64_t seed);

/// `file` with its scenario replaced by `scenario` (an edited line, sensors or period): the controller
/// sections (the file's keys and those set over it) are read again for it. ConfigError as parse_scenario.
ScenarioFile with_scenario(const ScenarioFile& file, Scenario scenario);

/// Parses and validates a scenario. Throws ConfigError "file:line: key: rule" on any problem,
/// including unknown keys.
ScenarioFile load_scenario(const std::string& path);
/// Same, from a string (the name is used in messages).
ScenarioFile parse_scenario(const std::string& text, const std::string& name);

}  // namespace r2r::io
