#pragma once
// Private to r2r_fieldbus: a number in its shortest round-trip text, appended (the CSV logs).
#include <charconv>
#include <string>

namespace r2r::fieldbus {

inline void append_number(std::string& s, double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  s.append(buf, r.ptr);
}

}  // namespace r2r::fieldbus
