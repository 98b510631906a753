// [mppi] and [cost] sections of a scenario file -> MppiSettings and CostSpec (docs/mppi.md).
#include "r2r/io/mppi_config.hpp"

#include <optional>

#include "settings/cost_config.hpp"
#include "r2r/error.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

CostSpec default_mppi_cost(int n, bool l1) {
  const TrackingWeights w = tracking_weights(CostSettings{}, n);
  return l1 ? CostSpec::quadratic_l1(w.q, w.q_l1) : CostSpec::quadratic(w.q);
}

void read_mppi_config(const ScenarioFile& f, MppiSettings& s, CostSpec& cost) {
  const toml::table& doc = document_of(f);
  const int n = f.scenario.line.n();
  const LineModel model(f.scenario.line);
  const SharedSettings shared = read_shared_settings(doc, f.path, n);
  std::optional<TableReader> m = section_reader(doc, f.path, "mppi");
  shared_torque_limits(shared, s.u_min, s.u_max);
  if (m) {
    read_keys(*m, mppi_keys(), n, s);
    read_torque_limits(*m, n, s.u_min, s.u_max);
    m->finish();
  }
  // The run seed keys the controller's sampling unless [mppi] fixes its own seed.
  if (f.run_seed && !(m && m->has("seed"))) s.seed = *f.run_seed * 0x9E3779B97F4A7C15ull + 1;
  try {
    s.validate(n);
  } catch (const ConfigError& e) {
    throw_located(doc, f.path, e.what());
  }
  const CostSettings c = read_cost_settings(doc, f.path, n);
  try {
    cost = mppi_cost(c, model, c.l1);
  } catch (const ConfigError& e) {
    throw_located(doc, f.path, e.what());
  }
}

}  // namespace r2r::io
