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

MppiSettings mppi_from_doc(const toml::table& doc, const std::string& file, int n) {
  MppiSettings s;
  const SharedSettings shared = read_shared_settings(doc, file, n);
  shared_torque_limits(shared, s.u_min, s.u_max);
  if (std::optional<TableReader> m = section_reader(doc, file, "mppi")) {
    read_keys(*m, mppi_keys(), n, s);
    read_torque_limits(*m, n, s.u_min, s.u_max);
    m->finish();
  }
  try {
    s.validate(n);
  } catch (const ConfigError& e) {
    throw_located(doc, file, e.what());
  }
  return s;
}

void read_mppi_config(const ScenarioFile& f, MppiSettings& s, CostSpec& cost) {
  const ControllerSettings& c = controller_settings(f);
  s = c.mppi;
  // The run seed keys the controller's sampling unless [mppi] fixes its own seed.
  if (f.run_seed && !c.has("mppi.seed")) s.seed = *f.run_seed * 0x9E3779B97F4A7C15ull + 1;
  try {
    cost = mppi_cost(c.cost, LineModel(f.scenario.line), c.cost.l1);
  } catch (const ConfigError& e) {
    throw_located(f, e.what());
  }
}

}  // namespace r2r::io
