// `r2r tune` output: the scenario with the derived settings (include/r2r/io/tuning.hpp).
#include "r2r/io/tuning.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "r2r/error.hpp"
#include "settings/cost_config.hpp"
#include "toml/toml_text.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/io/section_values.hpp"

namespace r2r::io {

namespace {

std::string float_text(double v) { return toml_text::number(v, true); }  // a float stays a float
using toml_text::quoted;

std::string value(const toml::node& v) {
  if (std::optional<std::string> s = toml_literal(v)) return *s;
  throw ConfigError("tune: a value of this type (date or time) cannot be carried over");
}

std::string numbers(const std::vector<double>& v) { return toml_text::per_span(v, true); }

using Keys = std::vector<std::pair<std::string, std::string>>;  // key, TOML value (in order)

/// A section: the file's keys (minus `drop` and those tuned), then the tuned keys.
void section(std::ostringstream& os, const std::string& name, const toml::table* file_section, const Keys& tuned,
             const std::set<std::string>& drop) {
  std::set<std::string> tuned_names;
  for (const auto& [k, v] : tuned) tuned_names.insert(k);
  os << "\n[" << name << "]\n";
  if (file_section) {
    for (const auto& [k, v] : *file_section) {
      const std::string key(k.str());
      if (drop.count(key) || tuned_names.count(key)) continue;
      if (v.is_table()) continue;  // sub-tables are written after (none in these sections today)
      os << key << " = " << value(v) << "\n";
    }
  }
  for (const auto& [k, v] : tuned) os << k << " = " << v << "   # tuned\n";
}

}  // namespace

TuningOptions tuning_options(const ScenarioFile& file) {
  TuningOptions o;
  const toml::table doc = controller_document(file);  // the file as written, with the keys set over it
  if (const auto* m = doc["mppi"].as_table()) {
    if (const auto l = (*m)["lambda"].value<double>()) o.lambda = *l;
    if (const auto k = (*m)["samples"].value<std::int64_t>()) o.mppi_samples = static_cast<int>(*k);
  }
  return o;
}

std::string tuned_scenario_toml(const ScenarioFile& file, const TunedSettings& t) {
  const toml::table doc = controller_document(file);  // the file as written, with the keys set over it
  const int n = file.scenario.line.n();
  if (static_cast<int>(t.kp.size()) != n || static_cast<int>(t.du_max.size()) != n)
    throw ConfigError("tune: the tuned settings are for " + std::to_string(t.kp.size()) + " spans, the file has " +
                      std::to_string(n));
  std::ostringstream os;
  os << "# ---- Controller settings derived from the line by `r2r tune` (docs/tuning.md):\n";
  for (const auto& note : t.notes) os << "# " << note << "\n";

  // The file's controller sections that are not tuned (the rest is the Scenario's, written by
  // scenario_to_toml), in the file's order.
  const std::set<std::string> tuned_sections = {"cost", "lmpc", "lmpc_l1", "mppi", "pi"};
  const std::vector<std::string>& own = controller_sections();
  for (const auto& [k, v] : doc) {
    const std::string name(k.str());
    if (std::find(own.begin(), own.end(), name) == own.end() || tuned_sections.count(name)) continue;
    if (const auto* tab = v.as_table()) section(os, name, tab, {}, {});
  }
  const auto* cost = doc["cost"].as_table();
  section(os, "cost", cost,
          {{"tension_max", float_text(t.tension_max)},
           {"tension_weight", float_text(t.tension_weight)},
           {"velocity_max", float_text(t.velocity_max)},
           {"velocity_weight", float_text(t.velocity_weight)}},
          {"q_tension", "q_velocity"});
  section(os, "lmpc", doc["lmpc"].as_table(), {{"du_max", numbers(t.du_max)}, {"r_weight", float_text(t.r_weight)}},
          {"q_tension", "q_velocity", "q_speed"});
  if (const auto* l1 = doc["lmpc_l1"].as_table())
    section(os, "lmpc_l1", l1, {}, {"q_tension", "q_velocity", "q_speed", "du_max", "r_weight"});
  Keys mppi;
  if (t.lambda) mppi.push_back({"lambda", float_text(*t.lambda)});
  else mppi.push_back({"target_ess", float_text(t.target_ess)});
  if (!t.exploration_std.empty()) mppi.push_back({"exploration_std", numbers(t.exploration_std)});
  section(os, "mppi", doc["mppi"].as_table(), mppi, t.lambda ? std::set<std::string>{} : std::set<std::string>{"on_collapse"});
  section(os, "pi", doc["pi"].as_table(), {{"kp", numbers(t.kp)}, {"ki", numbers(t.ki)}, {"kv", numbers(t.kv)}}, {});

  std::string description;
  if (const auto d = doc["description"].value<std::string>()) description = *d;
  const std::string text = scenario_to_toml(file.scenario, description, os.str());
  (void)parse_scenario(text, file.path + " (tuned)");  // the file must load as written
  return text;
}

}  // namespace r2r::io
