#pragma once
// Writing scenarios as TOML (the schema of docs/scenarios.md) so that load_scenario() reads back
// the same Scenario: numbers are written with 17 significant digits (exact round trip).
#include <string>

#include "r2r/io/scenario_file.hpp"
#include "r2r/line_generator.hpp"
#include "r2r/simulation.hpp"

namespace r2r::io {

/// The scenario as a TOML document: name, description, [line], [simulation], [plant] (with
/// [plant.line] when the plant's parameters differ), [reference], [initial] (when x0 is given),
/// then `extra_sections` verbatim (controller sections such as [cost] and [mppi]). Validates the
/// scenario first (throws ConfigError).
std::string scenario_to_toml(const Scenario& sc, const std::string& description = "",
                             const std::string& extra_sections = "");

/// scenario_to_toml written atomically to path (no partial file on failure).
void write_scenario_toml(const std::string& path, const Scenario& sc, const std::string& description = "",
                         const std::string& extra_sections = "");

/// The sections of `file` that scenario_to_toml does not write: its controller sections
/// (io::controller_sections), with the keys set over them, as TOML for its `extra_sections`; "" when
/// it has none.
std::string other_sections_toml(const ScenarioFile& file);

/// The scenario file of a generated line (r2r::generate_line) with the paper scenarios' controller
/// sections per span (docs/scaling.md): what `r2r scenario` writes and what a suite's
/// `generate = { spans, event, seed }` entry runs.
std::string generated_scenario_toml(const LineGeneratorSettings& settings, double duration = 3.0);

}  // namespace r2r::io
