// Controller-section keys set outside the file (include/r2r/io/section_values.hpp).
#include "r2r/io/section_values.hpp"

#include <algorithm>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/io/suggest.hpp"
#include "settings/cost_config.hpp"
#include "toml/toml_reader.hpp"

namespace r2r::io {

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}
}  // namespace

const std::vector<std::string>& controller_sections() {
  static const std::vector<std::string> s = {"controller", "cost", "mppi", "lmpc", "lmpc_l1", "pi", "quality", "estimator"};
  return s;
}

std::vector<std::string> controller_sections_with_key(std::string_view key) {
  std::vector<std::string> out;
  for (const std::string& s : controller_sections()) {
    const std::vector<std::string> keys = settings_section_keys(s);
    if (std::find(keys.begin(), keys.end(), key) != keys.end()) out.push_back(s);
  }
  return out;
}

std::string section_for_kind(const std::vector<std::string>& found, const ControllerKind& kind) {
  if (found.size() == 1) return found[0];
  // Several sections have it: the kind's own section decides ([lmpc_l1] before [lmpc] for lmpc-l1).
  for (const std::string& s : kind.own_sections())
    if (std::find(found.begin(), found.end(), s) != found.end()) return s;
  return "";
}

std::string section_of_key(std::string_view key, const ControllerKind& kind, const std::string& where) {
  const std::vector<std::string> found = controller_sections_with_key(key);
  if (found.empty()) {
    std::vector<std::string> all;
    for (const std::string& s : controller_sections())
      for (const std::string& k : settings_section_keys(s)) all.push_back(k);
    throw ConfigError(where + ": unknown setting '" + std::string(key) +
                      "' (no flag and no controller section has it; `r2r keys` lists them)" +
                      did_you_mean(std::string(key), all));
  }
  if (std::string s = section_for_kind(found, kind); !s.empty()) return s;
  throw ConfigError(where + ": '" + std::string(key) + "' is a key of several sections (" + join(found) +
                    "); give it with its section, e.g. sections={'" + found[0] + "': {'" + std::string(key) + "': ...}}");
}

ScenarioFile with_section_values(const ScenarioFile& file, const std::vector<SectionValue>& values,
                                 const std::string& where) {
  if (values.empty()) return file;
  for (const SectionValue& v : values) {
    if (std::find(controller_sections().begin(), controller_sections().end(), v.section) == controller_sections().end())
      throw ConfigError(where + ": unknown section '" + v.section + "' (one of " + join(controller_sections()) + ")" +
                        did_you_mean(v.section, controller_sections()));
    const std::vector<std::string> keys = settings_section_keys(v.section);
    if (std::find(keys.begin(), keys.end(), v.key) == keys.end())
      throw ConfigError(where + ": " + v.section + "." + v.key + ": unknown key of [" + v.section + "]" +
                        did_you_mean(v.key, keys));
    try {
      (void)toml::parse("v = " + v.toml_value, where);
    } catch (const toml::parse_error& e) {
      throw ConfigError(where + ": " + v.section + "." + v.key + ": not a value (" + std::string(e.description()) + ")");
    }
  }
  ScenarioFile out = file;
  out.values.insert(out.values.end(), values.begin(), values.end());
  try {
    out.controllers = read_controller_settings(controller_document(out), out.path, out.scenario);
    validate_controller_sections(out);
  } catch (const ConfigError& e) {
    throw ConfigError(where + ": " + e.what());
  }
  out.scenario.band = out.controllers.quality.band;  // a [quality] band given here judges the run too
  return out;
}

}  // namespace r2r::io
