#pragma once
// Reading scenario files (TOML). The schema is documented in docs/scenarios.md.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "r2r/io/controller_settings.hpp"
#include "r2r/simulation.hpp"

namespace r2r::io {

struct ScenarioFile {
  std::string path;
  Scenario scenario;
  /// The parsed document, kept for the controller sections ([mppi], [lmpc], [pi], [cost]).
  /// Opaque outside r2r_io (a toml::table).
  std::shared_ptr<const void> document;
  /// The run seed (`r2r run --seed S`, a study or experiment run's seed, Python's seed=): keys
  /// the controllers' sampling (MPPI: seed = S * 0x9E3779B97F4A7C15 + 1) unless [mppi] seed is given.
  /// Not a section value: it spans 0 .. 2^64 - 1, beyond TOML's integers. None: MPPI's own seed.
  std::optional<std::uint64_t> run_seed;
};

/// `file` with run seed `seed`: the rule of `r2r run --seed S` (S keys the plant noise and the
/// controllers' sampling).
ScenarioFile with_run_seed(ScenarioFile file, std::uint64_t seed);

/// Parses and validates a scenario. Throws ConfigError "file:line: key: rule" on any problem,
/// including unknown keys.
ScenarioFile load_scenario(const std::string& path);
/// Same, from a string (the name is used in messages).
ScenarioFile parse_scenario(const std::string& text, const std::string& name);

}  // namespace r2r::io
