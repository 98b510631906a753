#pragma once
// Error types and one-line validation rules (Ceres-style): every message names the field,
// the offending value and the rule it violates.
#include <stdexcept>
#include <string>
#include <string_view>

namespace r2r {

/// Thrown at construction/validation time for settings, parameters or input that break a rule.
/// The message names the field, the value and the rule, e.g.
///   "line.J[3] = -1: must be > 0".
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace check {
/// Formats a double compactly and round-trippably for messages.
std::string fmt(double v);
[[noreturn]] void fail(std::string_view field, double value, std::string_view rule);
void finite(std::string_view field, double v);
void positive(std::string_view field, double v);          // v > 0 and finite
void non_negative(std::string_view field, double v);      // v >= 0 and finite
void at_least(std::string_view field, double v, double lo);  // v >= lo
void in_range(std::string_view field, double v, double lo, double hi);  // lo <= v <= hi
void at_least(std::string_view field, long v, long lo);
/// User text as quoted in messages: in double quotes, control characters and bytes >= 0x7f
/// escaped (\n, \t, \xNN, \", \\), cut to max_chars with "..." (so a message stays one short line).
std::string quote(std::string_view text, std::size_t max_chars = 120);
/// The same without the quotes (file names at the start of "file:line: ..." messages).
std::string printable(std::string_view text, std::size_t max_chars = 200);
}  // namespace check

}  // namespace r2r
