// The tolerance band (include/r2r/band.hpp).
#include "r2r/band.hpp"

#include <cmath>
#include <cstdlib>

#include "r2r/error.hpp"

namespace r2r {

bool ToleranceBand::uniform_newtons() const { return !percent && width.size() == 1; }

std::string ToleranceBand::text() const {
  std::string w;
  if (width.size() == 1) {
    w = check::fmt(width[0]);
  } else {
    w = "[";
    for (std::size_t i = 0; i < width.size(); ++i) w += (i ? ", " : "") + check::fmt(width[i]);
    w += "]";
  }
  return "+/-" + w + (percent ? " % of T_ref" : " N");
}

void ToleranceBand::validate(std::string_view field, int n) const {
  const std::string f(field);
  if (width.empty()) throw ConfigError(f + ": is empty, must have 1 entry or one per span");
  if (n > 0 && width.size() != 1 && static_cast<int>(width.size()) != n)
    throw ConfigError(f + ": has " + std::to_string(width.size()) + " entries, must have 1 or N = " + std::to_string(n));
  for (std::size_t i = 0; i < width.size(); ++i) {
    const std::string fi = width.size() == 1 ? f : f + "[" + std::to_string(i + 1) + "]";
    check::finite(fi, width[i]);
    check::non_negative(fi, width[i]);
    if (percent && width[i] > 100.0) check::fail(fi, width[i], "must be <= 100 (a percentage of the set-point)");
  }
}

ToleranceBand parse_band(std::string_view text, std::string_view field) {
  const std::string f(field);
  std::string s(text);
  ToleranceBand b;
  b.width.clear();
  if (!s.empty() && s.back() == '%') {
    b.percent = true;
    s.pop_back();
  }
  if (s.empty()) throw ConfigError(f + ": \"" + std::string(text) + "\" is empty, must be a number, a list a,b,c or either with a trailing %");
  std::size_t at = 0;
  while (at <= s.size()) {
    const std::size_t comma = s.find(',', at);
    const std::string item = s.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size())
      throw ConfigError(f + ": \"" + check::printable(std::string(text)) + "\" is not a band (a number, a list a,b,c, or either with a trailing %)");
    b.width.push_back(v);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  b.validate(field, 0);
  return b;
}

}  // namespace r2r
