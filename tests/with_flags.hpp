#pragma once
// Tests: a scenario file with controller flags (`r2r run --samples 64 ...`) applied as the CLI,
// suite rows and Python apply them: each flag a section value of the kind's sections
// (io::flag_section_value), all read and validated by the sections' readers (io::with_section_values).
#include <string>
#include <utility>
#include <vector>

#include "r2r/error.hpp"
#include "r2r/io/controller_kind.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/settings_keys.hpp"

namespace r2r_test {

inline r2r::io::ScenarioFile with_flags(const r2r::io::ScenarioFile& file,
                                        const std::vector<std::pair<std::string, std::string>>& flags,
                                        const std::string& kind = "mppi") {
  std::vector<r2r::io::SectionValue> values;
  for (const auto& [name, text] : flags) {
    const r2r::io::RunFlag* flag = r2r::io::find_run_flag(name);
    if (flag == nullptr) throw r2r::ConfigError("with_flags: no flag named " + name);
    if (auto v = r2r::io::flag_section_value(*flag, text, r2r::io::parse_controller_kind(kind), flag->flag)) values.push_back(std::move(*v));
  }
  return r2r::io::with_section_values(file, values, "flags");
}

}  // namespace r2r_test
