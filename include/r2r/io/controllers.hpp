#pragma once
// Builds controllers by name from a scenario file's sections ([mppi], [cost], [lmpc], [pi]); the
// flags (`r2r run --samples`, a suite row's keys, Python keywords) are section values of the file
// (io::with_section_values, io::flag_section_value), the run seed is the file's (with_run_seed).
// Documented in docs/scenarios.md.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "r2r/controller.hpp"
#include "r2r/experiment.hpp"
#include "r2r/io/controller_kind.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/mppi.hpp"

namespace r2r::io {

/// Reads and validates every controller section of the file ([mppi], [cost], [lmpc], [lmpc_l1],
/// [pi]) with the rules make_controller applies, including the memory each controller's settings
/// imply (io::limits::kMaxMemoryBytes). parse_scenario/load_scenario call it, so a typo in any
/// section fails every command. Throws ConfigError "file:line: section.key: rule".
void validate_controller_sections(const ScenarioFile& file);

/// Refuses (ConfigError, stating the figure) a controller whose settings imply more than
/// io::limits::kMaxMemoryBytes. make_controller calls it first.
void check_controller_memory(const std::string& kind, const ScenarioFile& file);

/// One line per roller (at most 3, then a note) whose equilibrium torque at some set-point of the
/// run lies outside the torque limits of controller `kind` (such a set-point cannot be held); empty
/// when all fit or the controller has no limits. `r2r run` prints them as warnings.
std::vector<std::string> reference_torque_warnings(const std::string& kind, const ScenarioFile& file);

/// Upper bound of the memory an MPPI controller with these settings allocates for N rollers [bytes]
/// (compared with io::limits::kMaxMemoryBytes; r2r bench uses it too).
double mppi_workspace_bytes(const MppiSettings& settings, int n);

/// The MPPI settings of the file's [mppi] section (defaults without one), validated.
MppiSettings make_mppi_settings(const ScenarioFile& file);

/// Throws ConfigError (naming file, section and key) for unknown kinds or bad settings. The kind
/// text is parsed by parse_controller_kind (the same grammar and refusals as suite rows and Python).
std::unique_ptr<Controller> make_controller(const std::string& kind, const ScenarioFile& file);
/// The same from a kind already parsed (a suite row's SuiteRow::parsed).
std::unique_ptr<Controller> make_controller(const ControllerKind& kind, const ScenarioFile& file);

/// The seeded controller factory of every multi-run tool (r2r study / paper / wins, Python's
/// run_experiment): seed -> make_controller(kind, with_run_seed(*file, seed)), the rule `r2r run
/// --seed S` follows (the run seed keys the controller's sampling and the plant noise). The file's
/// section values (flags, a row's keys) are applied once, before: with_section_values. The document
/// is shared, not copied or re-read, by the factory's calls.
ControllerFactory seeded_controller_factory(const ControllerKind& kind, std::shared_ptr<const ScenarioFile> file);

}  // namespace r2r::io
