#include "r2r/error.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace r2r::check {

std::string fmt(double v) {
  // Shortest representation that reads back exactly (2400 -> "2400", 0.1 -> "0.1").
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

void fail(std::string_view field, double value, std::string_view rule) {
  throw ConfigError(std::string(field) + " = " + fmt(value) + ": " + std::string(rule));
}

void finite(std::string_view field, double v) {
  if (!std::isfinite(v)) fail(field, v, "must be finite");
}
void positive(std::string_view field, double v) {
  if (!std::isfinite(v) || !(v > 0.0)) fail(field, v, "must be > 0");
}
void non_negative(std::string_view field, double v) {
  if (!std::isfinite(v) || !(v >= 0.0)) fail(field, v, "must be >= 0");
}
void at_least(std::string_view field, double v, double lo) {
  if (!std::isfinite(v) || !(v >= lo)) fail(field, v, "must be >= " + fmt(lo));
}
void in_range(std::string_view field, double v, double lo, double hi) {
  if (!std::isfinite(v) || v < lo || v > hi)
    fail(field, v, "must be in [" + fmt(lo) + ", " + fmt(hi) + "]");
}
void at_least(std::string_view field, long v, long lo) {
  if (v < lo) throw ConfigError(std::string(field) + " = " + std::to_string(v) + ": must be >= " + std::to_string(lo));
}

}  // namespace r2r::check

namespace r2r::check {

namespace {
std::string escaped(std::string_view text, std::size_t max_chars, bool in_quotes);
}  // namespace

std::string quote(std::string_view text, std::size_t max_chars) { return "\"" + escaped(text, max_chars, true) + "\""; }
std::string printable(std::string_view text, std::size_t max_chars) { return escaped(text, max_chars, false); }

namespace {
std::string escaped(std::string_view text, std::size_t max_chars, bool in_quotes) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  std::size_t shown = 0;
  for (const char ch : text) {
    if (shown >= max_chars) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(ch);
    if ((c == '"' && in_quotes) || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c < 0x20 || c >= 0x7f) {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += ch;
    }
    ++shown;
  }
  return out;
}
}  // namespace

}  // namespace r2r::check
