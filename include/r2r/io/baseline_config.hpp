#pragma once
// Reading the baseline controllers' settings from a scenario file's [lmpc], [lmpc_l1] and [pi]
// sections (keys: `r2r keys lmpc|lmpc_l1|pi`, docs/baselines.md). The LMPCs take the tracking
// weights of [cost] (Q and q_L1, the same as MPPI's) and every controller the torque limits of
// [controller], unless its own section sets them. Unknown keys, wrong types and broken rules throw
// ConfigError "file:line: key: rule". Controllers are built by make_controller (controllers.hpp).
#include <string>

#include "r2r/io/scenario_file.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/pi.hpp"

namespace r2r::io {

/// [lmpc] for variant kQuadratic; for kL1, [lmpc] and then [lmpc_l1], whose keys override [lmpc]'s
/// and which alone may hold q_l1 and l1_regularization. n = rollers of the scenario's line.
/// The section name of `lmpc-l1` is [lmpc_l1] (a TOML key and a result label use '_').
LmpcSettings read_lmpc_settings(const ScenarioFile& file, LmpcVariant variant = LmpcVariant::kQuadratic);
/// [pi].
PiSettings read_pi_settings(const ScenarioFile& file);

/// The same from TOML text holding only settings sections (tests, embedding); name is used in
/// messages, n is the number of rollers.
LmpcSettings parse_lmpc_settings(const std::string& toml_text, const std::string& name, int n,
                                 LmpcVariant variant = LmpcVariant::kQuadratic);
PiSettings parse_pi_settings(const std::string& toml_text, const std::string& name, int n);

}  // namespace r2r::io
