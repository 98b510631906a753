#pragma once
// The settings schema seen from outside r2r_io: the key tables of the scenario sections as
// markdown (`r2r keys SECTION`, the tables in docs/ — a test checks they agree), the keys that are
// also flags of `r2r run` (also a suite row's keys and the Python keywords), and where deprecation
// warnings go. docs/scenarios.md, "Settings schema".
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "r2r/io/section_values.hpp"

namespace r2r::io {

/// The sections that have a key table: "controller", "cost", "mppi", "lmpc", "lmpc_l1", "pi",
/// "quality", "estimator".
std::vector<std::string> settings_sections();
/// The keys of a section's table, in table order; ConfigError for an unknown section.
std::vector<std::string> settings_section_keys(const std::string& section);
/// The key table of a section as markdown (header and one row per key); ConfigError for an unknown section.
std::string settings_keys_markdown(const std::string& section);

/// A key of a controller section that is also a flag (the key table's `flag` column): `r2r run
/// --<flag>`, a suite row's key and a Python keyword, all named `name`. Its value lands in the key's
/// section for the controller kind (section_for_kind: `--horizon` is [mppi] for mppi, [lmpc] for
/// lmpc, [lmpc_l1] for lmpc-l1) as a section value, read by that section's reader.
struct RunFlag {
  enum class Type { kInteger, kNumber, kBool, kChoice };
  std::string name;  ///< "samples", "r_scale", "cost", ...
  std::string flag;  ///< "--samples", "--r-scale", "--cost", ...
  std::string doc;   ///< one line, with the sections it applies to
  Type type = Type::kNumber;
  std::int64_t min = 0, max = 0;     ///< kInteger
  bool positive = false;             ///< kNumber: > 0 (else >= 0)
  std::vector<std::string> choices;  ///< kChoice
};
/// Every flag, from the key tables (the keys with a flag), once per name.
const std::vector<RunFlag>& run_flags();
/// The flag named `name` ("samples", "lambda", "cost"), or null.
const RunFlag* find_run_flag(std::string_view name);
/// The (section, key) pairs flag `name` sets, in table order (horizon: mppi, lmpc, lmpc_l1).
std::vector<std::pair<std::string, std::string>> flag_keys_of(std::string_view name);
/// The section value flag `flag` given as `text` sets for a controller of kind `kind` ("mppi",
/// "lmpc-l1+kf", ...): its key, in the section section_for_kind picks, with the text as a TOML
/// literal (or the key's value of the flag's word: --cost quadratic+l1 is [cost] l1 = true). None
/// when the kind reads none of the flag's sections (`-c pi --horizon 9`). The text is checked with
/// the flag's rule first: ConfigError "<where>: must be ... (got ...)".
std::optional<SectionValue> flag_section_value(const RunFlag& flag, const std::string& text, const ControllerKind& kind,
                                               const std::string& where);

/// One boundary of a numeric key's rule in its table (integers: min - 1, min, max, max + 1;
/// numbers > 0: 0 and 1e-300; numbers >= 0: -1e-300 and 0), with the verdicts of the section's
/// reader (the table's rule) and of the settings struct's core validate() on that value, set
/// directly. tests/io/settings_rules_test.cpp checks that the two agree.
struct KeyBoundary {
  std::string section, key;
  std::string value;    ///< TOML text of the value
  bool inside = false;  ///< inside the table's rule
  std::string reader;   ///< "" when the reader accepts the value, else its message
  std::string core;     ///< "" when validate() accepts it, else its message
};
/// The boundaries of every numeric key of `section` (mppi, lmpc, lmpc_l1, pi, quality or
/// estimator: the controller sections whose struct has a core validate()), for N = n rollers.
/// `context`: per key, TOML lines set first (the keys its joint rules need, e.g. parameter_samples >
/// 1 needs an uncertainty_*).
std::vector<KeyBoundary> key_boundaries(const std::string& section, int n,
                                        const std::map<std::string, std::string>& context = {});

/// Where warnings of the readers go (deprecated keys): stderr by default, each message once.
void set_warning_sink(std::function<void(const std::string&)> sink);

}  // namespace r2r::io
