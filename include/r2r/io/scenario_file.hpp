#pragma once
// Reading scenario files (TOML). The schema is documented in docs/scenarios.md.
#include <memory>
#include <string>

#include "r2r/simulation.hpp"

namespace r2r::io {

struct ScenarioFile {
  std::string path;
  Scenario scenario;
  /// The parsed document, kept for the controller sections ([mppi], [lmpc], [pi], [cost]).
  /// Opaque outside r2r_io (a toml::table).
  std::shared_ptr<const void> document;
};

/// Parses and validates a scenario. Throws ConfigError "file:line: key: rule" on any problem,
/// including unknown keys.
ScenarioFile load_scenario(const std::string& path);
/// Same, from a string (the name is used in messages).
ScenarioFile parse_scenario(const std::string& text, const std::string& name);

}  // namespace r2r::io
