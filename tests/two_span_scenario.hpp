#pragma once
// The smallest valid scenario text (2 spans, a reference, every other section at its defaults) for
// the tests of a controller section: append the sections under test (D6 of issue 17).
#include <string>

#include "r2r/io/scenario_file.hpp"

namespace r2r_test {

inline constexpr const char* kTwoSpanScenario = R"(
[line]
n = 2
[reference]
v0 = 0.01
tension = [30, 20]
)";

/// kTwoSpanScenario + extra, parsed as the file `name` (messages name it).
inline r2r::io::ScenarioFile two_span_scenario(const std::string& extra, const std::string& name = "test.toml") {
  return r2r::io::parse_scenario(std::string(kTwoSpanScenario) + extra, name);
}

}  // namespace r2r_test
