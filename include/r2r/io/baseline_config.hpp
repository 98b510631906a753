#pragma once
// Reading the baseline controllers' settings from a scenario file's [lmpc], [lmpc_l1] and [pi]
// sections (keys: docs/baselines.md). Missing sections or keys keep the defaults of LmpcSettings /
// PiSettings; unknown keys, wrong types and broken rules throw ConfigError "file:line: key: rule".
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r2r/controller.hpp"

#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/pi.hpp"

namespace r2r::io {

/// [lmpc] for variant kQuadratic; for kL1, [lmpc] and then [lmpc_l1], whose keys override [lmpc]'s
/// and which alone may hold q_l1 and l1_regularization. n = rollers of the scenario's line.
LmpcSettings read_lmpc_settings(const ScenarioFile& file, LmpcVariant variant = LmpcVariant::kQuadratic);
/// [pi].
PiSettings read_pi_settings(const ScenarioFile& file);

/// The same from TOML text holding only controller sections (tests, embedding); name is used in
/// messages, n is the number of rollers.
LmpcSettings parse_lmpc_settings(const std::string& toml_text, const std::string& name, int n,
                                 LmpcVariant variant = LmpcVariant::kQuadratic);
PiSettings parse_pi_settings(const std::string& toml_text, const std::string& name, int n);

/// The baseline controller kinds: "lmpc", "lmpc-l1", "pi".
std::vector<std::string> baseline_controller_kinds();
/// Builds a baseline controller from the file's sections (model = the scenario's line, dt = its
/// dt); nullptr when `kind` is not a baseline. r_scale and horizon override the file's values
/// (command-line overrides; horizon applies to the LMPCs only). Throws ConfigError on bad settings.
std::unique_ptr<Controller> make_baseline_controller(const std::string& kind, const ScenarioFile& file,
                                                     std::optional<double> r_scale = std::nullopt,
                                                     std::optional<long> horizon = std::nullopt);

}  // namespace r2r::io
