#pragma once
// Private to r2r_io: TOML text of one number or string, shared by the scenario writer and
// `r2r tune`'s writer (both emit TOML by hand so that comments and key order are theirs).
#include <cstdio>
#include <string>
#include <vector>

namespace r2r::io::toml_text {

/// %.17g: reads back as the same double. keep_float: an integral value gets ".0" so that it stays
/// a TOML float (a key whose rule is "number" accepts both; one that is read back by toml++'s
/// type must keep it).
inline std::string number(double v, bool keep_float = false) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (keep_float && s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

/// A per-span array, or one number when all entries are equal.
inline std::string per_span(const std::vector<double>& v, bool keep_float = false) {
  bool same = true;
  for (const double x : v) same = same && x == v.front();
  if (same && !v.empty()) return number(v.front(), keep_float);
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + number(v[i], keep_float);
  return s + "]";
}

/// A TOML basic string: quotes and backslashes escaped, control characters as \uXXXX.
inline std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      q += '\\';
      q += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      q += buf;
    } else {
      q += c;
    }
  }
  return q + "\"";
}

}  // namespace r2r::io::toml_text
