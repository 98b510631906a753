#pragma once
// The message of the ConfigError a call throws ("" when it throws none): for tests that check an
// error names the file, the field and the rule.
#include <functional>
#include <string>

#include "r2r/error.hpp"

namespace r2r_test {
inline std::string config_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const r2r::ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace r2r_test
