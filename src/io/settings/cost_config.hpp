#pragma once
// Private to r2r_io: the settings every controller shares, read once from a scenario — the
// tracking weights of [cost] (Q and q_L1: MPPI, LMPC, LMPC-L1 and NMPC use the same ones) and the
// torque limits of [controller] — and the per-section torque-limit override. Keys: settings_keys.cpp.
#include <Eigen/Dense>
#include <optional>
#include <vector>

#include "r2r/cost.hpp"
#include "r2r/io/controller_settings.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/line.hpp"
#include "toml/toml_reader.hpp"

namespace r2r::io {

/// Q (2N: tensions, then speeds) and q_L1 from [cost]: the one set of tracking weights.
struct TrackingWeights {
  Eigen::VectorXd q;
  double q_l1 = 0.0;
};

/// Reads and checks [cost] of the document (absent: the defaults). Throws ConfigError "file:line: cost.key: rule".
CostSettings read_cost_settings(const toml::table& doc, const std::string& file, int n);
/// Reads [controller].
SharedSettings read_shared_settings(const toml::table& doc, const std::string& file, int n);
TrackingWeights tracking_weights(const CostSettings& c, int n);
/// The MPPI cost: the tracking term, the L1 term when `l1`, the band and limits terms if given.
CostSpec mppi_cost(const CostSettings& c, const LineModel& model, bool l1);

/// The torque limits of [controller] (none with torque_limits = false).
void shared_torque_limits(const SharedSettings& shared, std::vector<double>& u_min, std::vector<double>& u_max);
/// A controller section's u_min / u_max (each overrides its side) and torque_limits = false (none).
void read_torque_limits(TableReader& section, int n, std::vector<double>& u_min, std::vector<double>& u_max);

/// A reader of the section [name] of a document (TableReader::table on its root); nullopt if the
/// document has none. Throws ConfigError "file:line: name: must be a table (got ...)" if the key
/// holds something else.
std::optional<TableReader> section_reader(const toml::table& doc, const std::string& file, const char* name);

/// The section readers (one per section; each reads its keys over the shared ones and validates,
/// ConfigError "file:line: section.key: rule"). Only read_controller_settings calls them.
MppiSettings mppi_from_doc(const toml::table& doc, const std::string& file, int n);
LmpcSettings lmpc_from_doc(const toml::table& doc, const std::string& file, int n, LmpcVariant variant);
PiSettings pi_from_doc(const toml::table& doc, const std::string& file, int n);
QualitySettings quality_from_doc(const toml::table& doc, const std::string& file, int n);
EstimatorSettings estimator_from_doc(const toml::table& doc, const std::string& file, const Scenario& sc);

/// Every controller section of a document, read for scenario `sc` (the one read of them).
ControllerSettings read_controller_settings(const toml::table& doc, const std::string& file, const Scenario& sc);
/// The file's controller settings; ConfigError when they were read for another span count than its
/// line's (the scenario was edited without io::with_scenario) or never read.
const ControllerSettings& controller_settings(const ScenarioFile& file);
/// The file's document with the keys set over it (ScenarioFile::values): what its controller
/// sections were read from. For the writers and for locating a message's key.
toml::table controller_document(const ScenarioFile& file);
/// throw_located on the file's document: "file:line: key: rule" where the key is in it.
[[noreturn]] void throw_located(const ScenarioFile& file, const std::string& msg);

}  // namespace r2r::io
