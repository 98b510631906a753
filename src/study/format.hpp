#pragma once
// Private to r2r_study: a number in a printf format, for the reports and messages.
#include <cstdio>
#include <string>

namespace r2r::study {

inline std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace r2r::study
