#pragma once
// The settings schema seen from outside r2r_io: the key tables of the scenario sections as
// markdown (`r2r keys SECTION`, the tables in docs/ — a test checks they agree), the command-line
// overrides of `r2r run` (also a suite row's keys and the Python keywords), and where deprecation
// warnings go. docs/scenarios.md, "Settings schema".
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "r2r/io/controllers.hpp"

namespace r2r::io {

/// The sections that have a key table: "controller", "cost", "mppi", "lmpc", "lmpc_l1", "pi",
/// "quality", "estimator".
std::vector<std::string> settings_sections();
/// The keys of a section's table, in table order; ConfigError for an unknown section.
std::vector<std::string> settings_section_keys(const std::string& section);
/// The key table of a section as markdown (header and one row per key); ConfigError for an unknown section.
std::string settings_keys_markdown(const std::string& section);

/// A controller override: `r2r run --<flag>`, a suite row key, a Python keyword (all named `name`).
struct RunFlag {
  enum class Type { kInteger, kNumber, kBool, kChoice };
  std::string name;  ///< "samples", "r_scale", ...
  std::string flag;  ///< "--samples", "--r-scale", ...
  std::string doc;   ///< one line, with the sections it applies to
  Type type = Type::kNumber;
  std::int64_t min = 0, max = 0;     ///< kInteger
  bool positive = false;             ///< kNumber: > 0 (else >= 0)
  std::vector<std::string> choices;  ///< kChoice
  std::variant<std::optional<long> ControllerOverrides::*, std::optional<double> ControllerOverrides::*,
               std::optional<bool> ControllerOverrides::*, std::optional<std::string> ControllerOverrides::*>
      member;
};
/// Every override, from the key tables (entries with a flag), once per name.
const std::vector<RunFlag>& run_flags();
/// Sets the override `flag` from text with its rule; ConfigError "<where>: must be ... (got ...)".
void set_override(ControllerOverrides& o, const RunFlag& flag, const std::string& text, const std::string& where);

/// Where warnings of the readers go (deprecated keys): stderr by default, each message once.
void set_warning_sink(std::function<void(const std::string&)> sink);

}  // namespace r2r::io
