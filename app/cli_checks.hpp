#pragma once
// Validators for numeric command-line flags: the exact value is checked, nothing is clamped,
// wrapped or let through as nan/inf (docs/scenarios.md, "Limits").
#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/output_file.hpp"

namespace r2r::app::cli {

/// A decimal integer in [lo, hi], read exactly as 64 bits (no wrap, no clamp).
inline CLI::Validator integer_in(std::int64_t lo, std::int64_t hi) {
  return CLI::Validator(
      [lo, hi](std::string& s) -> std::string {
        std::int64_t v = 0;
        const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        if (r.ec == std::errc::result_out_of_range || (r.ec == std::errc() && r.ptr == s.data() + s.size() && (v < lo || v > hi)))
          return "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (got " +
                 check::quote(s, 40) + ")";
        if (r.ec != std::errc() || r.ptr != s.data() + s.size())
          return "must be an integer (got " + check::quote(s, 40) + ")";
        return "";
      },
      "INT in [" + std::to_string(lo) + " - " + std::to_string(hi) + "]");
}

/// A decimal integer in [0, 2^64 - 1] (seeds); anything larger is an error, not clamped.
inline CLI::Validator seed_value() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        std::uint64_t v = 0;
        const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        if (r.ec == std::errc::result_out_of_range) return "must be <= 18446744073709551615 (2^64 - 1) (got " + check::quote(s, 40) + ")";
        if (r.ec != std::errc() || r.ptr != s.data() + s.size())
          return "must be a non-negative integer (got " + check::quote(s, 40) + ")";
        return "";
      },
      "UINT64");
}

/// A seed: a decimal integer in [0, max], read as a signed 64-bit number so that a negative value is
/// refused as negative ("-1" is not wrapped to 2^64 - 1) and a larger one is not clamped.
inline CLI::Validator seed_at_most(std::int64_t max, std::string_view why) {
  return CLI::Validator(
      [max, why = std::string(why)](std::string& s) -> std::string {
        std::int64_t v = 0;
        const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        const bool whole = r.ptr == s.data() + s.size();
        if ((r.ec == std::errc() && whole && v < 0) || (r.ec == std::errc::result_out_of_range && !s.empty() && s[0] == '-'))
          return "must not be negative (got " + check::quote(s, 40) + ")";
        if (r.ec == std::errc::result_out_of_range || (r.ec == std::errc() && whole && v > max))
          return "must be <= " + std::to_string(max) + why + " (got " + check::quote(s, 40) + ")";
        if (r.ec != std::errc() || !whole) return "must be a non-negative integer (got " + check::quote(s, 40) + ")";
        return "";
      },
      "SEED");
}

/// A finite number; > 0 when positive, else >= 0.
inline CLI::Validator finite_number(bool positive) {
  return CLI::Validator(
      [positive](std::string& s) -> std::string {
        double v = 0;
        const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v))
          return "must be a finite number (got " + check::quote(s, 40) + ")";
        if (positive ? !(v > 0) : !(v >= 0)) return std::string("must be ") + (positive ? "> 0" : ">= 0") + " (got " + check::quote(s, 40) + ")";
        return "";
      },
      positive ? "POSITIVE" : "NONNEGATIVE");
}

}  // namespace r2r::app::cli
