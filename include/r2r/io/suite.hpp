#pragma once
// Study suites (TOML): scenarios x controller rows x seeds, run by `r2r study` and `r2r paper`.
// The schema is documented in docs/study.md.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "r2r/io/controllers.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/section_values.hpp"

namespace r2r::io {

/// A generated line (`generate = { spans, event, seed }`), resolved by generated_scenario().
struct GeneratedLineSpec {
  long spans = 0;           ///< number of spans, >= 1
  std::string event;        ///< "tension-step" | "speed-ramp"
  std::uint64_t seed = 1;   ///< generator seed
};

struct SuiteScenario {
  std::string where;                      ///< "suite.toml:12" (for messages)
  std::string path;                       ///< resolved scenario file ("" when generated)
  std::optional<GeneratedLineSpec> generate;
  ScenarioFile file;                      ///< loaded and validated
};

/// One controller row of the study: a make_controller kind with its settings.
struct SuiteRow {
  std::string where;        ///< "suite.toml:30"
  std::string label;        ///< name in tables and file names
  std::string kind;         ///< make_controller kind, as written
  ControllerKind parsed;    ///< the kind, parsed (io::parse_controller_kind) when the suite is read
  std::string description;  ///< may hold {iterations}, {target_ess}, {samples} placeholders
  /// The row's flag keys (samples = 300, cost = "quadratic+l1", ...: io::run_flags, the `r2r run`
  /// flags) as section values of its kind's sections (io::flag_section_value), applied after `sections`.
  std::vector<SectionValue> values;
  /// Calibrate LMPC's r_scale per scenario so that this row's mean maximum torque amplitude equals
  /// that of the row with this label (the paper's rule, section 5.1); "" = off.
  std::string match_amplitude;
  int calibration_seeds = 3;  ///< first seeds used by the calibration
  std::string paper_row;      ///< layout "paper": the paper's row shown in brackets ("lmpc", "mppi", "mppi_l1")
  /// `sections = { mppi = {...}, ... }`: keys of the scenario's controller sections ([controller],
  /// [mppi], [cost], [lmpc], [lmpc_l1], [pi]) that this row replaces, in the file's order, set before
  /// `values`.
  std::vector<SectionValue> sections;
};

struct Suite {
  std::string path;   ///< the suite file
  std::string name;   ///< [suite] name
  std::string title;  ///< heading of tables.md
  int seeds = 10;     ///< seeds 1..seeds
  std::string layout = "plain";  ///< "paper": Tables 3-4 with the paper's values; "plain"
  std::string plots = "none";    ///< "paper": scripts/plot_paper.py; "none"
  std::string baseline;          ///< row the reductions are relative to ("" = none)
  std::vector<SuiteScenario> scenarios;
  std::vector<SuiteRow> rows;
};

/// Reads and validates a suite: unknown keys, types, ranges, missing scenario files (paths relative
/// to the suite file), names usable as file-name components, unique names, row references. Throws
/// ConfigError "file:line: key: rule".
Suite load_suite(const std::string& path);

/// The scenario file as this row sees it: the row's `sections` keys replace the scenario's, then its
/// flag keys (values) and `extra` (the calibrated r_scale) are set (io::with_section_values: read and
/// validated like the file's keys; ConfigError "the row's keys: file: section.key: rule").
ScenarioFile scenario_for_row(const ScenarioFile& file, const SuiteRow& row, const std::vector<SectionValue>& extra = {});

/// The scenario of a `generate = {...}` entry. Throws ConfigError (where: "file:line") while the
/// line generator is not part of this build.
ScenarioFile generated_scenario(const GeneratedLineSpec& spec, const std::string& where);

/// A name used as a file-name component: 1-64 of [A-Za-z0-9_.+-], not starting with '.', no "__"
/// ('+': a controller kind such as mppi+kf is a row label of `r2r wins`).
/// Returns "" when valid, else the rule it breaks.
std::string file_component_rule(const std::string& name);

/// `--shard I/N`: 1 <= I <= N <= 100000.
struct Shard {
  int index = 1, count = 1;
  bool owns(std::size_t job) const { return static_cast<int>(job % static_cast<std::size_t>(count)) == index - 1; }
};
/// Parses "I/N"; throws ConfigError "--shard: ..." naming the rule.
Shard parse_shard(const std::string& text);

}  // namespace r2r::io
