#pragma once
// Private to r2r_io: strict, self-describing reading of one TOML table. Every error names the
// file, the line (where toml++ knows it), the full key and the rule, e.g.
//   "scenarios/x.toml:12: line.J: must be > 0 (got -1)"
// Keys that were never read are reported by finish() as unknown keys.
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

namespace r2r::io {

enum class Rule { kAny, kPositive, kNonNegative };

/// Whether v keeps the sign rule (finiteness is checked apart, with its own message).
inline bool keeps_rule(double v, Rule rule) {
  return (rule != Rule::kPositive || v > 0) && (rule != Rule::kNonNegative || v >= 0);
}

class TableReader {
 public:
  TableReader(const toml::table& table, std::string file, std::string prefix);

  bool has(std::string_view key) const;
  /// Marks `key` as a key of this table even when absent: finish()'s "did you mean" offers it.
  void known(std::string_view key) { read_.insert(std::string(key)); }
  /// Full dotted name of key under this table, e.g. "mppi.samples".
  std::string field(std::string_view key) const;
  const std::string& file() const { return file_; }
  /// "file:line" of the key (or of the table where the key is absent or toml++ has no line).
  std::string location(std::string_view key) const;

  double number(std::string_view key, double def, Rule rule = Rule::kAny);
  double number(std::string_view key, Rule rule = Rule::kAny);  // required
  /// An integer in [min_value, max_value] (the 64-bit value is range-checked, so nothing wraps
  /// when the caller narrows it to int).
  std::int64_t integer(std::string_view key, std::int64_t def, std::int64_t min_value,
                       std::int64_t max_value = INT32_MAX);
  bool boolean(std::string_view key, bool def);
  std::string string(std::string_view key, std::string def, const std::vector<std::string>& allowed);
  /// A number (applies to all n entries) or an array of exactly n numbers.
  std::vector<double> numbers(std::string_view key, int n, double def, Rule rule = Rule::kAny);
  /// An array of numbers of any length (required if present); nullopt if absent.
  std::optional<std::vector<double>> number_array(std::string_view key, Rule rule = Rule::kAny);
  /// A sub-table; nullopt if absent. Errors if the key holds something else.
  std::optional<TableReader> table(std::string_view key);
  /// The raw node (for schedules); marks the key as read. nullptr if absent.
  const toml::node* node(std::string_view key);

  /// Throws for every key of the table that was never read ("unknown key").
  void finish() const;
  [[noreturn]] void fail(std::string_view key, std::string_view rule) const;
  [[noreturn]] void fail_node(const toml::node* n, std::string_view key, std::string_view rule) const;

 private:
  std::vector<double> array_values(const toml::array& arr, std::string_view key, Rule rule) const;
  const toml::table* t_;
  std::string file_, prefix_;
  std::set<std::string, std::less<>> read_;
};

/// ":line" of the key a core validation message starts with ("reference.tension[3] = ...",
/// "line.J[2] = ..."): the array entry (1-based in messages) if the file has one there, else the
/// key, else the nearest enclosing table the file has; "" if none.
std::string source_line(const toml::table& doc, const std::string& msg);
/// Throws ConfigError "file:line: msg" for a message of core validation (a message that already
/// starts with "file:line:" is kept; "file: msg" gets its line).
[[noreturn]] void throw_located(const toml::table& doc, const std::string& file, const std::string& msg);

/// A value as a TOML literal that reads back as the same value (floats as %.17g, kept floats; tables
/// inline); nullopt for a date or time.
std::optional<std::string> toml_literal(const toml::node& v);

}  // namespace r2r::io
