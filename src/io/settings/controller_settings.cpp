// The controller sections of a scenario, read once into plain settings
// (include/r2r/io/controller_settings.hpp): the one place the section readers are called.
#include <algorithm>

#include "r2r/error.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/section_values.hpp"
#include "settings/cost_config.hpp"

namespace r2r::io {

ControllerSettings read_controller_settings(const toml::table& doc, const std::string& file, const Scenario& sc) {
  const int n = sc.line.n();
  ControllerSettings c;
  c.n = n;
  c.read_for_radius = sc.line.R;
  c.read_for_dt = sc.dt;
  c.read_for_sensors = sc.plant.effects.measurement;
  c.controller = read_shared_settings(doc, file, n);
  c.cost = read_cost_settings(doc, file, n);
  c.mppi = mppi_from_doc(doc, file, n);
  try {
    (void)mppi_cost(c.cost, LineModel(sc.line), c.cost.l1);  // the cost's own rules (t_max > t_min, ...)
  } catch (const ConfigError& e) {
    throw_located(doc, file, e.what());
  }
  c.lmpc = lmpc_from_doc(doc, file, n, LmpcVariant::kQuadratic);
  c.lmpc_l1 = lmpc_from_doc(doc, file, n, LmpcVariant::kL1);
  c.pi = pi_from_doc(doc, file, n);
  c.estimator = estimator_from_doc(doc, file, sc);
  c.quality = quality_from_doc(doc, file, n);
  for (const std::string& section : controller_sections()) {
    const toml::table* t = doc[section].as_table();
    if (t == nullptr) continue;
    c.given.insert(section);
    for (const auto& [key, value] : *t) c.given.insert(section + "." + std::string(key.str()));
  }
  return c;
}

const ControllerSettings& controller_settings(const ScenarioFile& file) {
  const int n = file.scenario.line.n();
  if (file.controllers.n == 0)
    throw ConfigError(file.path + ": the controller sections were never read (read the file with io::load_scenario)");
  if (file.controllers.n != n)
    throw ConfigError(file.path + ": the controller sections were read for " + std::to_string(file.controllers.n) +
                      " spans and the line has " + std::to_string(n) +
                      " (after editing the scenario, take io::with_scenario: it reads them again)");
  const Scenario& sc = file.scenario;
  const MeasurementSettings& m = file.controllers.read_for_sensors;
  if (file.controllers.read_for_radius != sc.line.R || file.controllers.read_for_dt != sc.dt ||
      m.tension_sigma != sc.plant.effects.measurement.tension_sigma ||
      m.encoder_counts != sc.plant.effects.measurement.encoder_counts)
    throw ConfigError(file.path + ": the controller sections were read for another line.R, simulation.dt or "
                      "[effects.measurement] than the scenario's (the Kalman filter's defaults follow them; after "
                      "editing the scenario, take io::with_scenario: it reads them again)");
  return file.controllers;
}

toml::table controller_document(const ScenarioFile& file) {
  toml::table doc;
  try {
    doc = toml::parse(file.text, file.path);
  } catch (const toml::parse_error& e) {  // the text was read once already: only a hand-made file gets here
    throw ConfigError(file.path + ":" + std::to_string(e.source().begin.line) + ": TOML syntax error: " +
                      std::string(e.description()));
  }
  for (const SectionValue& v : file.values) {
    toml::table one;
    try {
      one = toml::parse("v = " + v.toml_value, file.path);
    } catch (const toml::parse_error& e) {
      throw ConfigError(file.path + ": " + v.section + "." + v.key + ": not a value (" + std::string(e.description()) + ")");
    }
    toml::table* target = doc[v.section].as_table();
    if (target == nullptr) {
      doc.insert_or_assign(v.section, toml::table{});
      target = doc[v.section].as_table();
    }
    target->insert_or_assign(v.key, *one.get("v"));
  }
  return doc;
}

void throw_located(const ScenarioFile& file, const std::string& msg) {
  throw_located(controller_document(file), file.path, msg);
}

ScenarioFile with_scenario(const ScenarioFile& file, Scenario scenario) {
  ScenarioFile out = file;
  out.scenario = std::move(scenario);
  out.controllers = read_controller_settings(controller_document(out), out.path, out.scenario);
  validate_controller_sections(out);
  return out;
}

}  // namespace r2r::io
