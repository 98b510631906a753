#pragma once
// The key tables of the settings structs, seen from outside r2r_io: for a settings struct, the keys
// of its scenario section(s) that have a field in it, each with its type, doc, unit, rule (the words
// of the docs' tables, `r2r keys SECTION`) and a typed get/set on the struct. Built from the same
// tables as the file readers (src/io/settings/settings_keys.cpp), so a key added there appears here
// with no other edit. The Python settings classes (r2r.MppiSettings, ...) define their attributes by
// walking these lists (python/src/bind_settings.cpp; docs/python.md, "Settings classes").
//
// Keys a section's reader reads by hand (no field: u_min, u_max and torque_limits, LMPC q_tension
// and q_velocity, [cost] q_l1, band, t_min and t_max, [quality] t_max, [effects.rewind] and
// [layout.unwind] radius, [effects.backlash] rollers, [layout.dancer] load) are not in the lists;
// Python binds the struct fields behind them by hand.
#include <cstdint>
#include <functional>
#include <string>
#include <variant>
#include <vector>

namespace r2r {
struct MppiSettings;
struct LmpcSettings;
struct PiSettings;
struct LineParams;
struct PlantOptions;
struct Scenario;
struct QualitySettings;
struct EstimatorSettings;
struct SlackSettings;
struct DriveSettings;
struct MeasurementSettings;
struct RewindSettings;
struct BacklashSettings;
struct DancerSettings;
struct UnwindSettings;
struct RewindLoopSettings;
struct LeadRollSettings;
}  // namespace r2r

namespace r2r::io {

struct CostSettings;
struct SharedSettings;

/// A field's value: a number, an integer, a bool, per-roller numbers or a choice's spelling.
using FieldValue = std::variant<double, std::int64_t, bool, std::vector<double>, std::string>;

/// A field's type: FieldValue's double, std::int64_t, bool, std::vector<double> or std::string.
enum class FieldType { kNumber, kInteger, kBool, kNumbers, kChoice };

template <class S>
struct SettingsField {
  using Type = FieldType;
  std::string key;      ///< the TOML key, e.g. "lambda"
  std::string section;  ///< the section whose table has it, e.g. "mppi" ("lmpc_l1" for its own keys)
  Type type = Type::kNumber;
  std::string doc, unit;
  std::string rule;                  ///< the rule in words, as in the docs' tables ("integer in [1, 10000000]")
  std::vector<std::string> choices;  ///< kChoice: the spellings (one per value, Python's enum names)
  /// The field's value (kInteger: std::int64_t; kChoice: its spelling; ...).
  std::function<FieldValue(const S&)> get;
  /// Sets the field to `v` if `v` has the field's type (an integer is also a number; a number is
  /// also one entry of numbers) and keeps the table's rule (entry by entry for numbers; their count,
  /// 1 or N, and the rules that join fields are validate()'s). The struct's own default is always
  /// accepted. Else ConfigError "<where> = <v>: must be <rule> (the rule of <section>.<key>)"
  /// ("<where>[i] = ..." for entry i, 1-based; "wrong type, must be ..." for another type).
  std::function<void(S&, const FieldValue& v, const std::string& where)> set;
};

/// The fields of a settings struct, in table order: MppiSettings ([mppi]), LmpcSettings ([lmpc],
/// then [lmpc_l1]'s own keys), PiSettings ([pi]), LineParams ([line]), PlantOptions ([plant]),
/// Scenario ([simulation]; [reference] and [initial] are read by hand: no fields), SharedSettings
/// ([controller]), CostSettings ([cost]), QualitySettings ([quality]), EstimatorSettings
/// ([estimator]), SlackSettings, DriveSettings, MeasurementSettings, RewindSettings and
/// BacklashSettings ([effects.slack] ... [effects.backlash]), DancerSettings, UnwindSettings,
/// RewindLoopSettings and LeadRollSettings ([layout.dancer], [layout.unwind], [layout.rewind],
/// [layout.lead]).
template <class S>
const std::vector<SettingsField<S>>& settings_fields();

/// A value as text for messages: 0.5, 3, true, [1, 2], "dt".
std::string field_value_text(const FieldValue& v);
/// A value as a TOML literal that reads back as `v` (every entry, shortest round trip): 0.1, 3,
/// true, [1.0, 2.5], "dt" (quoted and escaped); a one-entry list as its number (a file's one value
/// for every roller: its readers take N entries or one number). ConfigError naming `where` for a non-finite number
/// (TOML's inf and nan are no value of any key) or a control character.
std::string field_value_toml(const FieldValue& v, const std::string& where);

}  // namespace r2r::io
