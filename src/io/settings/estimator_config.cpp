// [estimator] of a scenario file and the "+kf" wrapper (include/r2r/io/estimator_config.hpp).
#include "r2r/io/estimator_config.hpp"
#include "r2r/io/prediction_config.hpp"

#include <cmath>
#include <numbers>

#include "r2r/error.hpp"
#include "r2r/line_effects.hpp"
#include "settings/cost_config.hpp"
#include "settings/schema.hpp"
#include "r2r/lmpc.hpp"
#include "r2r/mppi.hpp"

namespace r2r::io {

EstimatorSettings read_estimator_settings(const ScenarioFile& f) { return controller_settings(f).estimator; }

EstimatorSettings estimator_from_doc(const toml::table& doc, const std::string& file, const Scenario& sc) {
  const int n = sc.line.n();
  EstimatorSettings s;
  // Defaults from the sensors: the load cells' sigma, the encoder quantum q / sqrt(12) with
  // q = 2 pi R / (counts dt) (plus a floor).
  const MeasurementSettings& ms = sc.plant.effects.measurement;
  s.tension_sigma.assign(static_cast<std::size_t>(n), 0.05);
  s.speed_sigma.assign(static_cast<std::size_t>(n), 1e-4);
  for (int i = 0; i < n; ++i) {
    const double sig = per_roller_value(ms.tension_sigma, i);
    if (sig > 0.0) s.tension_sigma[static_cast<std::size_t>(i)] = sig;
    const double cpr = per_roller_value(ms.encoder_counts, i);
    if (cpr > 0.0) {
      const double q = 2.0 * std::numbers::pi * sc.line.R[static_cast<std::size_t>(i)] / (cpr * sc.dt);
      s.speed_sigma[static_cast<std::size_t>(i)] = std::max(1e-4, q / std::sqrt(12.0));
    }
  }
  std::optional<TableReader> section = section_reader(doc, file, "estimator");
  if (!section) return s;
  TableReader& r = *section;
  read_keys(r, estimator_keys(), n, s);
  r.finish();
  try {
    s.validate(n);
  } catch (const ConfigError& e) {
    throw ConfigError(file + ": " + e.what());
  }
  return s;
}

std::unique_ptr<Controller> with_estimator(std::unique_ptr<Controller> inner, const ScenarioFile& f, int model_substeps) {
  const Scenario& sc = f.scenario;
  const ReferencePoint op = sc.reference().at(0.0);
  EstimatorSettings es = read_estimator_settings(f);
  // An inner controller that plans with the drive's delay ("+drive"): the filter knows it too.
  if (const auto* l = dynamic_cast<const LmpcController*>(inner.get())) es.input_delay = l->settings().input_delay;
  if (const auto* m = dynamic_cast<const MppiController*>(inner.get())) es.input_delay = m->settings().input_delay;
  es.model_substeps = model_substeps > 0 ? model_substeps : prediction_model(f).substeps;
  try {
    return std::make_unique<EstimatingController>(std::move(inner), LineModel(sc.line), sc.dt, op, es);
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    if (msg.rfind(f.path, 0) == 0) throw;
    throw ConfigError(f.path + ": " + msg);
  }
}

}  // namespace r2r::io
