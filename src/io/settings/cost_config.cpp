// [cost] and [controller]: the tracking weights and torque limits every controller shares.
#include "settings/cost_config.hpp"

#include <cmath>
#include <memory>

#include "r2r/error.hpp"
#include "r2r/per_roller.hpp"
#include "settings/schema.hpp"

namespace r2r::io {

std::optional<TableReader> section_reader(const toml::table& doc, const std::string& file, const char* name) {
  return TableReader(doc, file, "").table(name);
}

CostSettings read_cost_settings(const toml::table& doc, const std::string& file, int n) {
  CostSettings c;
  std::optional<TableReader> section = section_reader(doc, file, "cost");
  if (!section) return c;
  TableReader& r = *section;
  read_keys(r, cost_keys(), n, c);
  if (r.has("q_l1")) c.q_l1 = r.number("q_l1", Rule::kPositive);
  if (r.has("band")) c.band = r.number("band", Rule::kNonNegative);
  if (r.has("t_min")) c.t_min = r.number("t_min");
  if (r.has("t_max")) c.t_max = r.number("t_max");
  if (c.t_min && c.t_max && !(*c.t_min < *c.t_max)) r.fail("t_max", "must be > t_min");
  const TrackingWeights w = tracking_weights(c, n);
  if (!std::isfinite(w.q[0]))
    r.fail("tension_max", "gives Q_T = tension_weight / tension_max^2 = " + check::fmt(w.q[0]) + ", must be finite");
  if (!std::isfinite(w.q[n]))
    r.fail("velocity_max", "gives Q_v = velocity_weight / velocity_max^2 = " + check::fmt(w.q[n]) + ", must be finite");
  // One rule for Q in every section: positive definite (> 0), whichever controller runs.
  for (int i = 0; i < 2 * n; ++i)
    if (!(w.q[i] > 0.0))
      r.fail(i < n ? "tension_weight" : "velocity_weight",
             "gives Q = " + check::fmt(w.q[i]) + " for " + (i < n ? "span " : "roller ") + std::to_string(i % n + 1) +
                 ", must be > 0 (Q must be positive definite; or set q_tension / q_velocity)");
  r.finish();
  return c;
}

SharedSettings read_shared_settings(const toml::table& doc, const std::string& file, int n) {
  SharedSettings s;
  std::optional<TableReader> section = section_reader(doc, file, "controller");
  if (!section) return s;
  TableReader& r = *section;
  read_keys(r, shared_keys(), n, s);
  if (s.torque_limits) {
    const Eigen::VectorXd lo = expand_per_roller(s.u_min, n, 0.0), hi = expand_per_roller(s.u_max, n, 0.0);
    for (int i = 0; i < n; ++i)
      if (!(lo[i] < hi[i])) r.fail("u_max", "must be > u_min for every roller (roller " + std::to_string(i + 1) + ")");
  }
  r.finish();
  return s;
}

TrackingWeights tracking_weights(const CostSettings& c, int n) {
  TrackingWeights w;
  w.q = bryson_q(n, c.tension_max, c.tension_weight, c.velocity_max, c.velocity_weight);
  if (!c.q_tension.empty()) w.q.head(n) = expand_per_roller(c.q_tension, n, 0.0);
  if (!c.q_velocity.empty()) w.q.tail(n) = expand_per_roller(c.q_velocity, n, 0.0);
  w.q_l1 = c.q_l1 ? *c.q_l1 : c.q_l1_factor * w.q[0];
  return w;
}

CostSpec mppi_cost(const CostSettings& c, const LineModel& model, bool l1) {
  const TrackingWeights w = tracking_weights(c, model.n());
  CostSpec out;
  out.add(std::make_shared<QuadraticTracking>(w.q));
  if (l1) out.add(std::make_shared<L1Tension>(), w.q_l1);
  if (c.band) out.add(std::make_shared<TensionBand>(*c.band, c.band_count), c.band_weight);
  if (c.t_min || c.t_max) {
    const double lo = c.t_min.value_or(0.0), hi = c.t_max.value_or(model.ea().minCoeff());
    if (!(lo < hi)) check::fail(c.t_max ? "cost.t_max" : "cost.t_min", c.t_max ? hi : lo, "must be > t_min (t_max defaults to min E A)");
    out.add(std::make_shared<TensionLimits>(lo, hi), c.limits_weight);
  }
  out.terminal_weight = c.terminal_weight;
  return out;
}

void shared_torque_limits(const SharedSettings& shared, std::vector<double>& u_min, std::vector<double>& u_max) {
  u_min = shared.torque_limits ? shared.u_min : std::vector<double>{};
  u_max = shared.torque_limits ? shared.u_max : std::vector<double>{};
}

void read_torque_limits(TableReader& r, int n, std::vector<double>& u_min, std::vector<double>& u_max) {
  if (r.has("u_min")) u_min = r.numbers("u_min", n, 0.0);
  if (r.has("u_max")) u_max = r.numbers("u_max", n, 0.0);
  if (!r.boolean("torque_limits", true)) {
    u_min.clear();
    u_max.clear();
  }
}

}  // namespace r2r::io
